"""Roles, rolesets, predicates and functions."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hivemind.roles import (
    FULL,
    ROLE_COUNT,
    ROLE_NAMES,
    Role,
    format_roleset,
    function_vector,
    has_role,
    iter_bits,
    predicate_where,
    proposition,
    role,
    roles_in,
    roleset,
    threshold,
)


def test_thirty_two_roles_named_once() -> None:
    assert ROLE_COUNT == 32 == len(Role) == len(set(ROLE_NAMES))
    assert [r.value for r in Role] == list(range(32))
    for name in ("agent", "patient", "object", "source", "destination", "activity"):
        assert name in ROLE_NAMES
    assert Role.NEXT_LANDMARK.label == "next_landmark"


def test_roleset_is_a_bit_mask() -> None:
    assert roleset() == 0
    assert roleset(Role.AGENT) == 1
    assert roleset(Role.OBJECT, Role.PATIENT) == 0b110 == roleset("object", "patient")
    assert roleset(*Role) == FULL
    assert format_roleset(roleset("object", "agent")) == "{agent, object}"
    with pytest.raises(ValueError, match="unknown role"):
        role("nobody")


@given(st.integers(0, FULL))
def test_rolesets_round_trip_through_role_lists(mask: int) -> None:
    assert roleset(*roles_in(mask)) == mask
    assert list(iter_bits(mask)) == [r.value for r in roles_in(mask)]
    assert all(has_role(mask, r) for r in roles_in(mask))


def test_predicates_and_functions() -> None:
    assert proposition(True) == FULL and proposition(False) == 0
    assert predicate_where([False, True, True]) == roleset("patient", "object")
    distance = function_vector(99.0, {Role.OBJECT: 0.5, "teammate": 3.0})
    assert len(distance) == 32 and distance[Role.OBJECT] == 0.5 and distance[0] == 99.0
    assert threshold(distance, lambda d: d < 1.0) == roleset("object")
    with pytest.raises(ValueError):
        predicate_where([True] * 33)
