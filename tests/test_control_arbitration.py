"""Arbitration invariants (seed 6.3.3, 7.5)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hivemind.control import (
    RT,
    STOP,
    Behavior,
    PriorityArbiter,
    behavior,
    priority,
    weighted_average,
    weighted_sum,
)

finite = st.floats(-5, 5, allow_nan=False)
behaviors = st.builds(
    Behavior,
    st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0, 1)),
    st.builds(RT, finite, finite),
)


@given(st.lists(behaviors, max_size=8))
def test_priority_has_exactly_one_winner_the_highest_active(bs: list[Behavior]) -> None:
    result = priority(bs)
    active = [i for i, b in enumerate(bs) if b.active]
    if not active:
        assert result.winner is None and result.motor == STOP
    else:
        assert result.winner == active[0]
        assert result.motor == bs[active[0]].motor


@given(st.lists(behaviors, min_size=1, max_size=8), behaviors)
def test_an_always_active_default_makes_priority_total(bs: list[Behavior], d: Behavior) -> None:
    default = Behavior(1.0, d.motor)
    result = priority([*bs, default])
    assert result.winner is not None


@given(st.lists(behaviors, max_size=8))
def test_weighted_average_of_active_behaviors(bs: list[Behavior]) -> None:
    active = [b for b in bs if b.active]
    result = weighted_average(bs)
    if not active:
        assert result.motor == STOP and result.activation == 0
        return
    total = sum(b.activation for b in active)
    # the reference normalises each weight first, as the naive sum-then-divide rounds a
    # subnormal activation's product away from the motor value (hypothesis found 5e-324)
    rot = sum(b.activation / total * b.motor.rotation for b in active)
    tr = sum(b.activation / total * b.motor.translation for b in active)
    assert math.isclose(result.motor.rotation, rot, abs_tol=1e-9)
    assert math.isclose(result.motor.translation, tr, abs_tol=1e-9)
    # an average lies within the range of what was averaged
    rots = [b.motor.rotation for b in active]
    assert min(rots) - 1e-9 <= result.motor.rotation <= max(rots) + 1e-9


def test_weighted_sum_is_motor_schemas() -> None:
    toward_goal = behavior(0.5, rotation=1.0, translation=0.4)
    avoid = behavior(1.0, rotation=-0.2)
    off = behavior(False, rotation=100.0)
    s = weighted_sum([toward_goal, avoid, off])
    assert s.motor.rotation == pytest.approx(0.3)
    assert s.motor.translation == pytest.approx(0.2)
    assert s.activation == pytest.approx(1.5)


def test_named_priority_arbiter_reports_the_winner() -> None:
    arb = PriorityArbiter(["unwedge", "turn-to", "approach", "follow-corridor"])
    out = arb(behavior(False), behavior(False), behavior(True, 0.1, 0.3), behavior(True, 0, 1))
    assert arb.winner == "approach" and out.motor == RT(0.1, 0.3)
    arb(*(behavior(False) for _ in range(4)))
    assert arb.winner is None
    with pytest.raises(ValueError):
        arb(behavior(True))
