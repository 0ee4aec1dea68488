"""The sans-IO peer core: freshness, RFA, TFA, periods, fragments, keys."""

from __future__ import annotations

import random
from typing import Any

import pytest

from hivemind.drivers.clock import ManualClock
from hivemind.drivers.net import open_transport
from hivemind.peer import (
    Died,
    Drop,
    HearsMe,
    Joined,
    Peer,
    PeerConfig,
    PeerCore,
    PeerMisuse,
    Rejoined,
    make_schema,
    raw_bytes,
    role_predicate,
    small_int,
)

SCHEMA = make_schema(
    ["predicate_or", "max", "no_op"],
    [role_predicate("see"), small_int("count"), raw_bytes("blob", max_len=5000)],
)


def core(robot: int, now: float = 0.0, inc: int | None = None, **cfg: Any) -> PeerCore:
    config = PeerConfig(robot_id=robot, **cfg)
    return PeerCore(SCHEMA, config, incarnation=1000 + robot if inc is None else inc, now=now)


def one(c: PeerCore, now: float) -> bytes:
    (d,) = c.tick(now)
    return d


def test_first_datagram_at_once_then_one_per_period_on_a_grid() -> None:
    c = core(1, now=5.0, period=1.0)
    assert c.next_deadline() == 5.0
    sent = []
    # a host that wakes late and irregularly still sends exactly one per period
    for t in [5.0, 5.3, 5.99, 6.2, 6.4, 7.0, 7.0, 8.9, 9.0, 9.05]:
        sent += [(t, d) for d in c.tick(t)]
    assert [t for t, _ in sent] == [5.0, 6.2, 7.0, 8.9, 9.0]
    assert c.stats.skipped_periods == 0
    # a stall of 3.5 periods: one datagram, the missed periods skipped, the grid kept
    assert len(c.tick(13.5)) == 1
    assert c.stats.skipped_periods == 3
    assert c.next_deadline() == 14.0


def test_values_reach_the_sender_slot_and_joint_beliefs() -> None:
    a, b = core(1), core(2)
    a.set_values({"see": 0b01, "count": 4})
    b.set_values({"see": 0b10, "count": 9})
    assert b.receive(one(a, 0.0), 0.01) is None
    assert b.storage("count")[1] == 4 and b.storage("count")[2] == 9
    assert b.joint_beliefs() == {"see": 0b11, "count": 9, "blob": None}
    assert b.events() == [Joined(1, 1001, 0.01)]


def test_stale_and_duplicate_datagrams_are_discarded() -> None:
    a, b = core(1), core(2)
    a.set_value("count", 1)
    d0 = one(a, 0.0)
    a.set_value("count", 2)
    d1 = one(a, 1.0)
    assert b.receive(d1, 1.0) is None
    # older, arrived late: off the line, held aside (it might be the real sender's line after
    # a forged jump), never believed unless its line keeps talking
    assert b.receive(d0, 1.1) is None and b.stats.challenges == 1
    assert b.receive(d1, 1.2) is Drop.STALE  # the same bytes again: a duplicate or replay
    assert b.receive(d0, 1.3) is Drop.STALE
    assert b.storage("count")[1] == 2
    assert b.stats.drops[Drop.STALE] == 2


def test_dead_at_the_timeout_slots_invalid_then_alive_at_next_datagram() -> None:
    a, b = core(1), core(2, timeout=10.0)
    a.set_values({"see": 0b100, "count": 7})
    b.receive(one(a, 0.0), 0.5)
    b.events()
    assert b.next_deadline() == 0.0  # b's own first broadcast is due
    b.tick(0.0)
    assert b.next_deadline() == pytest.approx(1.0)
    b.tick(10.4999)
    assert b.alive() == {1} and b.events() == []
    b.tick(10.5)
    assert b.alive() == set()
    assert b.events() == [Died(1, 0.5, 10.5)]
    assert b.storage("count")[1] is None and b.joint("see") == 0
    # the same incarnation comes back (a partition healed)
    a.tick(1.0)
    (d,) = a.datagrams(11.0)
    assert b.receive(d, 11.0) is None
    assert b.events() == [Rejoined(1, 1001, 11.0, rebooted=False)]
    assert b.joint("see") == 0b100 and b.alive() == {1}


