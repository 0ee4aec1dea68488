"""Aggregation functions against naive references (section 5.2 and chapter 7)."""

from __future__ import annotations

import statistics
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hivemind.peer import (
    ROLES,
    PeerMisuse,
    corridor_matrix,
    define_default_peer,
    get_aggregator,
    landmark_set,
    register_aggregator,
    role_function,
    role_predicate,
    small_int,
    value_by_index,
)
from hivemind.peer.aggregate import aggregator_names
from hivemind.peer.kinds import Kind, bindings
from hivemind.peer.storage import StorageVectors

PRED = role_predicate("see")
LMK = landmark_set("visited", 11)
MAT = corridor_matrix("searched", 11)
INT = small_int("count")
RF_F = role_function("size_of")
RF_I = role_function("location_of", numeric="int")
BIND = bindings("role_bindings")


def slots(values: st.SearchStrategy[Any]) -> st.SearchStrategy[list[Any]]:
    return st.lists(st.one_of(st.none(), values), min_size=1, max_size=12)


preds = st.integers(0, (1 << ROLES) - 1)
lmks = st.integers(0, (1 << 11) - 1)
ints = st.integers(-(1 << 31), (1 << 31) - 1)
role_fns = st.lists(
    st.one_of(st.none(), st.integers(-1000, 1000)), min_size=ROLES, max_size=ROLES
).map(tuple)
matrices = st.lists(lmks, min_size=11, max_size=11).map(tuple)
binding_lists = st.lists(st.tuples(st.text(max_size=5), preds), max_size=3).map(tuple)


def bit(v: int, b: int) -> bool:
    return bool(v >> b & 1)


def from_bits(flags: list[bool]) -> int:
    return sum(1 << i for i, f in enumerate(flags) if f)


def agg(name: str, s: list[Any], decl: Any) -> Any:
    return get_aggregator(name).fn(s, decl)


@given(slots(preds))
def test_predicate_or(s: list[Any]) -> None:
    valid = [v for v in s if v is not None]
    expect = from_bits([any(bit(v, b) for v in valid) for b in range(ROLES)])
    assert agg("predicate_or", s, PRED) == expect
    assert agg("predicate-or", s, PRED) == expect
    assert agg("set_team_know_location", s, PRED) == expect


@given(slots(lmks))
def test_predicate_or_on_landmarks(s: list[Any]) -> None:
    valid = [v for v in s if v is not None]
    assert agg("predicate_or", s, LMK) == from_bits(
        [any(bit(v, b) for v in valid) for b in range(11)]
    )


@given(slots(preds))
def test_predicate_and(s: list[Any]) -> None:
    valid = [v for v in s if v is not None]
    expect = from_bits([bool(valid) and all(bit(v, b) for v in valid) for b in range(ROLES)])
    assert agg("predicate_and", s, PRED) == expect


@given(slots(preds))
def test_first_non_false(s: list[Any]) -> None:
    expect = tuple(
        next((r for r, v in enumerate(s) if v is not None and bit(v, b)), None)
        for b in range(ROLES)
    )
    assert agg("first_non_false", s, PRED) == expect


@given(slots(lmks))
def test_first_non_false_on_landmarks(s: list[Any]) -> None:
    expect = tuple(
        next((r for r, v in enumerate(s) if v is not None and bit(v, b)), None) for b in range(11)
    )
    assert agg("first_non_false", s, LMK) == expect


@given(slots(role_fns), st.integers(0, 11), st.integers(0, ROLES - 1))
def test_get_value_by_index(s: list[Any], robot: int, role: int) -> None:
    joint = agg("get_value_by_index", s, RF_I)
    stored = s[robot] if robot < len(s) else None
    assert value_by_index(joint, robot) == stored
    assert value_by_index(joint, robot, role) == (None if stored is None else stored[role])
    assert value_by_index(joint, None, role) is None


@given(slots(preds), slots(role_fns))
def test_first_non_false_then_get_value_by_index(see: list[Any], loc: list[Any]) -> None:
    """The seed's idiom: who sees the patient, and where does that robot say it is."""
    n = min(len(see), len(loc))
    see, loc = see[:n], loc[:n]
    who = agg("first_non_false", see, PRED)[3]
    where = value_by_index(agg("get_value_by_index", loc, RF_I), who, 3)
    if who is None:
        assert where is None
    else:
        assert see[who] is not None and bit(see[who], 3)
        assert where == (None if loc[who] is None else loc[who][3])


