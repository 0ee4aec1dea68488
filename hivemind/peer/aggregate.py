"""Aggregation functions: storage vector -> joint belief (section 5.2).

An aggregation function takes a storage vector (``slots[robot_id]`` is that
robot's latest value, ``None`` where the slot is invalid: never heard, dead, or
the robot sent its "nogood" value) and the value's declaration, and returns the
joint belief. Invalid slots are always skipped; the robot's own value sits in
its own slot like everyone else's.

The toolkit of the seed is registered here under its names (hyphens or
underscores both work: ``predicate-or`` is ``predicate_or``), with the
chapter 7 functions used by the tasks and the console. Tasks add their own
with ``register_aggregator``.

Conventions for an empty team (no valid slot): bit-vector functions give 0,
numeric ones ``None``, bindings ``()``, matrices all zeros.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from hivemind.peer.errors import PeerMisuse
from hivemind.peer.kinds import ROLES, Kind, ValueDecl

Slots = Sequence[Any]
Aggregator = Callable[[Slots, ValueDecl], Any]
F = TypeVar("F", bound=Aggregator)

ANY_KIND: frozenset[Kind] = frozenset(Kind)
_BITS = frozenset({Kind.ROLE_PREDICATE, Kind.LANDMARK_SET})
_NUMERIC = frozenset({Kind.SMALL_INT, Kind.ROLE_FUNCTION})


@dataclass(frozen=True)
class AggregatorInfo:
    name: str
    fn: Aggregator
    kinds: frozenset[Kind]


_REGISTRY: dict[str, AggregatorInfo] = {}


def _key(name: str) -> str:
    return name.replace("-", "_")


def register_aggregator(
    name: str, kinds: frozenset[Kind] = ANY_KIND, *, replace: bool = False
) -> Callable[[F], F]:
    """Decorator: make ``fn`` available to schemas under ``name``."""

    def deco(fn: F) -> F:
        key = _key(name)
        if key in _REGISTRY and not replace:
            raise PeerMisuse(f"aggregation function {name!r} is already registered")
        _REGISTRY[key] = AggregatorInfo(key, fn, frozenset(kinds))
        return fn

    return deco


def get_aggregator(name: str) -> AggregatorInfo:
    try:
        return _REGISTRY[_key(name)]
    except KeyError:
        raise PeerMisuse(
            f"unknown aggregation function {name!r}; known: {', '.join(aggregator_names())}"
        ) from None


def aggregator_names() -> list[str]:
    return sorted(_REGISTRY)


def _bits_width(decl: ValueDecl) -> int:
    return ROLES if decl.kind is Kind.ROLE_PREDICATE else decl.landmarks


# ---------------------------------------------------------------- section 5.2 toolkit


@register_aggregator("predicate_or", _BITS)
def predicate_or(slots: Slots, decl: ValueDecl) -> int:
    """Bitwise OR: true for a role if at least one robot believes it."""
    out = 0
    for v in slots:
        if v is not None:
            out |= v
    return out


@register_aggregator("predicate_and", _BITS)
def predicate_and(slots: Slots, decl: ValueDecl) -> int:
    """Bitwise AND over the valid slots: true iff every live robot believes it."""
    out: int | None = None
    for v in slots:
        if v is not None:
            out = v if out is None else out & v
    return 0 if out is None else out


@register_aggregator("first_non_false", _BITS)
def first_non_false(slots: Slots, decl: ValueDecl) -> tuple[int | None, ...]:
    """Per role (or landmark): the lowest robot id whose bit is set, else None."""
    width = _bits_width(decl)
    out: list[int | None] = [None] * width
    pending = (1 << width) - 1
    for robot, v in enumerate(slots):
        if v is None:
            continue
        fresh = v & pending
        while fresh:
            low = fresh & -fresh
            out[low.bit_length() - 1] = robot
            fresh ^= low
        pending &= ~v
        if not pending:
            break
    return tuple(out)


@register_aggregator("get_value_by_index")
def get_value_by_index(slots: Slots, decl: ValueDecl) -> dict[int, Any]:
    """Every valid value by robot id; query it with ``value_by_index``."""
    return {robot: v for robot, v in enumerate(slots) if v is not None}


def value_by_index(joint: dict[int, Any], robot: int | None, role: int | None = None) -> Any:
    """The value robot ``robot`` reports (for ``role`` of a role function); None if unknown.

    Typically ``robot`` comes from ``first_non_false`` of a predicate.
    """
    if robot is None:
        return None
    value = joint.get(robot)
    if value is None or role is None:
        return value
    return value[role]


def _per_role(slots: Slots, combine: Callable[[list[Any]], Any]) -> tuple[Any, ...]:
    columns: list[list[Any]] = [[] for _ in range(ROLES)]
    for v in slots:
        if v is None:
            continue
        for r, x in enumerate(v):
            if x is not None:
                columns[r].append(x)
    return tuple(combine(c) if c else None for c in columns)


def _numeric(slots: Slots, decl: ValueDecl, combine: Callable[[list[Any]], Any]) -> Any:
    if decl.kind is Kind.ROLE_FUNCTION:
        return _per_role(slots, combine)
    values = [v for v in slots if v is not None]
    return combine(values) if values else None


@register_aggregator("mean", _NUMERIC)
def mean(slots: Slots, decl: ValueDecl) -> Any:
    """Average over robots (per role for a role function)."""
    return _numeric(slots, decl, lambda xs: sum(xs) / len(xs))


@register_aggregator("min", _NUMERIC)
def minimum(slots: Slots, decl: ValueDecl) -> Any:
    return _numeric(slots, decl, min)


@register_aggregator("max", _NUMERIC)
def maximum(slots: Slots, decl: ValueDecl) -> Any:
    return _numeric(slots, decl, max)


@register_aggregator("no_op")
def no_op(slots: Slots, decl: ValueDecl) -> None:
    """Placeholder for values this team member shares but does not combine."""
    return None


# ---------------------------------------------------------------- chapter 7


@register_aggregator("set_alist_bindings", frozenset({Kind.BINDINGS}))
def set_alist_bindings(slots: Slots, decl: ValueDecl) -> tuple[tuple[str, int], ...]:
    """The role bindings of the lowest-id sender (the console, id 0, when it is alive)."""
    for v in slots:
        if v is not None:
            return tuple(v)
    return ()


@register_aggregator("merge_matrices", frozenset({Kind.CORRIDOR_MATRIX}))
def merge_matrices(slots: Slots, decl: ValueDecl) -> tuple[int, ...]:
    """Row-wise OR: corridors searched by the team."""
    rows = [0] * decl.landmarks
    for v in slots:
        if v is None:
            continue
        for i, row in enumerate(v):
            rows[i] |= row
    return tuple(rows)


@register_aggregator("set_team_know_location", frozenset({Kind.ROLE_PREDICATE}))
def set_team_know_location(slots: Slots, decl: ValueDecl) -> int:
    """team-know-location(X): some live robot knows where the object bound to X is."""
    return predicate_or(slots, decl)


@register_aggregator("set_locations", frozenset({Kind.ROLE_FUNCTION}))
def set_locations(slots: Slots, decl: ValueDecl) -> tuple[Any, ...]:
    """Per role, the location reported by the lowest-id robot that knows one."""
    return _per_role(slots, lambda xs: xs[0])


def set_robot_vect(slots: Slots, decl: ValueDecl) -> tuple[Any, ...]:
    """The storage vector itself, by robot id (None where invalid): for the console's map."""
    return tuple(slots)


for _name in ("source", "dest", "x", "y"):
    register_aggregator(f"set_robot_{_name}_vect")(set_robot_vect)