def test_reboot_is_accepted_at_its_first_datagram_and_old_incarnation_rejected() -> None:
    a, b = core(1, inc=111), core(2)
    sent = []
    for t in range(5):
        a.set_value("count", t)
        sent.append(one(a, float(t)))
        b.receive(sent[-1], t + 0.1)
    old = a.datagrams(4.5)  # sequence 5 of the old incarnation, never sent before
    b.events()
    # a crashed after t=4; its reboot speaks more than two periods later
    rebooted = core(1, now=6.5, inc=222)  # counters and clocks restarted
    rebooted.set_value("count", 99)
    assert b.receive(one(rebooted, 6.5), 6.55) is None  # sequence 0 < 4, still accepted
    assert b.events() == [Rejoined(1, 222, 6.55, rebooted=True)]
    assert b.storage("count")[1] == 99
    assert b.receive(sent[2], 6.6) is Drop.OLD_INCARNATION  # a number the old life used
    # a number it never used: held aside (the old life might be displaced, not dead), and
    # never believed, for that life sends nothing more
    assert b.receive(old[0], 6.6) is None
    assert b.storage("count")[1] == 99 and b.incarnation_of(1) == 222


def test_a_newer_incarnation_of_a_live_teammate_must_keep_talking_to_take_over() -> None:
    """One datagram of another incarnation proves nothing (a forgery, a stray process):
    it is held aside, believed only when a second one follows within two periods."""
    a, b = core(1, inc=111), core(2)
    a.set_value("count", 5)
    b.receive(one(a, 0.0), 0.0)
    b.events()
    other = core(1, inc=999)
    other.set_value("count", -7)
    assert b.receive(one(other, 0.5), 0.5) is None
    assert b.storage("count")[1] == 5 and b.incarnation_of(1) == 111 and b.events() == []
    assert b.stats.challenges == 1
    a.set_value("count", 6)
    b.receive(one(a, 1.0), 1.0)  # the real one goes on
    assert b.storage("count")[1] == 6
    other.set_value("count", -8)
    assert b.receive(one(other, 1.5), 1.5) is None  # it kept talking: a reboot after all
    assert b.incarnation_of(1) == 999 and b.storage("count")[1] == -8
    assert b.events() == [Rejoined(1, 999, 1.5, rebooted=True)]
    # the displaced line keeps talking too: it takes its place back at its next datagram
    # (while both talk the slots follow whichever spoke last; when one stops, the other holds)
    a.set_value("count", 7)
    assert b.receive(one(a, 2.0), 2.0) is None
    assert b.incarnation_of(1) == 111 and b.storage("count")[1] == 7
    assert b.events() == [Rejoined(1, 111, 2.0, rebooted=True)]
    assert b.receive(sent_before := one(core(1, inc=50), 2.1), 2.1) is Drop.OLD_INCARNATION
    assert sent_before  # an older life never heard: lives only move forward


def test_tfa_whether_each_teammate_hears_me() -> None:
    a, b = core(1, timeout=2.0), core(2, timeout=2.0)
    b_first = one(b, 0.0)  # leaves before b hears a
    b.receive(one(a, 0.0), 0.0)
    a.receive(b_first, 0.0)
    assert not a.hears_me(2)
    a.receive(one(b, 1.0), 1.0)  # now b's TFA block lists a, heard 1.0 s ago
    assert a.hears_me(2)
    assert [e for e in a.events() if isinstance(e, HearsMe)] == [HearsMe(2, True, 1.0)]
    assert a.transmit_lag(2, 1.5) == pytest.approx(1.5)
    # a -> b breaks (one way): at t=2 b has not heard a for its timeout, and stops listing it
    a.receive(one(b, 2.0), 2.0)
    assert b.alive() == set()
    assert not a.hears_me(2) and a.alive() == {2}
    assert a.events() == [HearsMe(2, False, 2.0)]
    assert a.transmit_lag(2, 2.0) is None


