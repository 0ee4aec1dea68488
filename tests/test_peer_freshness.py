"""Freshness by lines (docs/protocol.md section 7): no datagram locks a live robot out, a
forger that stops is forgotten at the real sender's next datagram, an old life stays dead.
Each test names the rule it holds; switching that rule off makes it fail."""

from __future__ import annotations

from typing import Any

from hivemind.peer import (
    Died,
    Drop,
    Joined,
    PeerConfig,
    PeerCore,
    Rejoined,
    make_schema,
    raw_bytes,
    small_int,
)

SCHEMA = make_schema(["max"], [small_int("count")])
MAX_SEQUENCE = 0xFFFFFFFF


def core(robot: int, inc: int, now: float = 0.0, **cfg: Any) -> PeerCore:
    return PeerCore(SCHEMA, PeerConfig(robot_id=robot, **cfg), incarnation=inc, now=now)


def forged(robot: int, inc: int, sequence: int, value: int, now: float) -> bytes:
    """What anyone can send to a keyless team: any id, incarnation and sequence."""
    fake = core(robot, inc, now)
    fake.sequence = sequence
    fake.set_value("count", value)
    (d,) = fake.tick(now)
    return d


def sends(c: PeerCore, value: int, now: float) -> bytes:
    c.set_value("count", value)
    (d,) = c.tick(now)
    return d


def test_sequence_window_one_max_sequence_datagram_locks_nobody_out() -> None:
    a, b = core(1, 500), core(2, 900)
    for t in range(3):
        assert b.receive(sends(a, t, float(t)), t + 0.05) is None
    b.events()
    # the lock-out of version 2: this was taken, and every real datagram after it was stale
    assert b.receive(forged(1, 500, MAX_SEQUENCE, -666, 3.2), 3.2) is None
    assert b.storage("count")[1] == 2 and b.stats.challenges == 1  # held aside, not believed
    for t in range(3, 15):
        assert b.receive(sends(a, t, float(t)), t + 0.05) is None
        b.tick(t + 0.5)
        assert b.storage("count")[1] == t
    assert b.alive() == {1} and not any(isinstance(e, Died) for e in b.events())


def test_sequence_window_is_the_periods_since_the_line_was_heard() -> None:
    a, b = core(1, 500), core(2, 900)
    assert b.receive(sends(a, 0, 0.0), 0.0) is None
    # two periods later the sender may have used two more numbers, not three
    assert b.receive(forged(1, 500, 4, -1, 2.0), 2.0) is None
    assert b.storage("count")[1] == 0  # ahead of the window: only a candidate
    assert b.receive(forged(1, 500, 3, -2, 2.0), 2.0) is None
    assert b.storage("count")[1] == -2  # 0 + 1 + 2 periods: in the window
    # datagrams lost for five periods: the real one's jump of six is still in the window
    a.tick(1.0), a.tick(2.0), a.tick(3.0), a.tick(4.0), a.tick(5.0)
    assert b.receive(sends(a, 6, 6.0), 7.0) is None and b.storage("count")[1] == 6


def test_a_forger_pushing_the_line_ahead_loses_it_at_the_real_senders_next_datagrams() -> None:
    """A stream of forgeries, each the next number: they are believed while they come (no key
    tells them apart), the real sender's line is held as candidate, then rival, and it is
    current again at its first datagram after the forger stops."""
    a, b = core(1, 500), core(2, 900)
    assert b.receive(sends(a, 0, 0.0), 0.0) is None
    forged_sequence = 0
    for t in range(1, 6):
        for k in range(4):  # four forgeries a period, each one number past the last
            forged_sequence += 1
            b.receive(forged(1, 500, forged_sequence, -100 - t, t + 0.1 * k), t + 0.1 * k)
        assert b.receive(sends(a, t, float(t) + 0.5), t + 0.5) is None
    assert b.storage("count")[1] == 5  # the real one spoke last: its line holds the slot
    a_next = sends(a, 6, 6.0)
    assert b.receive(a_next, 6.0) is None and b.storage("count")[1] == 6
    assert b.alive() == {1} and b.incarnation_of(1) == 500


def test_rival_a_displaced_robot_is_back_at_its_first_datagram_after_the_impersonator() -> None:
    a, b = core(1, 500), core(2, 900)
    for t in range(4):
        b.receive(sends(a, t, float(t)), t + 0.05)
    impostor = core(1, 0xFFFFFFF0, now=3.2, period=0.5)
    for t in (3.2, 3.7):  # it keeps talking: it takes over
        b.receive(sends(impostor, -9, t), t)
    assert b.incarnation_of(1) == 0xFFFFFFF0 and b.storage("count")[1] == -9
    b.events()
    assert b.receive(sends(a, 4, 4.0), 4.05) is None  # the rival's next datagram
    assert b.incarnation_of(1) == 500 and b.storage("count")[1] == 4
    assert b.events() == [Rejoined(1, 500, 4.05, rebooted=True)]


