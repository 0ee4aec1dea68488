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

Each 0.1 s the harness asks every robot's core what it believes of every id: a *phantom*
is an id it holds alive that is not a running robot, or a robot held under an incarnation
that is not the one running; a robot's view is *healthy* when it holds every other running
robot alive, under its running incarnation, with the values that robot last sent.
``heal_s`` is how long after the attack stopped every view was healthy (and stayed so);
``phantom_s`` the longest any phantom lasted in any view; ``forged_values_believed`` the
number of (view, step) pairs in which a slot held a value only the attacker sent.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

from hivemind.peer import PeerConfig, PeerCore, Rejoined
from hivemind.peer.catalog import demo_values_77, peer_comm_77
from hivemind.peer.wire import peek_sender

ATTACKS = ("replay", "forge", "bitflip")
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
        return None if self.attack == "bitflip" else b"team-secret"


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

    # -- the team -------------------------------------------------------------------------
    def boot(self, robot_id: int) -> None:
        self.next_incarnation += 1 + self.rng.randrange(100)  # larger every boot
        config = PeerConfig(robot_id=robot_id, period=self.cfg.period,
                            timeout=self.cfg.timeout, team_key=self.cfg.team_key)
        core = PeerCore(peer_comm_77(robot_id).schema, config,
                        incarnation=self.next_incarnation, now=self.now)
        self.robots[robot_id] = HonestPeer(robot_id, core)

    def crash(self, robot_id: int) -> None:
        del self.robots[robot_id]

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
        return sent

    # -- what the team believes -----------------------------------------------------------
    def observe(self) -> None:
        healthy = True
        for viewer in self.robots.values():
            core = viewer.core
            self.reboots_seen += sum(isinstance(e, Rejoined) for e in core.events())
            heard = core.alive()
            for other in range(core.config.max_team):
                if other == viewer.robot_id:
                    continue
                real = self.robots.get(other)
                alive = other in heard
                wrong = alive and (real is None
                                   or core.incarnation_of(other) != real.core.incarnation)
                self._phantom(viewer.robot_id, other, wrong)
                if core.storage("base_x")[other] == FORGED_X:
                    self.forged_believed += 1
                if real is not None and real.last_sent and (
                        not alive or wrong
                        or core.storage("base_x")[other] != real.last_sent["base_x"]):
                    healthy = False
        if not healthy:
            self.unhealthy_at = self.now

    def _phantom(self, viewer: int, other: int, wrong: bool) -> None:
        key = (viewer, other)
        if wrong:
            since = self.phantom_since.setdefault(key, self.now)
            self.phantom_s = max(self.phantom_s, self.now - since)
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

    def _send(self, datagram: bytes) -> None:
        self.broadcast(datagram, None)
        self.attacker_sent += 1

    @property
    def attack_stop(self) -> float:
        cfg = self.cfg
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
    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        for r in (1, 2, 3):
            self.boot(r)
        stop = self.attack_stop
        end = stop + cfg.after_s
        steps = int(round(end / STEP))
        for k in range(steps + 1):
            self.now = k * STEP
            if cfg.attack == "replay" and abs(self.now - 4.0) < 1e-9:
                self.crash(1)
            if cfg.attack == "replay" and abs(self.now - 6.0) < 1e-9:
                self.boot(1)  # rebooted after two seconds down
            if abs(self.now - 7.0) < 1e-9:
                self.boot(4)  # a robot that never heard anyone's past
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
            "forged_values_believed": self.forged_believed,
            "membership_changes_seen": self.reboots_seen,
            "drops": drops,
            "healthy_at_end": self.unhealthy_at is None or self.unhealthy_at < end - 1e-9,
        }


def _every(elapsed: float, interval: float) -> bool:
    """True on the step that starts each ``interval`` (steps are 0.1 s)."""
    k = round(elapsed / STEP)
    per = max(1, round(interval / STEP))
    return k % per == 0


def run_attack(cfg: AttackConfig) -> dict[str, Any]:
    result = Harness(cfg).run()
    result["targets"] = {
        "heals_within_2_periods": result["heal_s"] <= 2 * cfg.period + 1e-9,
        "no_phantom_beyond_dead_timeout": result["phantom_s"] <= cfg.timeout + 1e-9,
        # one forged datagram proves nothing: a key holder who keeps sending is believed
        "no_forged_values_from_one_datagram": not (cfg.attack == "forge" and cfg.forge_count
                                                   == 1) or result["forged_values_believed"] == 0,
    }
    return result
