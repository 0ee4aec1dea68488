"""Stateful test: the peer core against a plain model of the receive rules.

Datagrams from several senders (that reboot now and then, and are now and then
impersonated by another process claiming their id with a newer incarnation) are delivered
in any order, duplicated, replayed, delayed or never; time advances. After every step the
core's storage vector and live set must equal the model's: the membership rules of
docs/protocol.md section 7, written out plainly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from hivemind.peer import Drop, PeerConfig, PeerCore, make_schema, role_predicate, small_int

SCHEMA = make_schema(["max", "predicate_or"], [small_int("count"), role_predicate("see")])
TIMEOUT = 3.0
PERIOD = 1.0  # the receiver's
LIVE = 2.0  # two of the receiver's periods
SEEN = 32
SENDERS = (1, 2, 3)
RECEIVER = 4


@dataclass
class ModelLine:
    incarnation: int
    sequence: int
    heard: float

    def extended_by(self, inc: int, seq: int, now: float) -> bool:
        return inc == self.incarnation and 0 < seq - self.sequence <= 1 + int(
            (now - self.heard) // PERIOD)

    def talking(self, now: float) -> bool:
        return now - self.heard < LIVE


@dataclass
class ModelMate:
    line: ModelLine  # the current line
    alive: bool = True
    confirmed: bool = False
    rival: ModelLine | None = None
    candidate: ModelLine | None = None
    retired: dict[int, int] = field(default_factory=dict)
    seen: list[bytes] = field(default_factory=list)  # the last SEEN datagrams taken


class PeerModel(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.now = 0.0
        self.next_inc = 1
        self.senders: dict[int, PeerCore] = {}
        for s in SENDERS:
            self._boot(s)
        self.receiver = PeerCore(
            SCHEMA, PeerConfig(robot_id=RECEIVER, timeout=TIMEOUT), incarnation=999, now=0.0
        )
        self.pool: list[tuple[bytes, int, int, int, int]] = []
        self.mates: dict[int, ModelMate] = {}
        self.slots: dict[int, int | None] = {}

    def _boot(self, s: int) -> None:
        cfg = PeerConfig(robot_id=s, period=1e-6, timeout=TIMEOUT)
        self.senders[s] = PeerCore(SCHEMA, cfg, incarnation=self.next_inc, now=self.now)
        self.next_inc += 1

    @rule(s=st.sampled_from(SENDERS), value=st.integers(-5, 5))
    def send(self, s: int, value: int) -> None:
        c = self.senders[s]
        c.set_value("count", value)
        for d in c.tick(self.now):
            self.pool.append((d, s, c.incarnation, c.sequence - 1, value))

    @rule(s=st.sampled_from(SENDERS))
    def reboot(self, s: int) -> None:
        self._boot(s)

    @rule(s=st.sampled_from(SENDERS), value=st.integers(-5, 5))
    def impersonate(self, s: int, value: int) -> None:
        """Another process (a key holder) sends one datagram as ``s``, newer incarnation."""
        fake = PeerCore(SCHEMA, PeerConfig(robot_id=s, period=1e-6, timeout=TIMEOUT),
                        incarnation=self.next_inc + 1000, now=self.now)
        fake.set_value("count", value)
        for d in fake.tick(self.now):
            self.pool.append((d, s, fake.incarnation, 0, value))

    @rule(dt=st.sampled_from([0.01, 0.5, 1.0, 2.9, 3.0, 5.0]))
    def advance(self, dt: float) -> None:
        self.now += dt
        self.receiver.tick(self.now)
        for robot, m in self.mates.items():
            # The deadline as the core computes it (last heard + timeout): in floating point
            # ``now - last >= T`` and ``now >= last + T`` can differ at the boundary.
            if m.alive and self.now >= m.line.heard + TIMEOUT:
                m.alive = False
                self.slots[robot] = None

    @precondition(lambda self: bool(self.pool))
    @rule(data=st.data())
    def deliver(self, data: st.DataObject) -> None:
        i = data.draw(st.integers(0, len(self.pool) - 1), label="datagram")
        raw, s, inc, seq, value = self.pool[i]
        expect, believed = self._model_receive(s, inc, seq, raw)
        got = self.receiver.receive(raw, self.now)
        assert got is expect
        if believed:
            self.slots[s] = value

    def _model_receive(self, s: int, inc: int, seq: int, raw: bytes) -> tuple[Drop | None, bool]:
        """The drop reason (or None) and whether the values become the sender's."""
        now = self.now
        m = self.mates.get(s)
        if m is None:
            self.mates[s] = ModelMate(ModelLine(inc, seq, now), seen=[raw])
            return None, True
        why = self._model_drop(m, inc, seq, raw)
        if why is not None:
            return why, False
        m.seen = (m.seen + [raw])[-SEEN:]
        rival = m.rival if m.rival is not None and m.rival.talking(now) else None
        candidate = m.candidate if m.candidate is not None and m.candidate.talking(now) else None
        live = m.alive and m.line.talking(now)
        if m.line.extended_by(inc, seq, now):
            m.line, m.alive, m.confirmed = ModelLine(inc, seq, now), True, True
        elif any(x is not None and x.extended_by(inc, seq, now) for x in (rival, candidate)):
            self._switch(m, inc, seq, live, confirmed=True)
        elif inc > m.line.incarnation and inc not in m.retired and not live:
            self._switch(m, inc, seq, live, confirmed=False)  # a reboot after silence
        else:
            m.candidate = ModelLine(inc, seq, now)  # held aside: one datagram proves nothing
            return None, False
        return None, True

    def _model_drop(self, m: ModelMate, inc: int, seq: int, raw: bytes) -> Drop | None:
        now = self.now
        rival = m.rival if m.rival is not None and m.rival.talking(now) else None
        off_line = not m.line.extended_by(inc, seq, now) and not (
            rival is not None and rival.extended_by(inc, seq, now))
        if off_line and inc != m.line.incarnation:
            high = m.retired.get(inc)
            if high is not None and seq <= high:
                return Drop.OLD_INCARNATION
            if high is None and inc < m.line.incarnation and m.confirmed:
                return Drop.OLD_INCARNATION
        return Drop.STALE if raw in m.seen else None

    def _switch(self, m: ModelMate, inc: int, seq: int, live: bool, *, confirmed: bool) -> None:
        old = m.line
        if old.incarnation != inc:
            m.retired[old.incarnation] = max(old.sequence, m.retired.get(old.incarnation, -1))
            while len(m.retired) > 4:
                del m.retired[min(m.retired)]
        m.rival, m.candidate = (old if live else None), None
        m.line, m.alive, m.confirmed = ModelLine(inc, seq, self.now), True, confirmed

    @invariant()
    def same_beliefs(self) -> None:
        vector = self.receiver.storage("count")
        for s in SENDERS:
            assert vector[s] == self.slots.get(s)
        assert self.receiver.alive() == {r for r, m in self.mates.items() if m.alive}
        live = [v for v in self.slots.values() if v is not None]
        assert self.receiver.joint("count") == (max(live) if live else None)


PeerModel.TestCase.settings = settings(max_examples=60, stateful_step_count=40, deadline=None)
TestPeerModel = PeerModel.TestCase