@pytest.mark.parametrize(
    ("name", "ref"),
    [("mean", statistics.fmean), ("min", min), ("max", max)],
)
@given(s=slots(ints))
def test_numeric_small_int(name: str, ref: Any, s: list[Any]) -> None:
    valid = [v for v in s if v is not None]
    out = agg(name, s, INT)
    if not valid:
        assert out is None
    elif name == "mean":
        assert out == pytest.approx(ref(valid))
    else:
        assert out == ref(valid)


@pytest.mark.parametrize(
    ("name", "ref"),
    [("mean", statistics.fmean), ("min", min), ("max", max)],
)
@given(s=slots(role_fns))
def test_numeric_role_function(name: str, ref: Any, s: list[Any]) -> None:
    out = agg(name, s, RF_F)
    assert len(out) == ROLES
    for r in range(ROLES):
        column = [v[r] for v in s if v is not None and v[r] is not None]
        if not column:
            assert out[r] is None
        else:
            assert out[r] == pytest.approx(ref(column))


@given(slots(ints))
def test_no_op(s: list[Any]) -> None:
    assert agg("no_op", s, INT) is None


@given(slots(binding_lists))
def test_set_alist_bindings(s: list[Any]) -> None:
    valid = [v for v in s if v is not None]
    assert agg("set_alist_bindings", s, BIND) == (valid[0] if valid else ())


@given(slots(matrices))
def test_merge_matrices(s: list[Any]) -> None:
    out = agg("merge_matrices", s, MAT)
    for i in range(11):
        for j in range(11):
            assert bit(out[i], j) == any(v is not None and bit(v[i], j) for v in s)


@given(slots(role_fns))
def test_set_locations(s: list[Any]) -> None:
    out = agg("set_locations", s, RF_I)
    for r in range(ROLES):
        known = [v[r] for v in s if v is not None and v[r] is not None]
        assert out[r] == (known[0] if known else None)


@pytest.mark.parametrize("axis", ["source", "dest", "x", "y"])
@given(s=slots(ints))
def test_set_robot_vects(axis: str, s: list[Any]) -> None:
    assert agg(f"set_robot_{axis}_vect", s, INT) == tuple(s)


@given(st.lists(st.one_of(st.just(-1), st.integers(0, 5)), min_size=10, max_size=10))
def test_invalid_slots_ignored(raw: list[int]) -> None:
    """A storage vector with a custom invalid value (-1) reads as None to aggregation."""
    decl = small_int("count", invalid=-1)
    store = StorageVectors([decl], 10)
    for robot, v in enumerate(raw):
        store.set(0, robot, v)
    view = store.view(0)
    assert [v is None for v in view] == [v == -1 for v in raw]
    valid = [v for v in raw if v != -1]
    assert agg("max", list(view), decl) == (max(valid) if valid else None)
    store.invalidate(3)
    assert store.view(0)[3] is None and store.vector(0)[3] == -1


def test_registry_names_and_misuse() -> None:
    toolkit = ["predicate_or", "predicate_and", "first_non_false", "get_value_by_index"]
    toolkit += ["mean", "min", "max", "no_op", "set_alist_bindings", "merge_matrices"]
    toolkit += ["set_team_know_location", "set_locations", "set_robot_source_vect"]
    toolkit += ["set_robot_dest_vect", "set_robot_x_vect", "set_robot_y_vect"]
    assert set(toolkit) <= set(aggregator_names())
    with pytest.raises(PeerMisuse, match="unknown aggregation function 'nope'.*predicate_or"):
        get_aggregator("nope")
    with pytest.raises(PeerMisuse, match="does not take"):
        define_default_peer("p", 1, ["merge_matrices"], [PRED])
    with pytest.raises(PeerMisuse, match="numbers must be the same"):
        define_default_peer("p", 1, ["no_op", "no_op"], [PRED])
    with pytest.raises(PeerMisuse, match="already registered"):
        register_aggregator("mean")(lambda s, d: None)


def test_task_registers_its_own_aggregator() -> None:
    @register_aggregator("count_true_test_only", frozenset({Kind.ROLE_PREDICATE}), replace=True)
    def count_true(s: Any, decl: Any) -> int:
        return sum(bin(v).count("1") for v in s if v is not None)

    d = define_default_peer("p", 2, ["count-true-test-only"], [PRED])
    spec = d.schema.specs[0]
    assert spec.aggregate([0b11, None, 0b1], spec.decl) == 3