def test_fragmentation_round_trip_under_loss() -> None:
    rng = random.Random(5)
    a = core(1, period=1.0, team_key=b"k")
    b = core(2, period=1.0, team_key=b"k")
    delivered = partial = 0
    expected = None
    for cycle in range(200):
        t = float(cycle)
        blob = rng.randbytes(rng.randrange(0, 3500))
        a.set_value("blob", blob)
        frames = a.tick(t)
        assert all(len(f) <= 1024 for f in frames)
        kept = [f for f in frames if rng.random() < 0.9]
        rng.shuffle(kept)
        for f in kept:
            b.receive(f, t + 0.01)
        b.tick(t + 0.5)
        if len(kept) == len(frames):
            delivered += 1
            expected = blob
        elif kept:
            partial += 1
        # never a partial body: the last complete set, or nothing yet
        assert b.storage("blob")[1] == expected
    b.tick(250.0)
    assert delivered > 100 and partial > 10
    assert b.stats.accepted == delivered
    assert b.stats.drops[Drop.INCOMPLETE] == partial


def test_incomplete_sets_expire_and_change_nothing() -> None:
    a, b = core(1, period=1.0), core(2, period=1.0)
    a.set_value("blob", bytes(2500))
    frames = a.tick(0.0)
    assert len(frames) == 3
    b.receive(frames[0], 0.0)
    b.receive(frames[2], 0.1)
    assert b.next_deadline() == pytest.approx(0.0)  # own first broadcast
    b.tick(0.0)
    assert b.next_deadline() == pytest.approx(1.0)  # expiry of the incomplete set
    b.tick(1.0)
    assert b.stats.drops[Drop.INCOMPLETE] == 1
    assert b.receive(frames[1], 1.1) is None  # a lone straggler starts a new (hopeless) set
    assert b.storage("blob")[1] is None and b.alive() == set()


def test_team_key() -> None:
    keyed, plain = core(1, team_key=b"secret"), core(2)
    other_team = core(3, team_key=b"other")
    receiver = core(4, team_key=b"secret")
    assert receiver.receive(one(plain, 0.0), 0.0) is Drop.MISSING_TAG
    assert receiver.receive(one(other_team, 0.0), 0.0) is Drop.BAD_TAG
    assert receiver.receive(one(keyed, 0.0), 0.0) is None
    assert receiver.alive() == {1}


def test_own_echo_and_id_conflict() -> None:
    a = core(1)
    d = one(a, 0.0)
    assert a.receive(d, 0.0) is Drop.OWN
    twin = core(1, inc=5)
    assert a.receive(one(twin, 0.0), 0.0) is Drop.ID_CONFLICT


def test_schema_mismatch_and_sender_range() -> None:
    other = make_schema(["max"], [small_int("count")])
    stranger = PeerCore(other, PeerConfig(robot_id=1), incarnation=1, now=0.0)
    b = core(2, max_team=3)
    assert b.receive(one(stranger, 0.0), 0.0) is Drop.SCHEMA
    big = core(7)
    assert b.receive(one(big, 0.0), 0.0) is Drop.BAD_SENDER


def test_config_misuse() -> None:
    with pytest.raises(PeerMisuse):
        PeerConfig(robot_id=10)  # max_team 10: ids 0..9
    with pytest.raises(PeerMisuse):
        PeerConfig(robot_id=1, period=0)
    with pytest.raises(PeerMisuse):
        core(1).set_value("nope", 1)
    assert PeerConfig(robot_id=99, max_team=100).max_team == 100


def test_max_team_is_configurable_without_limit() -> None:
    cores = [core(r, max_team=200) for r in range(0, 200, 17)]
    hub = core(199, max_team=200)
    for c in cores:
        c.set_value("count", c.robot_id)
        hub.receive(one(c, 0.0), 0.0)
    assert hub.joint("count") == max(c.robot_id for c in cores)
    assert hub.alive() == {c.robot_id for c in cores}


def test_host_dead_detection_on_an_injected_clock() -> None:
    """Two hosts on mem:// and a manual clock: Died at exactly last-heard + timeout."""
    clock = ManualClock(100.0)
    with open_transport("mem://core-test") as ta, open_transport("mem://core-test") as tb:
        events: list[Any] = []
        a = Peer(core(1, now=100.0, timeout=3.0), ta, clock)
        b = Peer(core(2, now=100.0, timeout=3.0), tb, clock, on_event=events.append)
        for _ in range(6):  # a and b exchange for a few periods
            a.step(0.0)
            b.step(0.0)
            clock.advance(0.5)
        last = b.core.last_heard(1)
        assert last is not None and b.core.alive() == {1}
        b.run(until=last + 10.0)  # a is silent from now on; b sleeps on the clock
        died = [e for e in events if isinstance(e, Died)]
        assert died == [Died(1, last, last + 3.0)]
