"""The console's view of the team: what it hears, what it remembers, what it tells.

Theory of operation.

*Hearing.* ``ConsoleCore`` is a ``PeerCore`` (console id 0, the console's
aggregation functions of seed 7.7) that reports every datagram it accepts as a
``Heard``: header fields, the sender's TFA list and its decoded values. The
console stores each one (``memory``) and keeps a ``RobotTrack`` per robot: its
latest values, recent arrival times (the datagram rate) and the odometry anchor
the map display needs (``picture``).

*Remembering.* ``Knowledge`` is the team's knowledge under the current command:
the corridors searched (the OR of every ``searched`` matrix heard) and, per role,
the two landmarks nearest the object bound to it (from ``self_know_location``
and ``role_locations``). Only robots' slots (ids >= 1) feed it, so the console
never learns from its own echo. A new command (a change of bindings) starts a
new search: knowledge is cleared, and robots are not listened to for
``settle`` seconds, long enough for every robot to have heard the new bindings
and dropped its record of the old search.

*Telling.* The seed's console sends only its bindings (``#f`` for the rest).
This one also sends what it remembers, so that a robot that joins, or a team
that restarts, gets the team's knowledge within one period: the searched
matrix, and the location of every role that no live robot currently knows
(robots' fresh beliefs win; the robots combine locations lowest id first, and
the console is id 0).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from hivemind.console.lexicon import Command, format_alist
from hivemind.console.picture import place, target_look, travelled_m
from hivemind.peer.catalog import split_landmark_pair
from hivemind.peer.core import PeerConfig, PeerCore
from hivemind.peer.errors import Drop
from hivemind.peer.kinds import ROLES
from hivemind.peer.schema import Schema
from hivemind.peer.wire import TFA_TICK, parse
from hivemind.places import TopoMap
from hivemind.roles import ROLE_NAMES, Role, iter_bits

ARRIVALS_KEPT = 16
RATE_PERIODS = 5  # the datagram rate is measured over this many periods


@dataclass(frozen=True)
class Heard:
    """One accepted datagram, decoded."""

    t: float
    sender: int
    incarnation: int
    sequence: int
    size: int
    raw: bytes
    tfa: dict[int, int]  # teammate -> age in 0.1 s
    values: dict[str, Any]


class ConsoleCore(PeerCore):
    """A peer core that hands every accepted datagram to ``on_heard``."""

    def __init__(self, schema: Schema, config: PeerConfig, *, incarnation: int, now: float,
                 on_heard: Callable[[Heard], None]) -> None:
        super().__init__(schema, config, incarnation=incarnation, now=now)
        self._on_heard = on_heard
        self._names = [spec.name for spec in schema.specs]

    def receive(self, data: bytes, now: float) -> Drop | None:
        before = self.stats.accepted
        drop = super().receive(data, now)
        if self.stats.accepted != before:
            header, _ = parse(data, None)  # already checked, tag and all
            r = header.sender
            mate = self._aware.mates[r]  # the sender's TFA list, as the core just recorded it
            self._on_heard(Heard(
                t=now, sender=r, incarnation=header.incarnation, sequence=header.sequence,
                size=len(data), raw=bytes(data), tfa=dict(mate.tfa_report),
                values={name: self.storage(name)[r] for name in self._names},
            ))
        return drop


# ---------------------------------------------------------------- knowledge


@dataclass
class Knowledge:
    landmarks: int
    searched: list[int] = field(default_factory=list)
    locations: list[int | None] = field(default_factory=lambda: [None] * ROLES)

    def __post_init__(self) -> None:
        if len(self.searched) != self.landmarks:
            self.searched = (list(self.searched) + [0] * self.landmarks)[: self.landmarks]

    @property
    def know(self) -> int:
        return sum(1 << r for r, v in enumerate(self.locations) if v is not None)

    def merge_searched(self, rows: Iterable[int]) -> bool:
        changed = False
        for i, row in enumerate(rows):
            if i < self.landmarks and row | self.searched[i] != self.searched[i]:
                self.searched[i] |= row
                changed = True
        return changed

    def learn(self, role: int, location: int) -> bool:
        if self.locations[role] == location:
            return False
        self.locations[role] = location
        return True

    def clear(self) -> None:
        self.searched = [0] * self.landmarks
        self.locations = [None] * ROLES

    def searched_pairs(self) -> list[tuple[int, int]]:
        pairs = set()
        for i, row in enumerate(self.searched):
            for j in iter_bits(row):
                pairs.add((min(i, j), max(i, j)))
        return sorted(pairs)

    def is_empty(self) -> bool:
        return not any(self.searched) and self.know == 0

    def as_json(self) -> dict[str, Any]:
        return {"searched": list(self.searched),
                "locations": {str(r): v for r, v in enumerate(self.locations) if v is not None}}

    @classmethod
    def from_json(cls, landmarks: int, data: dict[str, Any]) -> Knowledge:
        k = cls(landmarks, [int(x) for x in data.get("searched", [])])
        for role, value in data.get("locations", {}).items():
            if 0 <= int(role) < ROLES:
                k.locations[int(role)] = int(value)
        return k


# ---------------------------------------------------------------- robots


@dataclass
class RobotTrack:
    robot: int
    incarnation: int
    first_heard: float
    datagrams: int = 0
    arrivals: deque[float] = field(default_factory=lambda: deque(maxlen=ARRIVALS_KEPT))
    values: dict[str, Any] = field(default_factory=dict)
    tfa: dict[int, int] = field(default_factory=dict)
    anchor_source: int | None = None
    anchor_odom: tuple[int, int] | None = None

    def hear(self, h: Heard) -> None:
        if h.incarnation != self.incarnation:
            self.incarnation = h.incarnation
            self.anchor_source = None
        self.datagrams += 1
        self.arrivals.append(h.t)
        self.values = h.values
        self.tfa = h.tfa
        odom = self.odometry()
        source = h.values.get("source_node")
        if source is not None and (self.anchor_source != source or self.anchor_odom is None):
            self.anchor_source, self.anchor_odom = source, odom

    def odometry(self) -> tuple[int, int] | None:
        x, y = self.values.get("base_x"), self.values.get("base_y")
        return None if x is None or y is None else (int(x), int(y))

    def rate(self, now: float, period: float) -> float:
        """Datagrams per second over the last few periods (0 when silent)."""
        window = RATE_PERIODS * period
        recent = [t for t in self.arrivals if now - t <= window]
        if len(recent) < 2:
            return 0.0 if not recent else 1.0 / max(window, now - recent[0])
        span = max(recent[-1] - recent[0], now - recent[0] - period)
        return (len(recent) - 1) / span if span > 0 else 0.0


def _landmark_pair(code: int | None) -> tuple[int, int] | None:
    return None if code is None else split_landmark_pair(int(code))


class ConsoleTeamView:
    """Robots heard, the team's knowledge, and what the console says and shows."""

    def __init__(self, m: TopoMap, landmarks: int, period: float, *, settle: float) -> None:
        self.map = m
        self.period = period
        self.settle = settle
        self.tracks: dict[int, RobotTrack] = {}
        self.knowledge = Knowledge(landmarks)
        self.command: Command | None = None
        self.command_t: float | None = None
        self.listen_from = -math.inf

    # ------------------------------------------------------------ input

    def heard(self, h: Heard) -> None:
        track = self.tracks.get(h.sender)
        if track is None:
            track = self.tracks[h.sender] = RobotTrack(h.sender, h.incarnation, h.t)
        track.hear(h)

    def set_command(self, command: Command, now: float) -> bool:
        """Adopt a command; True if it changes the bindings (a new task: memory restarts)."""
        changed = self.command is None or command.bindings != self.command.bindings
        self.command = command
        if changed:
            self.command_t = now
            self.knowledge.clear()
            self.listen_from = now + self.settle
        return changed

    def restore(self, command: Command | None, knowledge: Knowledge, now: float) -> None:
        self.command, self.command_t, self.knowledge = command, now, knowledge

    def learn(self, core: PeerCore, now: float) -> bool:
        """Fold the live robots' beliefs into the knowledge; True if it grew."""
        if now < self.listen_from:
            return False
        changed = False
        for rows in core.storage("searched")[1:]:
            if rows is not None:
                changed |= self.knowledge.merge_searched(rows)
        for role, code in self._robot_locations(core).items():
            changed |= self.knowledge.learn(role, code)
        return changed

    # ------------------------------------------------------------ what robots know

    def _robot_locations(self, core: PeerCore) -> dict[int, int]:
        """Per role, the location reported by the lowest-id live robot that knows one."""
        knows = core.storage("self_know_location")
        locs = core.storage("role_locations")
        out: dict[int, int] = {}
        for r in range(1, len(knows)):
            if knows[r] is None or locs[r] is None:
                continue
            for role in iter_bits(knows[r]):
                if role not in out and locs[r][role] is not None:
                    out[role] = int(locs[r][role])
        return out

    def seers(self, core: PeerCore, roles: int) -> list[int]:
        knows = core.storage("self_know_location")
        return [r for r in range(1, len(knows)) if knows[r] is not None and knows[r] & roles]

    # ------------------------------------------------------------ what the console sends

    def console_values(self, core: PeerCore) -> dict[str, Any]:
        k = self.knowledge
        robots_know = set(self._robot_locations(core))
        told: list[int | None] = [None] * ROLES
        for role, code in enumerate(k.locations):
            if code is not None and role not in robots_know:
                told[role] = code
        mask = sum(1 << r for r, v in enumerate(told) if v is not None)
        return {
            "role_bindings": None if self.command is None else self.command.bindings,
            "searched": tuple(k.searched) if any(k.searched) else None,
            "self_know_location": mask or None,
            "role_locations": tuple(told) if mask else None,
        }

    # ------------------------------------------------------------ the target

    def target_roles(self) -> int:
        """Roles of the command's object (the colour): whose corridor the display marks."""
        if self.command is None or self.command.verb not in ("find", "sentry"):
            return 0
        return Role.OBJECT.bit

    def target(self, core: PeerCore) -> dict[str, Any] | None:
        roles = self.target_roles()
        if not roles:
            return None
        role = next(iter_bits(roles))
        live = self._robot_locations(core)
        code = live.get(role, self.knowledge.locations[role])
        pair = _landmark_pair(code)
        if pair is None:
            return None
        alive = core.alive()
        seers = self.seers(core, roles)
        look = target_look(self.command.verb if self.command else None, seers, alive)
        if look is None:
            return None
        a, b = pair
        return {"a": a, "b": b, "names": [self.map.name_of(a), self.map.name_of(b)],
                "corridor": self.map.has_corridor(a, b), "colour": look.colour,
                "state": look.state, "seen_by": sorted(r for r in seers if r in alive),
                "object": self.command.argument if self.command else None,
                "role": ROLE_NAMES[role]}

    # ------------------------------------------------------------ the page

    def robot_state(self, core: PeerCore, track: RobotTrack, now: float) -> dict[str, Any]:
        r = track.robot
        alive = r in core.alive()
        last = core.last_heard(r)
        v = track.values if alive else {}
        source, dest = v.get("source_node"), v.get("dest_node")
        where = None
        if alive:
            where = place(self.map, source, dest, travelled_m(track.anchor_odom, track.odometry()))
        lag = core.transmit_lag(r, now)
        roles = self.target_roles()
        knows = v.get("self_know_location") or 0
        return {
            "id": r, "alive": alive, "incarnation": f"{track.incarnation:08x}",
            "last_heard_age": None if last is None else round(now - last, 2),
            "rate": round(track.rate(now, self.period), 2) if alive else 0.0,
            "datagrams": track.datagrams,
            "hears_console": core.hears_me(r),
            "transmit_lag": None if lag is None else round(lag, 1),
            "hears": {str(mate): round(age * TFA_TICK, 1)
                      for mate, age in sorted(track.tfa.items())} if alive else {},
            "source": source, "dest": dest,
            "source_name": None if source is None else self.map.name_of(source),
            "dest_name": None if dest is None else self.map.name_of(dest),
            "base_x": v.get("base_x"), "base_y": v.get("base_y"),
            "pos": None if where is None else [round(where.x, 3), round(where.y, 3)],
            "heading": None if where is None or where.heading is None else round(where.heading, 1),
            "placed": None if where is None else where.how,
            "sees_target": bool(roles and knows & roles),
        }

    def state(self, core: PeerCore, now: float) -> dict[str, Any]:
        cmd = self.command
        return {
            "type": "state",
            "command": None if cmd is None else cmd.text,
            "activity": None if cmd is None else cmd.verb,
            "argument": None if cmd is None else cmd.argument,
            "alist": None if cmd is None else format_alist(cmd.bindings),
            "since": None if self.command_t is None else round(now - self.command_t, 1),
            "robots": [self.robot_state(core, t, now) for _, t in sorted(self.tracks.items())],
            "searched": [list(p) for p in self.knowledge.searched_pairs()],
            "target": self.target(core),
            "remembered_roles": [ROLE_NAMES[r] for r in iter_bits(self.knowledge.know)],
        }
