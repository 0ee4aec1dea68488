"""The pieces together: the Town-Crier rules of seed 7.4.1 driving goto on a manual clock."""

from __future__ import annotations

from dataclasses import dataclass, field

from hivemind.control import (
    ActionDispatcher,
    BindTo,
    CycleRunner,
    GotoContext,
    MethodStep,
    Network,
    PriorityArbiter,
    behavior,
    make_goto,
)
from hivemind.drivers.clock import ManualClock
from hivemind.roles import PoolRegistry, Role, load_rules, make_pool, roleset

TOWN_CRIER = """
action goto/1, speak_string/0.
input at_landmark/1, unvisited_landmark/1.
speak_string() :- at_landmark(X), unvisited_landmark(X).
bind(destination, get_unvisited_landmark()), goto(destination) :- true.
"""


@dataclass
class World:
    """A robot that reaches a landmark three cycles after setting off."""

    places: list[str]
    at: str
    visited: set[str] = field(default_factory=set)
    spoken: list[str] = field(default_factory=list)

    def goto_landmark(self, landmark: str) -> Trip:
        return Trip(self, landmark)


@dataclass
class Trip:
    world: World
    landmark: str
    n: int = 0

    def step(self, now: float) -> MethodStep:
        self.n += 1
        if self.n >= 3:
            self.world.at = self.landmark
            return MethodStep(behavior(True, 0.0, 0.0), done=True)
        return MethodStep(behavior(True, 0.1, 0.5))


def test_town_crier_visits_every_landmark_and_announces_once_at_each() -> None:
    world = World(places=["hall", "lab", "office", "kitchen"], at="hall")
    registry = PoolRegistry()
    places = make_pool("places", world.places, registry)
    trackers = make_pool("trackers", 2, registry)
    ctx = GotoContext(
        trackers=trackers,
        places=places,
        see_object=lambda: 0,
        approach=lambda role, now: MethodStep(),
        goto_landmark=world.goto_landmark,
    )

    def get_unvisited_landmark() -> BindTo:
        left = [p for p in world.places if p not in world.visited]
        return BindTo("places", (left[0] if left else world.at,))

    def speak_string() -> None:
        world.spoken.append(world.at)
        world.visited.add(world.at)

    dispatcher = ActionDispatcher(
        ctx,
        generic=[make_goto()],
        functions={"get_unvisited_landmark": get_unvisited_landmark},
        primitives={"speak_string": speak_string},
        pools=registry,
    )
    rules = load_rules(TOWN_CRIER, "town-crier.rules")
    net = Network()

    def localize() -> int:  # perception: the current landmark is bound to role landmark
        if places.lookup(Role.LANDMARK) != world.at:
            places.bind_item(world.at, roleset(Role.LANDMARK))
        return places.predicate([p == world.at for p in world.places])

    at_landmark = net.source("at_landmark", localize, 0)
    unvisited = net.source(
        "unvisited", lambda: places.predicate([p not in world.visited for p in world.places]), 0
    )
    net.rules("crier", rules, {"at_landmark": at_landmark, "unvisited_landmark": unvisited})
    arbiter = PriorityArbiter(["goto", "idle"])
    motors: list[float] = []

    def cycle(now: float) -> None:
        net.step(now)
        running = dispatcher.update(rules.activations(), now)
        goto = running[0].behavior if running else behavior(False)
        motors.append(arbiter(goto, behavior(True)).motor.translation)

    clock = ManualClock()
    stats = CycleRunner(clock, 10.0, cycle).run(cycles=40)
    assert stats.cycles == 40 and stats.overruns == 0
    assert world.spoken == ["hall", "lab", "office", "kitchen"]  # once each, in order
    assert world.visited == set(world.places)
    assert max(motors) == 0.5  # it drove
