"""Pools (seed 6.3.5): a stateful test against a plain model, and examples."""

from __future__ import annotations

import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from hivemind.roles import (
    FULL,
    ROLE_COUNT,
    Pool,
    PoolRegistry,
    Role,
    bind_item,
    global_unbind,
    make_pool,
    pool_allocate_slot,
    pool_function,
    pool_lookup,
    pool_predicate,
    roleset,
)


class PoolModel:
    """Bindings as a list of (role, slot) pairs in the order they were made."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.pairs: list[tuple[int, int]] = []
        self.used = [0] * n
        self.clock = 0

    def touch(self, slot: int) -> None:
        self.clock += 1
        self.used[slot] = self.clock

    def roles(self, mask: int) -> list[int]:
        return [r for r in range(ROLE_COUNT) if mask >> r & 1]

    def add(self, role: int, slot: int) -> None:
        if (role, slot) not in self.pairs:
            self.pairs.append((role, slot))

    def bind(self, slot: int, mask: int, add: bool) -> None:
        rs = self.roles(mask)
        if not add:
            self.pairs = [(r, s) for r, s in self.pairs if r not in rs or s == slot]
        for r in rs:
            self.add(r, slot)
        self.touch(slot)

    def bind_items(self, slots: list[int], mask: int) -> None:
        self.unbind(mask)
        for s in slots:
            for r in self.roles(mask):
                self.add(r, s)
            self.touch(s)

    def unbind(self, mask: int) -> None:
        rs = self.roles(mask)
        self.pairs = [(r, s) for r, s in self.pairs if r not in rs]

    def allocate(self, mask: int) -> int:
        taken = {s for _, s in self.pairs}
        free = [s for s in range(self.n) if s not in taken]
        slot = free[0] if free else min(range(self.n), key=lambda s: (self.used[s], s))
        self.pairs = [(r, s) for r, s in self.pairs if s != slot]
        self.bind(slot, mask, add=False)
        return slot

    def slots_of(self, role: int) -> list[int]:
        return [s for r, s in self.pairs if r == role]


masks = st.integers(0, FULL)
small_masks = st.sets(st.integers(0, ROLE_COUNT - 1), min_size=1, max_size=3).map(
    lambda rs: sum(1 << r for r in rs)
)


class PoolMachine(RuleBasedStateMachine):
    @initialize(n=st.integers(1, 6))
    def setup(self, n: int) -> None:
        self.pool: Pool[str] = make_pool("things", [f"item{k}" for k in range(n)])
        self.model = PoolModel(n)

    @rule(data=st.data(), mask=small_masks, add=st.booleans())
    def bind(self, data: st.DataObject, mask: int, add: bool) -> None:
        slot = data.draw(st.integers(0, self.model.n - 1))
        assert bind_item(self.pool, f"item{slot}", mask, add=add) == slot
        self.model.bind(slot, mask, add)

    @rule(data=st.data(), mask=small_masks)
    def bind_several(self, data: st.DataObject, mask: int) -> None:
        slots = data.draw(st.lists(st.integers(0, self.model.n - 1), min_size=1, max_size=3))
        self.pool.bind_items([f"item{s}" for s in slots], mask)
        self.model.bind_items(slots, mask)

    @rule(mask=masks)
    def unbind(self, mask: int) -> None:
        self.pool.unbind(mask)
        self.model.unbind(mask)

    @rule(mask=small_masks)
    def allocate(self, mask: int) -> None:
        assert pool_allocate_slot(self.pool, mask) == self.model.allocate(mask)

    @invariant()
    def same_bindings(self) -> None:
        for r in range(ROLE_COUNT):
            slots = self.model.slots_of(r)
            assert self.pool.slots_of(r) == tuple(slots)
            expect = f"item{slots[0]}" if slots else "none"
            assert pool_lookup(self.pool, r, "none") == expect

    @invariant()
    def same_views(self) -> None:
        n = self.model.n
        truth = [k % 2 == 0 for k in range(n)]
        expect = 0
        for r, s in self.model.pairs:
            if truth[s]:
                expect |= 1 << r
        assert pool_predicate(self.pool, truth) == expect
        values = [10.0 * k for k in range(n)]
        fn = pool_function(self.pool, values, -1.0)
        for r in range(ROLE_COUNT):
            slots = self.model.slots_of(r)
            assert fn[r] == (values[slots[0]] if slots else -1.0)


TestPoolMachine = PoolMachine.TestCase
TestPoolMachine.settings = settings(max_examples=60, stateful_step_count=25, deadline=None)


def test_color_pool_binds_one_item_to_several_roles() -> None:
    colors = make_pool("color-pool", ["green", "red", "blue"])
    bind_item(colors, "green", roleset(Role.OBJECT, Role.PATIENT))
    assert pool_lookup(colors, Role.OBJECT) == "green"
    assert pool_lookup(colors, "patient") == "green"
    assert pool_lookup(colors, Role.AGENT, False) is False  # the default
    assert colors.bound_roles() == roleset("object", "patient")
    bind_item(colors, "red", roleset(Role.OBJECT))  # rebinding moves the role
    assert pool_lookup(colors, Role.OBJECT) == "red"
    assert pool_lookup(colors, Role.PATIENT) == "green"


def test_tracker_pool_of_count_allocates_free_then_least_recently_used() -> None:
    trackers = make_pool("tracker-pool", 3)
    assert trackers.items == (0, 1, 2)
    assert pool_allocate_slot(trackers, roleset("object")) == 0
    assert pool_allocate_slot(trackers, roleset("target")) == 1
    assert pool_allocate_slot(trackers, roleset("intruder")) == 2
    bind_item(trackers, 0, roleset("object", "patient"))  # slot 0 used again
    slot = pool_allocate_slot(trackers, roleset("teammate"))
    assert slot == 1  # least recently used
    assert pool_lookup(trackers, "target") is None  # its old role lost the tracker
    assert pool_lookup(trackers, "teammate") == 1


def test_allocate_can_store_an_item_in_the_slot() -> None:
    memory = make_pool("memory", ["a", "b"])
    slot = memory.allocate_slot(roleset("destination"), item="lab")
    assert memory.item(slot) == "lab"
    assert pool_lookup(memory, "destination") == "lab"


def test_a_corridor_is_a_role_bound_to_two_landmarks() -> None:
    places = make_pool("place-pool", ["L1", "L2", "L3"])
    places.bind_items(["L3", "L1"], roleset("destination"))
    assert places.lookup_all("destination") == ("L3", "L1")  # in order
    assert pool_lookup(places, "destination") == "L3"
    fn = pool_function(places, [1.0, 2.0, 3.0], 0.0)
    assert fn[Role.DESTINATION] == 3.0
    assert pool_predicate(places, [True, False, False]) == roleset("destination")
    bind_item(places, "L2", roleset("destination"), add=True)
    assert places.lookup_all("destination") == ("L3", "L1", "L2")


def test_global_unbind_clears_roles_in_every_pool_and_bumps_the_version() -> None:
    registry = PoolRegistry()
    colors = make_pool("colors", ["green", "red"], registry)
    places = make_pool("places", ["L1", "L2"], registry)
    bind_item(colors, "green", roleset("object"))
    bind_item(places, "L1", roleset("object", "destination"))
    assert registry.bindings(Role.OBJECT) == {"colors": ("green",), "places": ("L1",)}
    before = registry.version
    global_unbind(registry, roleset("object"))
    assert registry.version > before
    assert registry.bindings(Role.OBJECT) == {}
    assert pool_lookup(places, "destination") == "L1"
    global_unbind(registry)  # all roles
    assert places.bound_roles() == 0 and colors.bound_roles() == 0


def test_pool_errors() -> None:
    with pytest.raises(ValueError):
        make_pool("empty", [])
    with pytest.raises(ValueError):
        make_pool("none", 0)
    colors = make_pool("c", ["green"])
    with pytest.raises(KeyError, match="not an item"):
        bind_item(colors, "purple", roleset("object"))
    with pytest.raises(ValueError, match="1 items"):
        pool_predicate(colors, [True, False])
    registry = PoolRegistry()
    make_pool("x", 1, registry)
    with pytest.raises(ValueError, match="already exists"):
        make_pool("x", 1, registry)
