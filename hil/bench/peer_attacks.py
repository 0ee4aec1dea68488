"""Attacks on the peer protocol, and how fast a team heals from them.

A team of real ``PeerCore``s (robots 1-3 from the start, robot 4 joining late) broadcasts
the section 7.7 value set over a lossless simulated broadcast medium on a manual clock, in
steps of 0.1 s, so every run of a seed is the same. An attacker on the medium hears every
datagram and sends its own:

``replay``   it captures robot 1's datagrams for two periods; robot 1 then crashes and
             reboots (a new, larger incarnation); robot 4 starts, never having heard it;
             the attacker replays the captured datagrams, one every half period, for
             ``attack_s``. No key is needed to replay, so the team has one.
``forge``    a key holder sends as robot 2 with another, larger incarnation and values
             of its choosing: a single datagram (``--forge-count 1``, the case that once
             broke a team for good) or a stream.
``bitflip``  no key: for ``attack_s`` the attacker sends a copy of every datagram it hears
             with one bit flipped.
``seq-jump`` no key: one datagram as robot 2, under robot 2's running incarnation (read off
             the air), with sequence 0xFFFFFFFF and values of the attacker's (``--forge-count``
             of them, one a period; 0: a stream for ``attack_s``).
``console-spoof``  no key, a console (id 0) running: for ``attack_s`` the attacker sends as
             the console twice a period, under the console's incarnation, each time one
             sequence number past the larger of the console's and its own last, with values
             of its own.
``old-life`` robot 1's datagrams are captured for two periods; robot 1 crashes, reboots (a
             new incarnation) and runs; the attacker replays its first life's datagrams, one
             every half period, for ``attack_s``, and two and a half periods into the attack
             robot 1 crashes for good. No key is needed to replay, so the team has one.

``hil bench peer --attack flood`` is another bench (real processes and sockets):
``hil.bench.peer_flood``.

Each 0.1 s the harness asks every robot's core what it believes of every id: a *phantom*
is an id it holds alive that is not a running robot, or a robot held under an incarnation
that is not the one running (a robot that crashed, held under the incarnation it last ran
until the dead timeout, is failure awareness at work, not a phantom); a robot's view is
*healthy* when it holds every other running robot alive, under its running incarnation,
with the values that robot last sent.
``heal_s`` is how long after the attack stopped every view was healthy (and stayed so);
``phantom_s`` the longest any phantom lasted in any view, ``phantom_after_stop_s`` the longest
one lasted past the attacker's last datagram; ``running_declared_dead`` how many times a
view declared a running robot dead; ``forged_values_believed`` the
number of (view, step) pairs in which a slot held a value only the attacker sent.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

from hivemind.peer import PeerConfig, PeerCore, Rejoined
from hivemind.peer.awareness import Died, MembershipEvent
from hivemind.peer.catalog import demo_values_77, peer_comm_77
from hivemind.peer.wire import HEADER, peek_sender

ATTACKS = ("replay", "forge", "bitflip", "seq-jump", "console-spoof", "old-life")
KEYLESS = ("bitflip", "seq-jump", "console-spoof")  # attacks on a team without a key
MAX_SEQUENCE = 0xFFFFFFFF
STEP = 0.1
FORGED_X = -999_999  # base_x of the attacker's values: no real robot is ever there


@dataclass
class AttackConfig:
    attack: str
    seed: int = 0
    period: float = 1.0
    timeout: float = 10.0
    attack_start: float = 8.0
    attack_s: float = 10.0
    forge_count: int = 1  # forge: how many datagrams, one a period (0: a stream for attack_s)
    after_s: float = 15.0  # how long the run goes on after the attack stops
    key: bytes | None = None  # default: a key for replay and forge, none for bitflip

    @property
    def team_key(self) -> bytes | None:
        if self.key is not None:
            return self.key
        return None if self.attack in KEYLESS else b"team-secret"


@dataclass
class HonestPeer:
    """A team member the attack is aimed at: its id, its peer core, what it last sent."""

    robot_id: int
    core: PeerCore
    last_sent: dict[str, Any] = field(default_factory=dict)


class Harness:
    def __init__(self, cfg: AttackConfig) -> None:
        if cfg.attack not in ATTACKS:
            raise ValueError(f"unknown attack {cfg.attack!r}; attacks: {', '.join(ATTACKS)}")
        self.cfg = cfg
        self.rng = random.Random(cfg.seed)
        self.now = 0.0
        self.robots: dict[int, HonestPeer] = {}
        self.next_incarnation = 1000
        self.captured: list[bytes] = []
        self.phantom_since: dict[tuple[int, int], float] = {}
        self.phantom_s = 0.0
        self.forged_believed = 0
        self.unhealthy_at: float | None = None  # last step any view was unhealthy
        self.reboots_seen = 0
        self.attacker_sent = 0
        self.last_life: dict[int, int] = {}  # a crashed robot's id: the incarnation it ran
        self.phantom_after_stop_s = 0.0
        self.running_dead = 0
        self.heard_last: dict[int, bytes] = {}  # per sender, its latest datagram on the air
        self.spoof_sequence = -1  # console-spoof: the attacker's last sequence number

    # -- the team -------------------------------------------------------------------------
    def boot(self, robot_id: int) -> None:
        self.next_incarnation += 1 + self.rng.randrange(100)  # larger every boot
        config = PeerConfig(robot_id=robot_id, period=self.cfg.period,
                            timeout=self.cfg.timeout, team_key=self.cfg.team_key)
        core = PeerCore(peer_comm_77(robot_id).schema, config,
                        incarnation=self.next_incarnation, now=self.now)
        self.robots[robot_id] = HonestPeer(robot_id, core)

    def crash(self, robot_id: int) -> None:
        self.last_life[robot_id] = self.robots.pop(robot_id).core.incarnation

    def broadcast(self, datagram: bytes, sender: int | None) -> None:
        for robot in self.robots.values():
            if robot.robot_id != sender:
                robot.core.receive(datagram, self.now)

    def step(self) -> list[bytes]:
        """Every robot's period, if due; returns what went on the air (for the attacker)."""
        sent = []
        for robot in list(self.robots.values()):
            core = robot.core
            values = demo_values_77(robot.robot_id, core.sequence)
            core.set_values(values)
            out = core.tick(self.now)
            if out:
                robot.last_sent = {k: core.local_value(k) for k in ("base_x", "base_y")}
            for datagram in out:
                self.broadcast(datagram, robot.robot_id)
                sent.append(datagram)
                self.heard_last[robot.robot_id] = datagram
        return sent

    # -- what the team believes -----------------------------------------------------------
    def observe(self) -> None:
        healthy = True
        for viewer in self.robots.values():
            core = viewer.core
            self._count_events(core.events())
            heard = core.alive()
            for other in range(core.config.max_team):
                if other == viewer.robot_id:
                    continue
                real = self.robots.get(other)
                alive = other in heard
                wrong = alive and core.incarnation_of(other) != self._life_of(other)
                self._phantom(viewer.robot_id, other, wrong)
                if core.storage("base_x")[other] == FORGED_X:
                    self.forged_believed += 1
                if real is not None and real.last_sent and (
                        not alive or wrong
                        or core.storage("base_x")[other] != real.last_sent["base_x"]):
                    healthy = False
        if not healthy:
            self.unhealthy_at = self.now

    def _count_events(self, events: list[MembershipEvent]) -> None:
        for event in events:
            self.reboots_seen += isinstance(event, Rejoined)
            self.running_dead += isinstance(event, Died) and event.robot in self.robots

    def _life_of(self, robot_id: int) -> int | None:
        """The incarnation a view should hold ``robot_id`` under: the running one, or the
        last one it ran (until the dead timeout); None for an id nobody ever ran."""
        real = self.robots.get(robot_id)
        return real.core.incarnation if real is not None else self.last_life.get(robot_id)

    def _phantom(self, viewer: int, other: int, wrong: bool) -> None:
        key = (viewer, other)
        if wrong:
            since = self.phantom_since.setdefault(key, self.now)
            self.phantom_s = max(self.phantom_s, self.now - since)
            after = self.now - max(since, self.attack_stop)
            self.phantom_after_stop_s = max(self.phantom_after_stop_s, after)
        else:
            self.phantom_since.pop(key, None)

    # -- the attacks ----------------------------------------------------------------------
    def attacker(self, heard: list[bytes]) -> None:
        cfg, t = self.cfg, self.now
        start, stop = cfg.attack_start, self.attack_stop
        if cfg.attack == "replay":
            if 1.0 <= t < 1.0 + 2 * cfg.period:
                self.captured += [d for d in heard if peek_sender(d) == 1]
            if start <= t < stop and self.captured and _every(t - start, cfg.period / 2):
                self._send(self.captured[self.attacker_sent % len(self.captured)])
        elif cfg.attack == "forge":
            if start <= t < stop and _every(t - start, cfg.period):
                self._send(self._forged(self.attacker_sent))
        elif cfg.attack == "bitflip" and start <= t < stop:
            for datagram in heard:
                i = self.rng.randrange(len(datagram))
                flipped = bytes([datagram[i] ^ (1 << self.rng.randrange(8))])
                self._send(datagram[:i] + flipped + datagram[i + 1:])
        elif cfg.attack == "seq-jump":
            if start <= t < stop and _every(t - start, cfg.period):
                count = cfg.forge_count or round(cfg.attack_s / cfg.period)
                self._send(self._spoof(2, MAX_SEQUENCE - count + 1 + self.attacker_sent))
        elif cfg.attack == "console-spoof":
            if start <= t < stop and _every(t - start, cfg.period / 2):
                self._send(self._spoof(0, self._next_spoof_sequence(0)))
        elif cfg.attack == "old-life":
            if 1.0 <= t < 1.0 + 2 * cfg.period:
                self.captured += [d for d in heard if peek_sender(d) == 1]
            if start <= t < stop and self.captured and _every(t - start, cfg.period / 2):
                self._send(self.captured[self.attacker_sent % len(self.captured)])

    def _send(self, datagram: bytes) -> None:
        self.broadcast(datagram, None)
        self.attacker_sent += 1

    def _next_spoof_sequence(self, victim: int) -> int:
        """One past the larger of the victim's last sequence on the air and the attacker's."""
        heard = HEADER.unpack_from(self.heard_last[victim])[5]
        self.spoof_sequence = max(heard, self.spoof_sequence) + 1
        return self.spoof_sequence

    def _spoof(self, victim: int, sequence: int) -> bytes:
        """A datagram as ``victim``, under the incarnation read off its latest datagram, with
        ``sequence`` and the attacker's values (no key: anyone can compute a CRC)."""
        incarnation = HEADER.unpack_from(self.heard_last[victim])[4]
        config = PeerConfig(robot_id=victim, period=self.cfg.period, team_key=self.cfg.team_key)
        fake = PeerCore(peer_comm_77(victim).schema, config, incarnation=incarnation,
                        now=self.now)
        fake.sequence = sequence
        fake.set_values({**demo_values_77(victim, 0), "base_x": FORGED_X})
        (datagram,) = fake.tick(self.now)
        return datagram

    @property
    def attack_stop(self) -> float:
        cfg = self.cfg
        if cfg.attack == "seq-jump" and cfg.forge_count:
            return cfg.attack_start + (cfg.forge_count - 0.5) * cfg.period
        if cfg.attack == "forge" and cfg.forge_count:
            return cfg.attack_start + (cfg.forge_count - 0.5) * cfg.period
        return cfg.attack_start + cfg.attack_s

    def _forged(self, sequence: int) -> bytes:
        config = PeerConfig(robot_id=2, period=self.cfg.period, team_key=self.cfg.team_key)
        fake = PeerCore(peer_comm_77(2).schema, config, incarnation=0xFFFFFFF0, now=self.now)
        fake.sequence = sequence
        fake.set_values({**demo_values_77(2, 0), "base_x": FORGED_X})
        (datagram,) = fake.tick(self.now)
        return datagram

    # -- the run --------------------------------------------------------------------------
    def _script(self) -> None:
        """Crashes and boots at their times: robot 1's reboot (replay, old-life) and its
        final crash (old-life); robot 4, which never heard anyone's past, at 7 s."""
        cfg, now = self.cfg, self.now
        if cfg.attack in ("replay", "old-life") and _at(now, 4.0):
            self.crash(1)
        if cfg.attack in ("replay", "old-life") and _at(now, 6.0):
            self.boot(1)  # rebooted after two seconds down
        if _at(now, 7.0):
            self.boot(4)
        if cfg.attack == "old-life" and _at(now, cfg.attack_start + 2.5 * cfg.period):
            self.crash(1)  # its second life ends; only the first one's datagrams remain

    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        for r in (0, 1, 2, 3) if cfg.attack == "console-spoof" else (1, 2, 3):
            self.boot(r)
        stop = self.attack_stop
        end = stop + cfg.after_s
        steps = int(round(end / STEP))
        for k in range(steps + 1):
            self.now = k * STEP
            self._script()
            heard = self.step()
            self.attacker(heard)
            self.observe()
        last_bad = self.unhealthy_at if self.unhealthy_at is not None else 0.0
        heal_s = max(0.0, last_bad + STEP - stop) if last_bad >= stop else 0.0
        drops: dict[str, int] = {}
        for robot in self.robots.values():
            for reason, n in robot.core.stats.as_dict()["drops"].items():
                drops[reason] = drops.get(reason, 0) + n
        return {
            "attack": cfg.attack,
            "seed": cfg.seed,
            "team_key": cfg.team_key is not None,
            "attack_from_s": cfg.attack_start,
            "attack_until_s": round(stop, 3),
            "heal_s": round(heal_s, 3),
            "phantom_s": round(self.phantom_s, 3),
            "phantom_after_stop_s": round(self.phantom_after_stop_s, 3),
            "running_declared_dead": self.running_dead,
            "forged_values_believed": self.forged_believed,
            "membership_changes_seen": self.reboots_seen,
            "drops": drops,
            "healthy_at_end": self.unhealthy_at is None or self.unhealthy_at < end - 1e-9,
        }


def _at(now: float, t: float) -> bool:
    return abs(now - t) < 1e-9


def _every(elapsed: float, interval: float) -> bool:
    """True on the step that starts each ``interval`` (steps are 0.1 s)."""
    k = round(elapsed / STEP)
    per = max(1, round(interval / STEP))
    return k % per == 0


def run_attack(cfg: AttackConfig) -> dict[str, Any]:
    result = Harness(cfg).run()
    result["targets"] = {
        "heals_within_2_periods": result["heal_s"] <= 2 * cfg.period + 1e-9
        and result["healthy_at_end"],
        "no_phantom_beyond_dead_timeout": result["phantom_s"] <= cfg.timeout + 1e-9,
        "no_phantom_2_periods_after_the_attack": result["phantom_after_stop_s"]
        <= 2 * cfg.period + 1e-9,
        "no_running_robot_declared_dead": result["running_declared_dead"] == 0,
        # one forged datagram proves nothing: a key holder who keeps sending is believed
        "no_forged_values_from_one_datagram": not (cfg.attack == "forge" and cfg.forge_count
                                                   == 1) or result["forged_values_believed"] == 0,
    }
    return result
