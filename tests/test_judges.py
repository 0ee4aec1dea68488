"""Judges: each says yes when the task was done, and no when it was not.

Ground truth (poses, rays) tells convergence, traps and where a speaker stood; what a robot's
own software reported (``Reports``, from its broadcasts) tells the first sighting."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from hil.run.broadcasts import Reports
from hil.run.judges import (
    TARGET_BIT,
    CaptureJudge,
    FindJudge,
    SurvivalJudge,
    TownCrierJudge,
    confinement,
    way_out_shut,
)
from hil.world.intruder import SEED_ROUTE, Intruder, IntruderConfig
from hil.world.pybullet_world import World
from hivemind.worldfile import RobotStart, load_world

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"
SEED_INTRUDER = {"start": SEED_ROUTE[0], "route": SEED_ROUTE}


# -- find --------------------------------------------------------------------------------------
def test_find_first_sighting_is_the_robots_own_report_then_convergence() -> None:
    spec = load_world(WORLD)  # the green ball is at (16, 0), on ming-reader
    near = RobotStart(1, "", 0.0, 14.6, 0.45)  # facing west, 1.4 m short of it
    far = RobotStart(2, "", 0.0, 5.0, 0.0)  # 11 m away, facing it down the corridor
    reports = Reports()
    with World(spec, [near, far]) as world:
        judge = FindJudge(spec, "green", reports=reports)
        world.step()
        judge.observe(world)
        assert judge.first_in_view == world.time and judge.seen_by == {1, 2}
        assert judge.verdict().times["first_sighting"] is None  # in view, not yet reported
        reports.note(1, TARGET_BIT, 3.5)  # robot 1's software says so at 3.5 s
        assert not judge.done
        world.teleport(2, 14.8, -0.4, 0.0)
        world.step()
        judge.observe(world)
        verdict = judge.verdict()
    assert verdict.outcome == "converged" and verdict.success
    assert verdict.times["first_sighting"] == 3.5 and verdict.details["reported_by"] == [1]
    assert verdict.times["converge"] is not None


def test_find_a_ball_behind_walls_is_not_seen_and_not_found() -> None:
    spec = load_world(WORLD)
    with World(spec, [RobotStart(1, "", 0.0, 10.0, 6.0)]) as world:  # at donna, facing west
        judge = FindJudge(spec, "green")
        world.step()
        judge.observe(world)
        assert judge.first_in_view is None
        verdict = judge.verdict()
    assert verdict.outcome == "not_found" and not verdict.success


def test_find_converged_after_its_time_limit_is_late() -> None:
    spec = load_world(WORLD)
    robots = [RobotStart(1, "", 0.0, 14.6, 0.45), RobotStart(2, "", 0.0, 14.8, -0.4)]
    with World(spec, robots) as world:
        judge = FindJudge(spec, "green", within=0.001)  # both are there, but too late
        world.step()
        judge.observe(world)
        verdict = judge.verdict()
    assert judge.done and verdict.outcome == "late" and not verdict.success


# -- capture -----------------------------------------------------------------------------------
def _robots(*xy: tuple[float, float]) -> dict[int, tuple[float, float]]:
    return {i + 1: p for i, p in enumerate(xy)}


def test_the_way_out_is_shut_only_when_every_way_to_the_exit_passes_a_robot() -> None:
    spec = load_world(WORLD)  # exit gauntlet; hammond (10, 0) joins pinku and donna
    hammond_donna = (10.0, 3.0)
    # Nobody about: open.
    assert way_out_shut(spec, hammond_donna, {}) == (False, [])
    # One robot between it and hammond: it goes back by donna -> aaron -> rob.
    assert way_out_shut(spec, hammond_donna, _robots((10.0, 1.0)))[0] is False
    # A robot each side on its own corridor: shut, both guards named.
    shut, guards = way_out_shut(spec, hammond_donna, _robots((10.0, 1.0), (10.0, 5.0)))
    assert shut and guards == [1, 2]
    # Guarding the landmarks beyond works as well as standing in its corridor.
    assert way_out_shut(spec, hammond_donna, _robots((10.0, 0.0), (10.0, 6.0)))[0] is True
    # A robot off the corridors (an alcove, a wall) guards nothing.
    assert way_out_shut(spec, hammond_donna, _robots((10.0, 1.0), (13.0, 5.0)))[0] is False
    # Robots standing at the exit with the whole floor behind them have caught nobody.
    exit_xy = spec.landmarks["gauntlet"].xy
    room = confinement(spec, hammond_donna, _robots(exit_xy, (exit_xy[0], exit_xy[1] + 0.5)))
    assert not room.escape and room.room_m > 50 and not room.trapped(spec)


# robot 1 on donna-aaron facing west (towards donna), robot 2 on pinku-hammond facing south:
# the seed's intruder, walking deadend -> hammond -> donna, meets one and turns into the other.
GUARDS = [RobotStart(1, "", 0.0, 7.0, 6.0), RobotStart(2, "", 90.0, 10.0, 0.8)]


def _watch(world: World, judge: CaptureJudge, seconds: float,
           until: Callable[[], bool] = lambda: False) -> None:
    for _ in range(int(seconds * world.control_hz)):
        world.step()
        judge.observe(world)
        if until():
            return


def _intruder(world: World) -> Intruder:
    intruder = Intruder(world, world.spec, IntruderConfig(seed=1, **SEED_INTRUDER))
    world.agents.append(intruder)
    return intruder


def test_capture_trapped_between_two_robots_held_for_two_seconds() -> None:
    spec = load_world(WORLD)
    with World(spec, GUARDS) as world:
        judge = CaptureJudge(spec, _intruder(world))
        _watch(world, judge, 60, lambda: judge.done)
        verdict = judge.verdict()
        held = world.time - (verdict.times["trap"] or 0.0)
    assert verdict.outcome == "trapped", verdict.asdict()
    assert held >= 2.0 - 1e-6 and sorted(verdict.details["guards"]) == [1, 2]
    assert verdict.times["first_in_view"] is not None


def test_capture_a_crashed_robots_body_guards_nothing() -> None:
    spec = load_world(WORLD)
    with World(spec, GUARDS) as world:
        # robot 2's program is down: its body stands there, guarding nothing
        judge = CaptureJudge(spec, _intruder(world), alive=lambda: {1})
        _watch(world, judge, 30)
        verdict = judge.verdict()
    assert verdict.outcome != "trapped" and not verdict.success


def test_capture_a_trap_that_breaks_before_the_verdict_is_no_trap() -> None:
    spec = load_world(WORLD)
    with World(spec, GUARDS) as world:
        judge = CaptureJudge(spec, _intruder(world), hold_s=5.0)
        _watch(world, judge, 60, lambda: judge.trapped_since is not None
               and world.time - judge.trapped_since > 1.0)
        assert judge.trapped_since is not None and not judge.done
        world.teleport(2, 0.0, 0.0, 0.0)  # a guard walks off to gauntlet: the way is open
        _watch(world, judge, 0.2)
        verdict = judge.verdict()
    assert judge.trapped_since is None and verdict.outcome == "at_large"


def test_capture_escape_is_judged() -> None:
    spec = load_world(WORLD)
    with World(spec, 0) as world:
        intruder = Intruder(world, spec, IntruderConfig(**SEED_INTRUDER))
        world.agents.append(intruder)
        judge = CaptureJudge(spec, intruder)
        for _ in range(40 * world.control_hz):
            world.step()
            judge.observe(world)
            if judge.done:
                break
        verdict = judge.verdict()
    assert verdict.outcome == "escaped" and not verdict.success


# -- town crier --------------------------------------------------------------------------------
def test_town_crier_credits_the_landmark_named_where_the_speaker_stood() -> None:
    spec = load_world(WORLD)
    with World(spec, [RobotStart(1, "lynn", 0.0, 0.0, 0.0)]) as world:
        judge = TownCrierJudge(spec)
        world.step()
        judge.observe(world)
        t = world.time
        judge.heard(t, 1, "lynn: Hear ye!")
        judge.heard(t, 1, "ming: Hear ye!")  # ming is 14 m away
        judge.heard(t, 1, "Hear ye, all in the lounge!")  # names no landmark as its place
        verdict = judge.verdict()
    assert list(verdict.details["announced"]) == ["lynn"]
    assert [m["named"] for m in verdict.details["misplaced"]] == ["ming", None]
    assert verdict.outcome == "incomplete" and "gauntlet" in verdict.details["missing"]
    assert math.isclose(verdict.details["announced"]["lynn"]["t"], t, abs_tol=1e-3)


def test_town_crier_takes_lines_in_time_order_whatever_order_they_came_in() -> None:
    spec = load_world(WORLD)
    with World(spec, [RobotStart(1, "lynn", 0.0, 0.0, 0.0),
                      RobotStart(2, "lynn", 0.0, 0.0, 0.8)]) as world:
        judge = TownCrierJudge(spec)
        for _ in range(12):
            world.step()
            judge.observe(world)
        judge.heard(0.15, 2, "lynn: later")  # read first, said second
        judge.heard(0.1, 1, "lynn: earlier")
        verdict = judge.verdict()
    assert verdict.details["announced"]["lynn"]["robot"] == 1


# -- no task ------------------------------------------------------------------------------------
def test_survival_says_no_to_a_death_the_scenario_did_not_cause() -> None:
    deaths = [{"name": "robot2", "t": 10.02}]
    ordered = [{"fault": "crash", "robot": 2, "t": 10.0}]
    ok = SurvivalJudge([1, 2], lambda: {1, 2}, deaths, ordered).verdict()
    assert ok.outcome == "survived" and ok.success
    unasked = SurvivalJudge([1, 2], lambda: {1, 2}, deaths, []).verdict()
    assert unasked.outcome == "casualty" and unasked.details["uncaused_deaths"] == deaths
    gone = SurvivalJudge([1, 2], lambda: {1}, deaths, ordered).verdict()
    assert gone.outcome == "casualty" and gone.details["dead_at_end"] == [2]
