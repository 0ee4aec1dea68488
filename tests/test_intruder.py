"""The intruder: the seed's route, turning back at a robot, cornered between two, backing
away from a robot that closes in."""

from __future__ import annotations

import math
from pathlib import Path

from scenes import floor

from hil.world.intruder import SEED_ROUTE, Intruder, IntruderConfig
from hil.world.pybullet_world import World
from hivemind.worldfile import RobotStart, load_world, parse_world

SEED = {"start": SEED_ROUTE[0], "route": SEED_ROUTE}  # the seed's walk (8.3)
WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"


def run_until(world: World, intruder: Intruder, seconds: float) -> None:
    for _ in range(int(seconds * world.control_hz)):
        world.step()
        if intruder.escaped or intruder.cornered:
            return


def test_alone_it_takes_the_seed_route_to_the_exit() -> None:
    spec = load_world(WORLD)
    with World(spec, 0) as world:
        intruder = Intruder(world, spec, IntruderConfig(speed_jitter=0.0, **SEED))
        world.agents.append(intruder)
        passed = []
        for _ in range(int(40 * world.control_hz)):
            world.step()
            if not passed or passed[-1] != intruder.last:
                passed.append(intruder.last)
            if intruder.escaped:
                break
        assert intruder.escaped and not intruder.sightings
        assert passed == ["deadend", "hammond", "donna", "aaron", "rob", "gauntlet"]
        assert 18.0 < world.time < 21.0  # 19 m at 1 m/s


def test_a_robot_ahead_turns_it_back_down_the_other_corridor() -> None:
    spec = load_world(WORLD)
    guard = RobotStart(1, "", 0.0, 6.5, 6.0)  # on the donna-aaron corridor
    with World(spec, [guard]) as world:
        intruder = Intruder(world, spec, IntruderConfig(seed=3, **SEED))
        world.agents.append(intruder)
        passed = []
        for _ in range(int(60 * world.control_hz)):
            world.step()
            if not passed or passed[-1] != intruder.last:
                passed.append(intruder.last)
            if intruder.escaped:
                break
        assert intruder.sightings and intruder.sightings[0][1] == 1
        assert intruder.escaped
        # hammond -> pinku -> brian, the seed's escape route
        i = passed.index("pinku")
        assert passed[i - 1] == "hammond" and passed[i + 1] == "brian"
        x, y = intruder.position(world)
        assert math.dist((x, y), spec.landmarks["gauntlet"].xy) < 0.2


def test_between_two_robots_it_is_cornered() -> None:
    spec = load_world(WORLD)
    guards = [RobotStart(1, "", 0.0, 6.5, 6.0), RobotStart(2, "", 90.0, 10.0, 1.2)]
    with World(spec, guards) as world:
        intruder = Intruder(world, spec, IntruderConfig(seed=1, flinch_m=0.0, **SEED))
        world.agents.append(intruder)
        run_until(world, intruder, 60)
        assert intruder.cornered and not intruder.escaped
        assert {rid for _, rid in intruder.sightings} == {1, 2}
        x, y = intruder.position(world)
        world.step_for(1.0)
        assert math.dist((x, y), intruder.position(world)) < 0.01  # it stays put


def test_cornered_it_backs_away_from_a_robot_that_comes_near() -> None:
    spec = load_world(WORLD)
    guards = [RobotStart(1, "", 0.0, 6.5, 6.0), RobotStart(2, "", 90.0, 10.0, 1.2)]
    with World(spec, guards) as world:
        intruder = Intruder(world, spec, IntruderConfig(seed=1, **SEED))
        world.agents.append(intruder)
        run_until(world, intruder, 60)
        assert intruder.cornered
        here = intruder.position(world)
        nearest = min((r.pose()[:2] for r in world.robots), key=lambda p: math.dist(p, here))
        assert math.dist(here, nearest) <= intruder.config.flinch_m
        world.step_for(2.0)
        there = intruder.position(world)
        assert math.dist(there, nearest) > math.dist(here, nearest) + 0.5  # away from it
        assert intruder.cornered and not intruder.escaped


L_FLOOR = floor("corner", {"door": (0.0, 0.0), "corner": (12.0, 0.0), "back": (12.0, 12.0)},
                [("door", "corner"), ("corner", "back")], exit_="door")


def test_cornered_at_a_bend_it_backs_away_round_the_corner() -> None:
    # Between a robot and a dead end round a bend: the way away from a robot that closes in
    # is the side arm, not straight on into the wall (it used to stand at the bend).
    spec = parse_world(L_FLOOR, "corner.toml")
    with World(spec, [RobotStart(1, "", 0.0, 4.0, 0.0)]) as world:
        intruder = Intruder(world, spec, IntruderConfig(seed=2, start="corner"))
        world.agents.append(intruder)
        run_until(world, intruder, 10)
        assert intruder.cornered  # it saw the robot by the door and has nowhere to go
        world.teleport(1, 10.0, 0.0, 0.0)  # the robot closes in, 2 m short of the bend
        world.step_for(6.0)
        x, y = intruder.position(world)
        assert y > 2.0 and abs(x - 12.0) < 0.3  # up the arm, on its centre line
        assert intruder.cornered and not intruder.escaped


def test_its_walk_is_seeded() -> None:
    """The same seed walks the same way; another seed another way (were the seed ignored,
    every walk would be the same and the first assertion alone would still pass)."""
    spec = load_world(WORLD)
    ends = []
    for seed in (9, 9, 10):
        with World(spec, 0) as world:
            intruder = Intruder(world, spec, IntruderConfig(seed=seed, **SEED))
            world.agents.append(intruder)
            world.step_for(5.0)
            ends.append(intruder.position(world))
    assert ends[0] == ends[1]
    assert ends[2] != ends[0]


HALL = floor("hall", {"door": (0.0, 0.0), "back": (16.0, 0.0)}, [("door", "back")],
             exit_="door", width=1.7)


def test_it_cannot_walk_past_a_robot_in_its_corridor() -> None:
    """office-18-s50001500: backing away from one robot, the intruder walked on past the other
    standing 0.3 m off the centre line of a 1.7 m corridor (the world imposes its velocity,
    and it slid round the robot) and out of the trap. A robot in its way stops it; it
    never gets past. (It sees nothing here: it walks into the robot.)"""
    spec = parse_world(HALL, "hall.toml")
    for across in (0.0, 0.3, -0.3):
        with World(spec, [RobotStart(1, "", 90.0, 8.0, across)]) as world:
            intruder = Intruder(world, spec, IntruderConfig(seed=4, start="back",
                                                            view_range=0.0))
            world.agents.append(intruder)
            closest = math.inf
            for _ in range(int(20 * world.control_hz)):
                world.step()
                x, _ = intruder.position(world)
                closest = min(closest, x)
            assert not intruder.escaped, across
            assert closest > 8.0 + 0.3, across  # it stopped at the robot, this side of it
            assert "door" in intruder.blocked, across  # and takes that way for shut