def test_retired_lives_an_old_incarnation_is_not_taken_back_by_replay_after_a_crash() -> None:
    """Robot 1 reboots (500 -> 600), then crashes for good; replays of its first life come
    while its second is silent. Version 2 took them (a phantom until the dead timeout)."""
    a, b = core(1, 500), core(2, 900, timeout=10.0)
    first_life = [sends(a, t, float(t)) for t in range(3)]
    for t, d in enumerate(first_life):
        b.receive(d, t + 0.05)
    again = core(1, 600, now=5.0)
    for t in (5.0, 6.0, 7.0):
        b.receive(sends(again, 60, t), t + 0.05)
    assert b.incarnation_of(1) == 600
    b.events()
    for k in range(40):  # it crashed at 7: replays, one every half period, to 27 s
        t = 9.0 + k / 2
        assert b.receive(first_life[k % 3], t) is Drop.OLD_INCARNATION
        b.tick(t)
    assert b.incarnation_of(1) == 600 and b.alive() == frozenset()
    assert b.events() == [Died(1, 7.05, 17.5)]  # the dead timeout, at the tick after it


def test_forward_lives_an_unknown_older_life_is_refused_once_the_current_was_confirmed() -> None:
    b = core(2, 900)
    newer = core(1, 700)
    for t in (0.0, 1.0):
        b.receive(sends(newer, 7, t), t)
    older = core(1, 650, now=1.5)
    for t in (1.5, 2.5):
        assert b.receive(sends(older, 6, t), t) is Drop.OLD_INCARNATION


def test_forward_lives_a_single_forged_join_does_not_hold_the_real_robot_out() -> None:
    """The first datagram a receiver ever hears of id 1 is forged, with a huge incarnation:
    heard once, it is unconfirmed, and the real robot's line, which keeps talking, wins."""
    b = core(2, 900)
    assert b.receive(forged(1, 0xFFFFFFF0, 0, -666, 0.0), 0.0) is None
    assert b.events() == [Joined(1, 0xFFFFFFF0, 0.0)]
    a = core(1, 500, now=0.5)
    b.receive(sends(a, 1, 0.5), 0.5)
    assert b.receive(sends(a, 2, 1.5), 1.5) is None
    assert b.incarnation_of(1) == 500 and b.storage("count")[1] == 2


def test_console_spoof_the_real_console_holds_its_slot_once_the_spoofer_stops() -> None:
    """A keyless spoofer sends as the console (id 0) under the console's own incarnation,
    each datagram one number past the larger of the console's and its own."""
    console, robot = core(0, 42), core(1, 900)
    robot.receive(sends(console, 1, 0.0), 0.0)
    spoof_sequence = 0
    for period in range(1, 11):  # ten periods, two spoofs a period
        real_sequence = console.sequence
        robot.receive(sends(console, 1, float(period)), float(period))
        for t in (period + 0.25, period + 0.75):
            spoof_sequence = max(spoof_sequence, real_sequence) + 1
            robot.receive(forged(0, 42, spoof_sequence, -5, t), t)
    assert robot.storage("count")[0] == -5  # believed while it sends: nothing tells it apart
    assert robot.receive(sends(console, 1, 11.0), 11.0) is None  # its first after the spoofs
    assert robot.storage("count")[0] == 1 and robot.alive() == {0}


def test_replays_the_same_bytes_again_are_stale_whatever_their_numbers() -> None:
    a, b = core(1, 500), core(2, 900)
    kept = [sends(a, t, float(t)) for t in range(3)]
    for t, d in enumerate(kept):
        b.receive(d, t + 0.05)
    for d in kept:
        assert b.receive(d, 3.0) is Drop.STALE
    assert b.stats.challenges == 0


def test_fragments_a_fragmented_newcomer_is_judged_once_its_set_is_complete() -> None:
    """Fragments pass freshness by their headers; the line decision is the completed set's:
    a newer life's first set is held aside, its second makes it current."""
    blob_schema = make_schema(["no_op"], [raw_bytes("blob", max_len=200)])

    def peer(robot: int, inc: int, now: float = 0.0) -> PeerCore:
        config = PeerConfig(robot_id=robot, max_datagram=60)
        return PeerCore(blob_schema, config, incarnation=inc, now=now)

    old, b = peer(1, 500), peer(2, 900)
    old.set_value("blob", b"x" * 100)
    for d in old.tick(0.0):
        b.receive(d, 0.0)
    assert b.storage("blob")[1] == b"x" * 100
    new = peer(1, 600, now=0.5)
    for t, blob in ((0.5, b"y" * 100), (1.5, b"z" * 100)):
        new.set_value("blob", blob)
        frames = new.tick(t)
        assert len(frames) > 1
        for d in reversed(frames):  # any order
            assert b.receive(d, t) is None
        if t == 0.5:
            assert b.storage("blob")[1] == b"x" * 100 and b.stats.challenges == 1
    assert b.incarnation_of(1) == 600 and b.storage("blob")[1] == b"z" * 100
