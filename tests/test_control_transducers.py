"""Transducers driven by an injected clock (no sleeping)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from hivemind.control import (
    Changed,
    Delayed,
    FallingEdge,
    Hysteresis,
    Latch,
    Network,
    RisingEdge,
    TrueFor,
    TrueTime,
    UnitDelay,
)
from hivemind.drivers.clock import ManualClock


def test_true_time_counts_seconds_of_continuous_truth() -> None:
    clock = ManualClock(100.0)
    tt = TrueTime()
    assert tt.update(clock.now(), False) == 0.0
    assert tt.update(clock.now(), True) == 0.0
    clock.advance(0.25)
    assert tt.update(clock.now(), True) == 0.25
    clock.advance(0.5)
    assert tt.update(clock.now(), True) == 0.75
    assert tt.update(clock.now(), False) == 0.0  # a glitch resets it
    clock.advance(0.1)
    assert tt.update(clock.now(), True) == 0.0


def test_doorway_needs_a_reading_held_for_a_while() -> None:
    # (> (true-time (> (max left right) threshold)) time-threshold), seed 6.3.1
    clock = ManualClock()
    net = Network()
    sonar = {"left": 0.5, "right": 0.5}
    left = net.source("left", lambda: sonar["left"])
    right = net.source("right", lambda: sonar["right"])
    wide = net.fn("wide", lambda a, b: max(a, b) > 2.0, left, right)
    doorway = net.transduce("doorway", TrueFor(0.25), wide, initial=False)
    seen = []
    for k in range(10):
        sonar["left"] = 3.0 if 2 <= k <= 8 and k != 4 else 0.5  # a glitch at k=4
        net.step(clock.now())
        seen.append(doorway.value)
        clock.advance(0.1)
    assert seen == [False] * 8 + [True, False]


def test_delayed_returns_the_input_from_seconds_ago() -> None:
    d = Delayed(1.0, initial="none")
    outs = [d.update(t / 2, f"x{t}") for t in range(6)]  # t = 0, 0.5, ... 2.5 s
    assert outs == ["none", "none", "x0", "x1", "x2", "x3"]
    d.reset()
    assert d.update(10.0, "y") == "none"


def test_unit_delay_edges_and_changes() -> None:
    u = UnitDelay(0)
    assert [u.update(0, x) for x in (1, 2, 3)] == [0, 1, 2]
    rise, fall, chg = RisingEdge(), FallingEdge(), Changed()
    xs = [False, True, True, False, True]
    assert [rise.update(0, x) for x in xs] == [False, True, False, False, True]
    assert [fall.update(0, x) for x in xs] == [False, False, False, True, False]
    assert [chg.update(0, x) for x in xs] == [False, True, False, True, True]


@given(st.lists(st.floats(-10, 10), max_size=40))
def test_hysteresis_only_switches_past_the_thresholds(xs: list[float]) -> None:
    h = Hysteresis(low=-1.0, high=1.0)
    state = False
    for x in xs:
        out = h.update(0, x)
        if x >= 1.0:
            assert out
        elif x <= -1.0:
            assert not out
        else:
            assert out == state  # between the thresholds it holds
        state = out


def test_latch_set_reset_and_priority() -> None:
    latch = Latch()
    assert latch.update(0, True) is True
    assert latch.update(0, False, False) is True
    assert latch.update(0, True, True) is False  # reset wins by default
    set_wins = Latch(reset_wins=False)
    assert set_wins.update(0, True, True) is True
    set_wins.reset()
    assert set_wins.update(0, False, False) is False
