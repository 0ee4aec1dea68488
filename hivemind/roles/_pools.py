"""Pools: sets of items that roles are bound to (seed section 6.3.5).

A pool is a fixed number of *slots*, each holding an item: a color, a
landmark, or one of several functionally equivalent trackers. Binding attaches
roles to slots; ``bind_item(pool, item, roleset)`` binds one item to several
roles at once, and a role may be bound to several items of one pool, in order
(a corridor is two landmarks). Everything a rule network needs from a pool is
a roleset or a role-indexed vector: ``pool_predicate`` turns one boolean per
item into the roleset of roles bound to true items, and ``pool_function``
turns one number per item into a 32-slot function.

Allocation (``allocate_slot``) takes a free slot (one with no roles bound) or
else the least recently used one. *Use* means binding or allocation, not
lookup: signals look roles up every cycle, and a slot read every cycle would
otherwise never grow old. Recency is a counter, not a clock, so allocation is
deterministic.

A ``PoolRegistry`` holds the pools of one robot so that ``global_unbind`` can
drop roles from all of them at once (the main plan's ``(global-unbind! -1)``).
Every binding change bumps the pool's and the registry's ``version``, which is
what a ``bindings-changed?`` signal watches.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, Generic, TypeVar, overload

from ._roles import FULL, ROLE_COUNT, RoleFunction, RoleLike, iter_bits, role

T = TypeVar("T")
D = TypeVar("D")


class Pool(Generic[T]):
    """Slots holding items, and the roles bound to them."""

    def __init__(self, name: str, items: Iterable[T], registry: PoolRegistry | None = None) -> None:
        self.name = name
        self._items: list[T] = list(items)
        if not self._items:
            raise ValueError(f"pool {name!r} needs at least one item")
        n = len(self._items)
        self._slot_roles: list[int] = [0] * n  # roleset bound to each slot
        self._role_slots: list[list[int]] = [[] for _ in range(ROLE_COUNT)]  # ordered
        self._last_used: list[int] = [0] * n
        self._use_counter = 0
        self.version = 0
        self._registry = registry
        if registry is not None:
            registry.add(self)

    # -- reading -----------------------------------------------------------
    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[T]:
        return iter(self._items)

    def __repr__(self) -> str:
        bound = {self._items[s]: m for s, m in enumerate(self._slot_roles) if m}
        return f"Pool({self.name!r}, {len(self)} slots, bound={bound})"

    @property
    def items(self) -> tuple[T, ...]:
        return tuple(self._items)

    def item(self, slot: int) -> T:
        return self._items[slot]

    def slot_of(self, item: T) -> int:
        """The first slot holding ``item``."""
        try:
            return self._items.index(item)
        except ValueError:
            raise KeyError(f"{item!r} is not an item of pool {self.name!r}") from None

    def roles_of_slot(self, slot: int) -> int:
        """The roleset bound to ``slot``."""
        return self._slot_roles[slot]

    def slots_of(self, r: RoleLike) -> tuple[int, ...]:
        """The slots bound to role ``r``, in binding order."""
        return tuple(self._role_slots[role(r).value])

    def bound_roles(self) -> int:
        """The roleset of roles bound to some item of this pool."""
        mask = 0
        for m in self._slot_roles:
            mask |= m
        return mask

    def free_slots(self) -> list[int]:
        return [s for s, m in enumerate(self._slot_roles) if not m]

    # -- binding -----------------------------------------------------------
    def _changed(self) -> None:
        self.version += 1
        if self._registry is not None:
            self._registry.version += 1

    def _touch(self, slot: int) -> None:
        self._use_counter += 1
        self._last_used[slot] = self._use_counter

    def _attach(self, slot: int, mask: int) -> None:
        for r in iter_bits(mask):
            if slot not in self._role_slots[r]:
                self._role_slots[r].append(slot)
        self._slot_roles[slot] |= mask

    def unbind(self, mask: int) -> None:
        """Unbind the roles in ``mask`` from every slot of this pool."""
        mask &= FULL
        if not mask & self.bound_roles():
            return
        for r in iter_bits(mask):
            self._role_slots[r].clear()
        keep = FULL ^ mask
        for s in range(len(self._slot_roles)):
            self._slot_roles[s] &= keep
        self._changed()

    def unbind_slot(self, slot: int) -> None:
        """Unbind every role bound to ``slot``."""
        mask = self._slot_roles[slot]
        if not mask:
            return
        for r in iter_bits(mask):
            self._role_slots[r].remove(slot)
        self._slot_roles[slot] = 0
        self._changed()

    def bind_slot(self, slot: int, mask: int, *, add: bool = False) -> None:
        """Bind the roles in ``mask`` to ``slot``.

        Unless ``add``, the roles are first unbound from their other slots, so
        each ends up bound to this one item; with ``add`` the slot is appended
        to each role's items.
        """
        if not 0 <= slot < len(self._items):
            raise IndexError(f"pool {self.name!r} has no slot {slot}")
        mask &= FULL
        if not add:
            for r in iter_bits(mask):
                for other in self._role_slots[r]:
                    if other != slot:
                        self._slot_roles[other] &= ~(1 << r)
                self._role_slots[r] = [s for s in self._role_slots[r] if s == slot]
        self._attach(slot, mask)
        self._touch(slot)
        self._changed()

    def bind_item(self, item: T, mask: int, *, add: bool = False) -> int:
        """Bind ``item`` to the roles in ``mask``; returns its slot."""
        slot = self.slot_of(item)
        self.bind_slot(slot, mask, add=add)
        return slot

    def bind_items(self, items: Sequence[T], mask: int) -> None:
        """Bind the roles in ``mask`` to exactly ``items``, in that order."""
        slots = [self.slot_of(it) for it in items]
        self.unbind(mask)
        for slot in slots:
            self._attach(slot, mask & FULL)
            self._touch(slot)
        self._changed()

    def allocate_slot(self, mask: int, item: T | None = None) -> int:
        """Give the roles in ``mask`` a slot of their own; returns it.

        A free slot is taken if there is one (the lowest), otherwise the least
        recently used; whatever was bound to it is unbound, the roles are
        unbound elsewhere in the pool and bound to it. With ``item`` the slot's
        item is replaced (a pool used as a set of registers).
        """
        free = self.free_slots()
        slot = free[0] if free else min(range(len(self)), key=self._last_used.__getitem__)
        self.unbind_slot(slot)
        if item is not None:
            self._items[slot] = item
        self.bind_slot(slot, mask)
        return slot

    # -- role-indexed views ------------------------------------------------
    @overload
    def lookup(self, r: RoleLike) -> T | None: ...
    @overload
    def lookup(self, r: RoleLike, default: D) -> T | D: ...
    def lookup(self, r: RoleLike, default: object = None) -> object:
        """The (first) item bound to role ``r``, else ``default``."""
        slots = self._role_slots[role(r).value]
        return self._items[slots[0]] if slots else default

    def lookup_all(self, r: RoleLike) -> tuple[T, ...]:
        """All items bound to role ``r``, in binding order."""
        return tuple(self._items[s] for s in self._role_slots[role(r).value])

    def predicate(self, truth: Sequence[object]) -> int:
        """The roleset of roles bound to items whose entry in ``truth`` is true."""
        if len(truth) != len(self._items):
            raise ValueError(f"pool {self.name!r} has {len(self)} items, got {len(truth)} values")
        mask = 0
        for slot_mask, t in zip(self._slot_roles, truth, strict=True):
            if t:
                mask |= slot_mask
        return mask

    def function(self, values: Sequence[float], default: float) -> RoleFunction:
        """Slot ``i``: the value of the (first) item bound to role ``i``, else ``default``."""
        if len(values) != len(self._items):
            raise ValueError(f"pool {self.name!r} has {len(self)} items, got {len(values)} values")
        return tuple(
            values[slots[0]] if slots else default for slots in self._role_slots
        )


class PoolRegistry:
    """The pools of one robot, for unbinding roles everywhere at once."""

    def __init__(self) -> None:
        self._pools: dict[str, Pool[object]] = {}
        self.version = 0

    def add(self, pool: Pool[T]) -> None:
        if pool.name in self._pools:
            raise ValueError(f"a pool named {pool.name!r} already exists")
        self._pools[pool.name] = pool  # type: ignore[assignment]

    def __getitem__(self, name: str) -> Pool[object]:
        return self._pools[name]

    def __iter__(self) -> Iterator[Pool[object]]:
        return iter(self._pools.values())

    def __len__(self) -> int:
        return len(self._pools)

    def global_unbind(self, mask: int = FULL) -> None:
        """Unbind the roles in ``mask`` (all by default) from every pool."""
        for pool in self._pools.values():
            pool.unbind(mask)

    def bindings(self, r: RoleLike) -> dict[str, tuple[object, ...]]:
        """What role ``r`` is bound to, pool by pool (pools where it is unbound left out)."""
        out: dict[str, tuple[object, ...]] = {}
        for name, pool in self._pools.items():
            items = pool.lookup_all(r)
            if items:
                out[name] = items
        return out


# -- the GRL-named functions --------------------------------------------------
@overload
def make_pool(name: str, items: int, registry: PoolRegistry | None = None) -> Pool[int]: ...
@overload
def make_pool(name: str, items: Iterable[T], registry: PoolRegistry | None = None) -> Pool[T]: ...
def make_pool(name: str, items: object, registry: PoolRegistry | None = None) -> Pool[Any]:
    """A pool of the given items, or of ``count`` slots whose items are 0..count-1."""
    if isinstance(items, bool):
        raise TypeError("make_pool wants items or a count, not a bool")
    if isinstance(items, int):
        if items < 1:
            raise ValueError("a pool needs at least one slot")
        return Pool(name, range(items), registry)
    if not isinstance(items, Iterable):
        raise TypeError("make_pool wants an iterable of items or a count")
    return Pool(name, items, registry)


def bind_item(pool: Pool[T], item: T, mask: int, *, add: bool = False) -> int:
    """Bind ``item`` to every role in ``mask`` (``roleset(object, patient)``)."""
    return pool.bind_item(item, mask, add=add)


@overload
def pool_lookup(pool: Pool[T], r: RoleLike) -> T | None: ...
@overload
def pool_lookup(pool: Pool[T], r: RoleLike, default: D) -> T | D: ...
def pool_lookup(pool: Pool[T], r: RoleLike, default: object = None) -> object:
    """The item bound to role ``r``, or ``default``."""
    return pool.lookup(r, default)


def pool_allocate_slot(pool: Pool[T], mask: int, item: T | None = None) -> int:
    """GRL's ``%pool-allocate->slot!``: a free slot, else the least recently used."""
    return pool.allocate_slot(mask, item)


def pool_predicate(pool: Pool[T], truth: Sequence[object]) -> int:
    return pool.predicate(truth)


def pool_function(pool: Pool[T], values: Sequence[float], default: float) -> RoleFunction:
    return pool.function(values, default)


def global_unbind(registry: PoolRegistry, mask: int = FULL) -> None:
    registry.global_unbind(mask)


__all__ = [
    "Pool",
    "PoolRegistry",
    "bind_item",
    "global_unbind",
    "make_pool",
    "pool_allocate_slot",
    "pool_function",
    "pool_lookup",
    "pool_predicate",
]
