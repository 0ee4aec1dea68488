"""The peer core: broadcast-and-aggregate with failure awareness, without I/O.

Like h11, the core never touches a socket or a clock. The host feeds it
``receive(datagram, now)``, calls ``tick(now)`` (which returns the datagrams to
send) no later than ``next_deadline()``, and drains ``events()``. Tests drive
it with plain numbers for time, so timeouts are checked exactly.

One cycle, as in the seed: every ``period`` the robot broadcasts all its shared
values, changed or not, with a TFA block; incoming values go to the sender's
slot of each storage vector; ``joint_beliefs()`` combines the slots with each
value's aggregation function. Periods are kept on a fixed grid
(``next = previous + period``), so a robot sends exactly one datagram per
period however late its host wakes; a period missed entirely (a hung host) is
skipped and counted, never sent twice.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hivemind.peer.awareness import Awareness, MembershipEvent
from hivemind.peer.errors import Drop, Malformed, PeerMisuse
from hivemind.peer.reassembly import Reassembler
from hivemind.peer.schema import Schema
from hivemind.peer.storage import StorageVectors
from hivemind.peer.wire import (
    MAX_DATAGRAM,
    DecodedBlock,
    Tagger,
    build,
    decode_tfa,
    decode_values,
    encode_body,
    parse,
)


@dataclass(frozen=True)
class PeerConfig:
    robot_id: int
    max_team: int = 10
    period: float = 1.0
    timeout: float = 10.0
    team_key: bytes | None = None
    max_datagram: int = MAX_DATAGRAM
    reassembly_timeout: float | None = None  # default: one period
    tfa_threshold: float | None = None  # default: the dead timeout

    def __post_init__(self) -> None:
        if not 1 <= self.max_team <= 65536:
            raise PeerMisuse(f"max_team must be 1..65536, got {self.max_team}")
        if not 0 <= self.robot_id < self.max_team:
            raise PeerMisuse(f"robot id {self.robot_id} outside 0..{self.max_team - 1}")
        if not (self.period > 0 and self.timeout > 0):
            raise PeerMisuse("period and timeout must be positive")
        if self.team_key is not None and not self.team_key:
            raise PeerMisuse("an empty team key is no key; pass None")


@dataclass
class PeerStats:
    sent_datagrams: int = 0
    sent_bytes: int = 0
    periods: int = 0
    skipped_periods: int = 0
    received: int = 0
    accepted: int = 0
    fragments_held: int = 0
    challenges: int = 0  # datagrams held aside, off the current line (candidates)
    drops: Counter[Drop] = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        return {
            "sent_datagrams": self.sent_datagrams,
            "sent_bytes": self.sent_bytes,
            "periods": self.periods,
            "skipped_periods": self.skipped_periods,
            "received": self.received,
            "accepted": self.accepted,
            "fragments_held": self.fragments_held,
            "challenges": self.challenges,
            "drops": {d.value: n for d, n in sorted(self.drops.items(), key=lambda x: x[0].value)},
        }


class PeerCore:
    def __init__(self, schema: Schema, config: PeerConfig, *, incarnation: int, now: float) -> None:
        if not 0 <= incarnation <= 0xFFFFFFFF:
            raise PeerMisuse("incarnation ids are u32")
        self.schema = schema
        self.config = config
        self.robot_id = config.robot_id
        self.incarnation = incarnation
        self.sequence = 0
        self.stats = PeerStats()
        self._decls = schema.decls
        self._tagger = Tagger(config.team_key) if config.team_key is not None else None
        self._max_team = config.max_team
        self._storage = StorageVectors(schema.decls, config.max_team)
        self._last_block: dict[int, DecodedBlock] = {}  # per sender: what it last sent
        self._aware = Awareness(
            config.robot_id,
            config.timeout,
            config.tfa_threshold if config.tfa_threshold is not None else config.timeout,
            config.period,
        )
        self._reasm = Reassembler(
            config.reassembly_timeout if config.reassembly_timeout is not None else config.period,
            self._count_incomplete,
        )
        self._next_send = now

    # ------------------------------------------------------------ local values

    def set_value(self, name: str, value: Any) -> None:
        i = self.schema.position(name)
        self._storage.set(i, self.robot_id, self._decls[i].canonical(value))

    def set_values(self, values: Mapping[str, Any]) -> None:
        for name, value in values.items():
            self.set_value(name, value)

    def local_value(self, name: str) -> Any:
        return self._storage.get(self.schema.position(name), self.robot_id)

    # ------------------------------------------------------------ input

    def receive(self, data: bytes, now: float) -> Drop | None:
        """Take one datagram; returns the drop reason, or None if it was used."""
        self.stats.received += 1
        try:
            h, payload = parse(data, self._tagger)
            if h.sender >= self._max_team:
                raise Malformed(Drop.BAD_SENDER, f"sender {h.sender}")
            if h.sender == self.robot_id:
                raise Malformed(Drop.OWN if h.incarnation == self.incarnation else Drop.ID_CONFLICT)
            if h.schema_id != self.schema.schema_id:
                raise Malformed(Drop.SCHEMA, f"schema {h.schema_id:#010x}")
            digest = hash(data)
            why = self._aware.classify(h.sender, h.incarnation, h.sequence, now, digest)
            if why is not None:
                raise Malformed(why)
            body = payload if h.frag_count == 1 else self._reasm.add(h, payload, now)
            if body is None:
                self._aware.remember(h.sender, digest)
                self.stats.fragments_held += 1
                return None
            tfa, pos = decode_tfa(body)
            decoded = decode_values(body[pos:], self._decls, self._last_block.get(h.sender))
        except Malformed as exc:
            self.stats.drops[exc.reason] += 1
            return exc.reason
        self._aware.remember(h.sender, digest)
        self._last_block[h.sender] = decoded
        if self._aware.accept(h.sender, h.incarnation, h.sequence, tfa, now):
            self._storage.store(h.sender, decoded.values)
            self.stats.accepted += 1
        else:  # off the sender's current line: held aside until that line keeps talking
            self.stats.challenges += 1
        return None

    # ------------------------------------------------------------ time

    def tick(self, now: float) -> list[bytes]:
        """Run timeouts due by ``now``; returns the datagrams to broadcast now (maybe none)."""
        for robot in self._aware.expire(now):
            self._storage.invalidate(robot)
            self._reasm.forget(robot)
        self._reasm.expire(now)
        if now < self._next_send:
            return []
        out = self.datagrams(now)
        self.sequence += 1
        self.stats.periods += 1
        self._next_send += self.config.period
        if self._next_send <= now:
            missed = math.floor((now - self._next_send) / self.config.period) + 1
            self.stats.skipped_periods += missed
            self._next_send += missed * self.config.period
        return out

    def datagrams(self, now: float) -> list[bytes]:
        """This period's datagrams (the current values under the current sequence number)."""
        body = encode_body(
            self._aware.tfa_block(now), self._storage.row(self.robot_id), self._decls
        )
        out = build(
            body,
            sender=self.robot_id,
            incarnation=self.incarnation,
            sequence=self.sequence,
            schema_id=self.schema.schema_id,
            tagger=self._tagger,
            max_datagram=self.config.max_datagram,
        )
        self.stats.sent_datagrams += len(out)
        self.stats.sent_bytes += sum(map(len, out))
        return out

    def next_deadline(self) -> float:
        """The latest time by which ``tick`` must be called again."""
        times = [self._next_send]
        for t in (self._aware.next_deadline(), self._reasm.next_expiry()):
            if t is not None:
                times.append(t)
        return min(times)

    def events(self) -> list[MembershipEvent]:
        out, self._aware.events = self._aware.events, []
        return out

    # ------------------------------------------------------------ joint beliefs

    def joint_beliefs(self) -> dict[str, Any]:
        storage = self._storage
        return {
            spec.name: spec.aggregate(storage.view(i), spec.decl)
            for i, spec in enumerate(self.schema.specs)
        }

    def joint(self, name: str) -> Any:
        i = self.schema.position(name)
        spec = self.schema.specs[i]
        return spec.aggregate(self._storage.view(i), spec.decl)

    def storage(self, name: str) -> tuple[Any, ...]:
        return self._storage.vector(self.schema.position(name))

    # ------------------------------------------------------------ awareness

    def alive(self) -> frozenset[int]:
        """Teammates currently alive (not counting this robot)."""
        return frozenset(r for r, m in self._aware.mates.items() if m.alive)

    def last_heard(self, robot: int) -> float | None:
        m = self._aware.mates.get(robot)
        return None if m is None else m.last_heard

    def incarnation_of(self, robot: int) -> int | None:
        m = self._aware.mates.get(robot)
        return None if m is None else m.incarnation

    def hears_me(self, robot: int) -> bool:
        m = self._aware.mates.get(robot)
        return m is not None and m.hears_me

    def transmit_lag(self, robot: int, now: float) -> float | None:
        return self._aware.transmit_lag(robot, now)

    def _count_incomplete(self) -> None:
        self.stats.drops[Drop.INCOMPLETE] += 1
