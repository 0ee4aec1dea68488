"""The 32 indexical roles, rolesets, predicates and functions.

This module is the one place where roles are named. A role is a small integer
(its bit position); a *roleset* is a 32-bit mask with one bit per role; a unary
*predicate* is represented by its extension, which is a roleset (bit ``i`` set
means the predicate holds of whatever is bound to role ``i``); a *function* is a
32-slot vector of numbers (slot ``i`` is the function's value on whatever is
bound to role ``i``). Seed sections 4.3 and 4.3.1.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from enum import IntEnum

ROLE_COUNT = 32
FULL = (1 << ROLE_COUNT) - 1
"""The roleset of all roles (also the value of a true proposition)."""
EMPTY = 0


class Role(IntEnum):
    """The indexical roles. The value of a role is its bit position."""

    AGENT = 0
    PATIENT = 1
    OBJECT = 2
    SOURCE = 3
    DESTINATION = 4
    ACTIVITY = 5
    INSTRUMENT = 6
    LOCATION = 7
    GOAL = 8
    PATH = 9
    TARGET = 10
    SELF = 11
    TEAMMATE = 12
    LEADER = 13
    FOLLOWER = 14
    BENEFICIARY = 15
    RECIPIENT = 16
    THEME = 17
    EXPERIENCER = 18
    CAUSE = 19
    MANNER = 20
    TIME = 21
    TOPIC = 22
    FOCUS = 23
    LANDMARK = 24
    NEXT_LANDMARK = 25
    CORRIDOR = 26
    OBSTACLE = 27
    INTRUDER = 28
    COLOR = 29
    REFERENT = 30
    OTHER = 31

    @property
    def bit(self) -> int:
        """The roleset holding only this role."""
        return 1 << self.value

    @property
    def label(self) -> str:
        """The role's name as written in rules (``next_landmark``)."""
        return self.name.lower()


ROLE_NAMES: tuple[str, ...] = tuple(role.label for role in Role)
assert len(ROLE_NAMES) == ROLE_COUNT

RoleLike = Role | str | int

Predicate = int
"""A unary predicate's extension: a roleset."""

RoleFunction = tuple[float, ...]
"""A function on roles: 32 numbers, slot ``i`` for role ``i``."""


def role(name: RoleLike) -> Role:
    """The role named ``name`` (``"object"``, ``Role.OBJECT`` or its index)."""
    if isinstance(name, Role):
        return name
    if isinstance(name, int):
        return Role(name)
    try:
        return Role[name.upper()]
    except KeyError:
        raise ValueError(f"unknown role {name!r}; roles are: {', '.join(ROLE_NAMES)}") from None


def is_role_name(name: str) -> bool:
    return name.lower() in ROLE_NAMES


def roleset(*roles: RoleLike) -> int:
    """The bit mask of the given roles: ``roleset(Role.OBJECT, "patient")``."""
    mask = 0
    for r in roles:
        mask |= 1 << role(r).value
    return mask


def roles_in(mask: int) -> list[Role]:
    """The roles in a roleset, lowest bit first."""
    return [r for r in Role if mask >> r.value & 1]


def iter_bits(mask: int) -> Iterator[int]:
    """The bit positions set in ``mask``, lowest first."""
    mask &= FULL
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


def has_role(mask: int, r: RoleLike) -> bool:
    return bool(mask >> role(r).value & 1)


def format_roleset(mask: int) -> str:
    """``{agent, object}``: a readable form for logs and error messages."""
    return "{" + ", ".join(r.label for r in roles_in(mask)) + "}"


def proposition(value: bool) -> int:
    """A 0-ary predicate's value as a roleset: all roles when true, none when false."""
    return FULL if value else EMPTY


def predicate_where(values: Iterable[bool]) -> int:
    """The predicate true of role ``i`` when ``values[i]`` is true."""
    mask = 0
    for i, v in enumerate(values):
        if i >= ROLE_COUNT:
            raise ValueError("more than 32 values for a predicate")
        if v:
            mask |= 1 << i
    return mask


def function_vector(
    default: float = 0.0, values: Mapping[RoleLike, float] | None = None
) -> RoleFunction:
    """A function on roles, ``default`` everywhere except at the given roles."""
    slots = [float(default)] * ROLE_COUNT
    for r, v in (values or {}).items():
        slots[role(r).value] = v
    return tuple(slots)


def threshold(fn: RoleFunction, test: Callable[[float], bool]) -> int:
    """The predicate true of the roles where ``test(fn[i])`` holds: near = threshold(d, lt1)."""
    return predicate_where(test(v) for v in fn)
