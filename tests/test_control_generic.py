"""Generic actions dispatched on their role's bindings; goto (seed 7.4.4)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hivemind.control import (
    ActionDispatcher,
    BindTo,
    GotoContext,
    MethodStep,
    behavior,
    make_goto,
)
from hivemind.roles import (
    PoolRegistry,
    Role,
    bind_item,
    load_rules,
    make_pool,
    roleset,
)


@dataclass
class FakeNav:
    """goto-landmark runs that arrive after ``steps`` steps; records visits."""

    steps: int = 2
    visits: list[Any] = field(default_factory=list)

    def goto_landmark(self, landmark: Any) -> FakeNav.Run:
        return FakeNav.Run(self, landmark)

    @dataclass
    class Run:
        nav: FakeNav
        landmark: Any
        n: int = 0

        def step(self, now: float) -> MethodStep:
            self.n += 1
            self.nav.visits.append(self.landmark)
            return MethodStep(behavior(True, 0.0, 0.5), done=self.n >= self.nav.steps)


def make_ctx(nav: FakeNav, seen: dict[str, int]) -> tuple[GotoContext, PoolRegistry]:
    registry = PoolRegistry()
    trackers = make_pool("trackers", 2, registry)
    places = make_pool("places", ["L1", "L2", "L3"], registry)
    ctx = GotoContext(
        trackers=trackers,
        places=places,
        see_object=lambda: seen["mask"],
        approach=lambda role, now: MethodStep(behavior(True, 0.3, 0.2)),
        goto_landmark=nav.goto_landmark,
    )
    return ctx, registry


def test_goto_methods_match_on_the_binding() -> None:
    nav, seen = FakeNav(), {"mask": 0}
    ctx, _ = make_ctx(nav, seen)
    goto = make_goto()
    names = lambda r: [m.name for m in goto.applicable(r, ctx)]  # noqa: E731
    assert names(Role.OBJECT) == []
    ctx.trackers.allocate_slot(roleset("object"))
    assert names(Role.OBJECT) == []  # tracked but not seen
    seen["mask"] = roleset("object")
    assert names(Role.OBJECT) == ["goto-visual"]
    bind_item(ctx.places, "L2", roleset("destination"))
    assert names(Role.DESTINATION) == ["goto-place"]
    ctx.places.bind_items(["L1", "L3"], roleset("destination"))
    assert names(Role.DESTINATION) == ["goto-locations"]


def test_goto_locations_visits_each_landmark_in_order_then_finishes() -> None:
    nav = FakeNav(steps=2)
    ctx, _ = make_ctx(nav, {"mask": 0})
    ctx.places.bind_items(["L3", "L1"], roleset("path"))
    inv = make_goto().invoke(Role.PATH, ctx)
    results = [inv.step(float(t)) for t in range(5)]
    assert nav.visits == ["L3", "L3", "L1", "L1"]
    assert [r.done for r in results] == [False, False, False, True, True]
    assert results[3].finished_by == "goto-locations"
    assert results[0].behavior.motor.translation == 0.5


def test_rebinding_switches_method_mid_invocation() -> None:
    nav, seen = FakeNav(steps=100), {"mask": 0}
    ctx, _ = make_ctx(nav, seen)
    bind_item(ctx.places, "L1", roleset("target"))
    ctx.trackers.allocate_slot(roleset("target"))
    inv = make_goto().invoke(Role.TARGET, ctx)
    assert inv.step(0).running == ("goto-place",)
    seen["mask"] = roleset("target")  # the target comes into view
    step = inv.step(1)
    assert step.running == ("goto-visual", "goto-place")
    assert step.behavior.motor.rotation == 0.3  # the visual method comes first


def test_dispatcher_runs_rule_activations() -> None:
    nav, seen = FakeNav(steps=1), {"mask": 0}
    ctx, registry = make_ctx(nav, seen)
    spoken: list[str] = []
    rules = load_rules(
        """
        action goto/1, announce/0.
        goto(X) :- see_object(X).
        seen_any() :- see_object(Y).
        bind(destination, next_unsearched()), goto(destination) :- not seen_any().
        announce() :- see_object(intruder).
        """
    )
    dispatcher = ActionDispatcher(
        ctx,
        generic=[make_goto()],
        functions={"next_unsearched": lambda: BindTo("places", ("L2",))},
        primitives={"announce": lambda: spoken.append("hey")},
        pools=registry,
    )
    rules.update({"see_object": 0})
    running = dispatcher.update(rules.activations(), 0.0)
    assert ctx.places.lookup(Role.DESTINATION) == "L2"
    version = registry.version
    running = dispatcher.update(rules.activations(), 0.1)  # same binding: not re-bound
    assert registry.version == version
    assert [(r.key, r.role) for r in running] == [("goto(_)", Role.DESTINATION)]
    assert running[0].done  # arrived (FakeNav steps=1)
    assert nav.visits == ["L2"]  # the invocation was started once

    ctx.trackers.allocate_slot(roleset("intruder"))
    seen["mask"] = roleset("intruder")
    rules.update({"see_object": seen["mask"]})
    running = dispatcher.update(rules.activations(), 0.2)
    assert [(r.key, r.role) for r in running] == [("goto(_)", Role.INTRUDER)]
    assert running[0].behavior.motor.rotation == 0.3
    assert spoken == ["hey"]


def test_rebinding_after_arrival_starts_a_new_trip() -> None:
    nav = FakeNav(steps=1)
    ctx, _ = make_ctx(nav, {"mask": 0})
    bind_item(ctx.places, "L1", roleset("destination"))
    inv = make_goto().invoke(Role.DESTINATION, ctx)
    assert inv.step(0).done
    assert inv.step(1).done  # stays finished while the binding stands
    bind_item(ctx.places, "L3", roleset("destination"))
    step = inv.step(2)
    assert step.done and step.finished_by == "goto-place"  # arrived again at once
    assert nav.visits == ["L1", "L3"]
