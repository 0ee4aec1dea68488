"""Stateful test: the peer core against a plain model of the receive rules.

Datagrams from several senders (that reboot now and then, and are now and then
impersonated by another process claiming their id with a newer incarnation) are delivered
in any order, duplicated, replayed, delayed or never; time advances. After every step the
core's storage vector and live set must equal the model's: the membership rules of
docs/protocol.md section 7, written out plainly.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from hivemind.peer import Drop, PeerConfig, PeerCore, make_schema, role_predicate, small_int

SCHEMA = make_schema(["max", "predicate_or"], [small_int("count"), role_predicate("see")])
TIMEOUT = 3.0
LIVE = 2.0  # two of the receiver's periods (1 s)
SENDERS = (1, 2, 3)
RECEIVER = 4


@dataclass
class ModelMate:
    incarnation: int
    sequence: int
    last_heard: float
    alive: bool = True
    challenger: tuple[int, int, float] | None = None  # incarnation, sequence, last heard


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
            if m.alive and self.now >= m.last_heard + TIMEOUT:
                m.alive = False
                self.slots[robot] = None

    @precondition(lambda self: bool(self.pool))
    @rule(data=st.data())
    def deliver(self, data: st.DataObject) -> None:
        i = data.draw(st.integers(0, len(self.pool) - 1), label="datagram")
        raw, s, inc, seq, value = self.pool[i]
        expect, believed = self._model_receive(s, inc, seq)
        got = self.receiver.receive(raw, self.now)
        assert got is expect
        if believed:
            self.slots[s] = value

    def _model_receive(self, s: int, inc: int, seq: int) -> tuple[Drop | None, bool]:
        """The drop reason (or None) and whether the values become the sender's."""
        now = self.now
        m = self.mates.get(s)
        if m is None:
            self.mates[s] = ModelMate(inc, seq, now)
            return None, True
        if m.challenger is not None and now - m.challenger[2] >= LIVE:
            m.challenger = None  # it stopped talking
        live = m.alive and now - m.last_heard < LIVE
        if inc == m.incarnation:
            if seq <= m.sequence:
                return Drop.STALE, False
        elif m.challenger is not None and inc == m.challenger[0] and seq <= m.challenger[1]:
            return Drop.STALE, False
        elif inc < m.incarnation and live:
            return Drop.OLD_INCARNATION, False
        elif live and (m.challenger is None or m.challenger[0] != inc):
            m.challenger = (inc, seq, now)  # held aside: one datagram proves nothing
            return None, False
        else:  # a reboot after silence, or a challenger that kept talking, takes over
            m.incarnation, m.challenger = inc, None
        m.sequence, m.last_heard, m.alive = seq, now, True
        return None, True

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
