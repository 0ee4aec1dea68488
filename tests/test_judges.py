"""Judges from ground truth: sightings, convergence, traps, announcements."""

from __future__ import annotations

import math
from pathlib import Path

from hil.run.judges import CaptureJudge, FindJudge, TownCrierJudge
from hil.world.intruder import Intruder, IntruderConfig
from hil.world.pybullet_world import World
from hivemind.worldfile import RobotStart, load_world

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"


def test_find_first_sighting_then_convergence() -> None:
    spec = load_world(WORLD)  # the green ball is at (16, 0), on ming-reader
    near = RobotStart(1, "", 0.0, 14.6, 0.45)  # facing west, 1.4 m short of it
    far = RobotStart(2, "", 0.0, 5.0, 0.0)  # 11 m away, facing it down the corridor
    with World(spec, [near, far]) as world:
        judge = FindJudge(spec, "green")
        world.step()
        judge.observe(world)
        assert judge.first_sighting == world.time and judge.seen_by == {1, 2}
        assert not judge.done
        world.teleport(2, 14.8, -0.4, 0.0)
        world.step()
        judge.observe(world)
        verdict = judge.verdict()
    assert verdict.outcome == "converged" and verdict.success
    assert verdict.times["converge"] is not None


def test_find_a_ball_behind_walls_is_not_seen() -> None:
    spec = load_world(WORLD)
    with World(spec, [RobotStart(1, "", 0.0, 10.0, 6.0)]) as world:  # at donna, facing west
        judge = FindJudge(spec, "green")
        world.step()
        judge.observe(world)
        assert judge.first_sighting is None
        assert judge.verdict().outcome == "not_found"


def test_capture_trapped_between_two_robots_that_see_it() -> None:
    spec = load_world(WORLD)
    # robot 1 on donna-aaron facing west (towards donna), robot 2 on pinku-hammond facing south
    guards = [RobotStart(1, "", 0.0, 7.0, 6.0), RobotStart(2, "", 90.0, 10.0, 0.8)]
    with World(spec, guards) as world:
        intruder = Intruder(world, spec, IntruderConfig(seed=1))
        world.agents.append(intruder)
        judge = CaptureJudge(intruder)
        for _ in range(60 * world.control_hz):
            world.step()
            judge.observe(world)
            if judge.done:
                break
        verdict = judge.verdict()
    assert intruder.cornered
    assert verdict.outcome == "trapped", verdict.asdict()
    assert verdict.times["first_sighting"] is not None
    assert verdict.times["first_sighting"] <= verdict.times["trap"]  # type: ignore[operator]


def test_capture_escape_is_judged() -> None:
    spec = load_world(WORLD)
    with World(spec, 0) as world:
        intruder = Intruder(world, spec, IntruderConfig())
        world.agents.append(intruder)
        judge = CaptureJudge(intruder)
        for _ in range(40 * world.control_hz):
            world.step()
            judge.observe(world)
            if judge.done:
                break
        assert judge.verdict().outcome == "escaped"


def test_town_crier_counts_announcements_made_at_their_landmark() -> None:
    spec = load_world(WORLD)
    with World(spec, [RobotStart(1, "lynn", 0.0, 0.0, 0.0)]) as world:
        judge = TownCrierJudge(spec)
        world.step()
        judge.observe(world)
        t = world.time
        judge.hear(f"t={t:.3f} robot1 hivemind.speech WARNING: SAY robot 1: Hear ye at lynn!\n"
                   f"t={t:.3f} robot1 hivemind.speech WARNING: SAY robot 1: Hear ye at ming!\n")
        verdict = judge.verdict()
    assert list(verdict.details["announced"]) == ["lynn"]
    assert len(verdict.details["misplaced"]) == 1  # ming was 14 m away
    assert verdict.outcome == "incomplete" and "gauntlet" in verdict.details["missing"]
    assert math.isclose(verdict.details["announced"]["lynn"]["t"], t, abs_tol=1e-3)
