"""Honest reboots (issue 34, part 4): a robot told only its landmark finds its heading, and one
told nothing localizes on the whole map, and its teammates keep working meanwhile; each test
fails with its mechanism switched off (``RelocalizeConfig(global_prior=False)``: the robot
believes the landmark it was told, or the map's first, facing 0 degrees, as robots not told
them used to)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
import pytest

from hil.reality.spec import realism_of
from hil.run.in_process import InProcessRobot
from hil.world.geometry import told_pose
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind import events
from hivemind.behaviors import Pilot, PilotConfig
from hivemind.behaviors._lost import corridor_axis
from hivemind.console.lexicon import parse
from hivemind.mind import Mind
from hivemind.perception import CameraGeometry
from hivemind.places import GlobalLocalizer, RelocalizeConfig, TopoMap
from hivemind.places._relocalize import OFFSETS, rotate
from hivemind.tasks.program import TeamProgram
from hivemind.tasks.sentry import Sentry, guard_post
from hivemind.tasks.view import TeamView
from hivemind.worldfile import load_world
from tests.scenes import BEND, WORLDS, floor

NU = WORLDS / "nu-3west.toml"
OFF = RelocalizeConfig(global_prior=False)


def test_the_global_belief_converges_on_the_truth_from_a_uniform_prior() -> None:
    """Arrivals on a route of nu-3west, measured in a frame turned 90 degrees from the map's:
    the joint belief finds the landmark and the turn; with the global prior off it does not."""
    tmap = TopoMap.from_file(NU)
    route = [tmap.index[n] for n in ("brian", "pinku", "ming", "reader")]
    turn = 90.0  # the working frame is the map's turned by this

    def belief(config: RelocalizeConfig) -> GlobalLocalizer:
        g = GlobalLocalizer(tmap, None, config)
        for prev, here in zip([route[0], *route], route, strict=False):
            heading = tmap.heading(prev, here) if prev != here else tmap.heading(route[0],
                                                                                route[1])
            k = tmap.xy[here] - tmap.xy[prev]
            g.arrive(rotate(k, -turn), heading - turn, tmap.expected_walls(here, heading))
        return g

    on = belief(RelocalizeConfig())
    assert on.converged and on.best().landmark == route[-1] and on.best().offset == turn
    off = belief(OFF)
    assert off.best().landmark != route[-1]


@pytest.fixture
def nu_world() -> Iterator[World]:
    world = World(load_world(NU), 1, seed=1, camera=CameraConfig(width=160, height=120))
    yield world
    world.close()


def reboot(world: World, pose: tuple[float, float, float], told: str,
           config: RelocalizeConfig | None = None, seconds: float = 90.0,
           sonar_checks: bool = True) -> dict[str, Any]:
    """One robot's mind started afresh at ``pose`` told ``told``, run in-process until it is
    localized; what it claimed, the truth, and what it shared while lost."""
    x, y, yaw = pose
    world.teleport(1, x, y, math.radians(yaw))
    world.step()
    spec = world.spec
    tmap = TopoMap.from_world(spec)
    start, heading, _ = told_pose(spec, world.robot(1).pose(), told)
    got: list[dict[str, Any]] = []
    events.install(got.append)
    mind = Mind(1, tmap, world.camera.geometry(), None if start == "unknown" else start,
                heading, say=lambda text: None,
                config=PilotConfig(relocalize=config or RelocalizeConfig()))
    assert mind.pilot.lost is not None
    mind.pilot.lost.sonar_checks = sonar_checks
    robot = InProcessRobot(world, 1, mind.pilot)
    shared_while_lost: set[Any] = set()
    try:
        while world.time < seconds and mind.pilot.lost is not None:
            v, w = mind.cycle(robot.sense())
            robot.body.set_velocity_targets(v, w)
            for _ in range(robot.steps_per_cycle):
                world.step()
            if mind.pilot.lost is not None:
                shared_while_lost.add((mind.program.shared_values()["source_node"], mind.mode))
    finally:
        events.install(None)
    fix = next((e for e in got if e["event"] == "localized"), None)
    tx, ty, tyaw = world.robot(1).pose()
    truth = tmap.names[int(np.argmin(np.hypot(*(tmap.xy - (tx, ty)).T)))]
    err = math.degrees(math.remainder(mind.pilot.reckoner.heading - tyaw, 2 * math.pi))
    return {"fix": fix, "truth": truth, "heading_err": err, "lost": shared_while_lost,
            "events": got}


def test_told_its_landmark_it_finds_its_heading(nu_world: World) -> None:
    """Rebooted 2 m from lynn facing away from it, told "lynn" and no heading: it finds its
    heading and where it is, claiming no place and running no task till then. Off (it takes
    heading 0, as robots not told one did), it faces the wrong way."""
    on = reboot(nu_world, (2.0, 0.0, 180.0), "landmark")
    assert on["fix"] is not None and on["fix"]["at"] == on["truth"]
    assert abs(on["heading_err"]) < 10.0
    assert on["lost"] == {(None, "localizing")}
    off = reboot(nu_world, (2.0, 0.0, 180.0), "landmark", OFF, seconds=30.0)
    assert off["fix"] is None or off["fix"]["at"] != off["truth"] \
        or abs(off["heading_err"]) > 90.0


def test_told_nothing_it_localizes_on_the_whole_map(nu_world: World) -> None:
    """Rebooted between pinku and ming and told nothing: its first committed landmark is the
    truth. Off (the map's first landmark, 0 degrees), it is not."""
    on = reboot(nu_world, (12.0, 0.0, 0.0), "unknown")
    assert on["fix"] is not None and on["fix"]["at"] == on["truth"]
    off = reboot(nu_world, (12.0, 0.0, 0.0), "unknown", OFF, seconds=30.0)
    assert off["fix"] is None or off["fix"]["at"] != off["truth"]


@pytest.mark.parametrize("on", [True, False])
def test_a_lost_teammate_holds_no_post_and_its_teammates_keep_working(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, on: bool) -> None:
    """Robot 1 rebooted and is finding where it is (alive, no place). Robot 2 searches on
    (find), and holds the exit itself (sentry): the lowest id alive would make the lost
    robot the guard, the exit open and robot 2 off searching (off: ``lost_hold_nothing``)."""
    monkeypatch.setattr(Sentry, "lost_hold_nothing", on)
    path = tmp_path / "bend.toml"
    path.write_text(BEND)
    tmap = TopoMap.from_file(path)
    for command, mode in (("find green", "search"), ("sentry green", "guard" if on else "search")):
        pilot = Pilot(tmap, CameraGeometry(160, 120), "mid", 0.0)
        program = TeamProgram(2, tmap, pilot, lambda text: None)
        bindings = parse(command).bindings  # type: ignore[union-attr]
        for t in range(3):
            program.cycle(0.1 * t, TeamView(me=2, alive=frozenset({1, 2}), bindings=bindings,
                                            places={1: (None, None)}))
        assert program.mode == mode, command
        assert pilot.destination is not None  # on its way: to search, or to the exit


@pytest.mark.parametrize("nearest_echo", [True, False])
def test_at_seed_a_rebooted_robot_takes_the_axes_from_its_nearest_echo(nearest_echo: bool
                                                                     ) -> None:
    """At lynn's corner facing down the corridor to brian, the end wall 0.2 m behind, with
    ``seed`` realism's sonar (smooth walls: a beam off a wall's normal hears nothing): the
    nearest echo gives the corridor's axis; the far pairs (off) give two oblique beams that
    heard nothing, 35-45 degrees off it (a diagonal into the corner's walls)."""
    world = World(load_world(NU), 1, seed=7001, camera=CameraConfig(width=32, height=24),
                  realism=realism_of("seed"))
    try:
        for yaw in (0.0, 10.0):
            world.teleport(1, -0.2, 0.0, math.radians(yaw))
            for _ in range(40):
                world.step()
            axis = corridor_axis([float(r) for r in world.sonar(1)], nearest_echo)
            off = abs(math.remainder(yaw + axis, 90.0))  # lynn's corridors: along the axes
            assert (off <= 11.25) is nearest_echo, (yaw, axis)  # within half the ring's spacing
    finally:
        world.close()


@pytest.mark.parametrize("on", [True, False])
def test_a_lost_robot_stands_where_it_woke_till_a_teammate_holds_the_exit(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, on: bool) -> None:
    """Robot 1 rebooted lost in a sentry task (it may be the old guard, at the exit): it stays
    waking, standing, while robot 2 is on its way elsewhere, and goes to localize once robot 2
    is on its last leg into the exit. In find it goes at once; so it does with the mechanism
    off (``lost_stand_by_exit``)."""
    monkeypatch.setattr(Sentry, "lost_stand_by_exit", on)
    path = tmp_path / "bend.toml"
    path.write_text(BEND)
    tmap = TopoMap.from_file(path)
    door, mid, corner = (tmap.index[n] for n in ("door", "mid", "corner"))
    for command, stands in (("sentry green", on), ("find green", False)):
        pilot = Pilot(tmap, CameraGeometry(160, 120), None, None)
        program = TeamProgram(1, tmap, pilot, lambda text: None)
        bindings = parse(command).bindings  # type: ignore[union-attr]
        assert pilot.lost is not None
        pilot.lost.since = 0.0  # it woke at 0 (its pilot's first cycle)

        for t, place in ((0.0, (corner, mid)), (1.0, (corner, mid)), (2.0, (corner, mid)),
                         (2.5, (mid, door))):  # robot 2 comes; at 2.5 on its last leg in
            program.cycle(t, TeamView(me=1, alive=frozenset({1, 2}), bindings=bindings,
                                      places={1: (None, None), 2: place}))
            if t == 2.0:
                assert pilot.lost.woken(2.0) is not stands, command
        assert pilot.lost.woken(2.5), command
        assert program.mode == "localizing"


def test_where_the_exit_is_a_dead_end_the_lost_robot_goes_once_the_guard_nears_its_post(
        tmp_path: Path) -> None:
    """The exit a dead end off a junction: the guard's post is the junction (``guard_post``),
    and the guard on its last leg into it releases the lost robot, as a guard into the exit
    does elsewhere. Waiting for a teammate bound for the exit itself, the lost robot stood
    for the whole run at the junction the guard held (office-7-s770323109, seed realism)."""
    path = tmp_path / "tee.toml"
    path.write_text(floor("tee", {"door": (0.0, 12.0), "hub": (0.0, 0.0), "west": (-12.0, 0.0),
                                  "east": (12.0, 0.0)},
                          [("door", "hub"), ("hub", "west"), ("hub", "east")], exit_="door"))
    tmap = TopoMap.from_file(path)
    hub, west, east = (tmap.index[n] for n in ("hub", "west", "east"))
    assert guard_post(tmap) == hub
    pilot = Pilot(tmap, CameraGeometry(160, 120), None, None)
    program = TeamProgram(1, tmap, pilot, lambda text: None)
    bindings = parse("sentry green").bindings  # type: ignore[union-attr]
    assert pilot.lost is not None
    pilot.lost.since = 0.0
    for t, place in ((0.0, (east, west)), (2.0, (east, west)), (2.5, (west, hub))):
        program.cycle(t, TeamView(me=1, alive=frozenset({1, 2}), bindings=bindings,
                                  places={1: (None, None), 2: place}))
        assert pilot.lost.woken(t) is (t == 2.5), t


@pytest.mark.parametrize("early_stops", [True, False])
@pytest.mark.parametrize("short", [2.4, 3.0])
def test_a_stop_short_of_a_landmark_is_taken_back_when_the_landmark_follows(
        early_stops: bool, short: float) -> None:
    """Lost on nu-3west, the working frame turned 90 degrees from the map's: the robot stops
    2.4 m short of aaron (the side sonars saw its opening early; within their early-firing
    range), or 3 m short (halfway, beyond it, and doubted), then drives on to aaron on the
    same heading. Taken back, the stop costs nothing: aaron, believed; standing, both
    arrivals misfit by the stop and the belief is wrong or doubted (off: ``early_stops``)."""
    tmap = TopoMap.from_file(NU)
    ix, turn = tmap.index, 90.0
    g = GlobalLocalizer(tmap, None, RelocalizeConfig(early_stops=early_stops))
    here, prev = tmap.xy[ix["lynn"]], "lynn"
    for name, by in (("brian", 0.0), ("pinku", 0.0), ("hammond", 0.0), ("donna", 0.0),
                     ("aaron", short), ("aaron", 0.0)):
        h = tmap.heading(ix[prev], ix[name])
        at = tmap.xy[ix[name]] - by * np.array([math.cos(math.radians(h)),
                                                 math.sin(math.radians(h))])
        best = g.arrive(rotate(at - here, -turn), h - turn, tmap.expected_walls(ix[name], h))
        here, prev = at, name if by == 0.0 else prev
    assert g.doubt is not None
    right = tmap.names[best.landmark] == "aaron" and not g.doubt.doubted and g.converged
    assert right is early_stops, (tmap.names[best.landmark], g.doubt)


@pytest.mark.parametrize("sonar_checks", [True, False])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_bin_against_a_side_wall_is_no_side_corridor_to_a_lost_robot(
        tmp_path: Path, sonar_checks: bool, side: float) -> None:
    """Rebooted lost 2.5 m before "mid" on a straight corridor, told mid, at ``ideal``: a bin
    against one side wall 3 m past mid takes the camera's wall line away there (an
    opening), and the robot stops at it. The side sonar hears the bin: a wall, so the stop
    is a plain corridor and no arrival (``lost_stop_refused``), and the robot drives on.
    Unchecked (off: ``Lost.sonar_checks``), the bin was an arrival at mid, 3 m from it."""
    path = tmp_path / "line.toml"
    path.write_text(floor("line", {"west": (0.0, 0.0), "mid": (13.0, 0.0),
                                   "far": (26.0, 0.0)},
                          [("west", "mid"), ("mid", "far")], width=1.98))
    world = World(load_world(path), 1, seed=1, camera=CameraConfig(width=160, height=120))
    try:
        half = [0.3, 0.17, 0.3]  # a recycling bin's size
        client = world.client
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client)
        look = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half,
                                    rgbaColor=[0.2, 0.2, 0.22, 1], physicsClientId=client)
        pb.createMultiBody(0, shape, look, [16.0, side * (0.99 - half[1]), half[2]],
                           physicsClientId=client)
        got = reboot(world, (10.5, 0.0, 0.0), "landmark", seconds=14.0,
                     sonar_checks=sonar_checks)["events"]
    finally:
        world.close()
    arrivals = [e for e in got if e["event"] == "relocalizing"]
    refused = [e for e in got if e["event"] == "lost_stop_refused"]
    if sonar_checks:
        assert refused and not arrivals, got
    else:
        assert arrivals and arrivals[0]["at"] == "mid" and not refused, got


@pytest.mark.parametrize("fittest_stop", [True, False])
@pytest.mark.parametrize("past", [1.2, 1.9, 2.4])
def test_a_stop_just_after_a_landmark_is_dropped_when_the_landmark_fits_better(
        tmp_path: Path, fittest_stop: bool, past: float) -> None:
    """Lost on a spine with side corridors, the working frame turned 90 degrees: the robot
    arrives at b rightly, drives straight on, and is stopped ``past`` m on (a passerby, a
    misread opening) where it reads c's walls, then drives on to c and d. Weighed, the stop
    fits worse than b and is dropped: the belief is, arrival for arrival, the one of a robot
    never stopped there. Unweighed (off: ``fittest_stop``), the later stop replaced b, its
    walls were lost and the belief differs (U-9-s1020030604: localized 6 m wrong)."""
    path = tmp_path / "spine.toml"
    path.write_text(floor("spine", {"west": (0.0, 0.0), "a": (6.0, 0.0), "b": (12.0, 0.0),
                                    "c": (18.0, 0.0), "d": (24.0, 0.0), "an": (6.0, 6.0),
                                    "bs": (12.0, -6.0), "cn": (18.0, 6.0)},
                          [("west", "a"), ("a", "b"), ("b", "c"), ("c", "d"), ("a", "an"),
                           ("b", "bs"), ("c", "cn")]))
    tmap = TopoMap.from_file(path)
    ix, turn = tmap.index, 90.0

    def drive(stops: list[tuple[str, float, str]]) -> tuple[GlobalLocalizer, list[Any]]:
        g = GlobalLocalizer(tmap, None, RelocalizeConfig(fittest_stop=fittest_stop))
        here, beliefs = tmap.xy[ix["west"]], []
        for name, by, reads in stops:
            at = tmap.xy[ix[name]] + np.array([by, 0.0])
            g.arrive(rotate(at - here, -turn), -turn, tmap.expected_walls(ix[reads], 0.0))
            here = at
            beliefs.append(g.belief.copy())
        return g, beliefs

    route = [("a", 0.0, "a"), ("b", 0.0, "b"), ("c", 0.0, "c"), ("d", 0.0, "d")]
    clean, want = drive(route)
    stopped, got = drive([*route[:2], ("b", past, "c"), *route[2:]])
    assert tmap.names[clean.best().landmark] == "d" and clean.converged
    same = all(np.allclose(w, g) for w, g in zip(want, got[:2] + got[3:], strict=True))
    assert same is fittest_stop
    assert (stopped.late, stopped.early > 0) == (int(fittest_stop), not fittest_stop)


@pytest.mark.parametrize("fittest_stop", [True, False])
def test_told_its_landmark_a_false_stop_after_it_waits_for_the_next_arrival(
        tmp_path: Path, fittest_stop: bool) -> None:
    """Told "mid", the robot drives 2.6 m to it (walls both sides: right), is stopped 1.9 m
    on and reads a T's end there (wall ahead, openings both sides: "far"'s walls), then
    drives on to far. Both stops fit alike as the first arrival; kept as two readings, the
    robot commits on neither till far settles them: then far, rightly. Unforked (off:
    ``fittest_stop``), the later stop replaced mid and the robot, 11 m short of far,
    committed to far at once (U-9-s1020030604: localized 6 m wrong)."""
    path = tmp_path / "tee.toml"
    path.write_text(floor("tee", {"west": (0.0, 0.0), "mid": (13.0, 0.0), "far": (26.0, 0.0),
                                  "up": (26.0, 13.0), "down": (26.0, -13.0)},
                          [("west", "mid"), ("mid", "far"), ("far", "up"), ("far", "down")]))
    tmap = TopoMap.from_file(path)
    ix = tmap.index
    tee = tmap.expected_walls(ix["far"], 0.0)
    g = GlobalLocalizer(tmap, ix["mid"], RelocalizeConfig(fittest_stop=fittest_stop))
    g.arrive(np.array([2.6, 0.0]), 0.0, tmap.expected_walls(ix["mid"], 0.0))
    stopped = g.arrive(np.array([1.9, 0.0]), 0.0, tee)
    assert g.converged is not fittest_stop
    if not fittest_stop:
        assert tmap.names[stopped.landmark] == "far"  # wrong: the robot is 11 m short of it
        return
    best = g.arrive(np.array([11.1, 0.0]), 0.0, tee)
    assert tmap.names[best.landmark] == "far" and best.offset == 0.0 and g.converged
    assert (g.late, g.early) == (1, 0)


@pytest.mark.parametrize("nearest_told", [True, False])
def test_the_first_legs_length_says_whether_the_told_landmark_or_its_neighbour_was_reached(
        tmp_path: Path, nearest_told: bool) -> None:
    """Told "mid" (the nearest landmark), the robot drives 2.6 m and arrives on heading 0,
    walls both sides and the way on open: that fits mid (it woke 2.6 m before it) and "far"
    13 m on alike, walls and all, but the nearest landmark being mid leaves the robot no
    way to have been 2.6 m from far (U-9-s1020030604: it believed the neighbour, and
    localized 6 m wrong). Off (``nearest_told``): the neighbour is as likely."""
    path = tmp_path / "line.toml"
    path.write_text(floor("line", {"west": (0.0, 0.0), "mid": (13.0, 0.0), "far": (26.0, 0.0),
                                   "end": (39.0, 0.0)},
                          [("west", "mid"), ("mid", "far"), ("far", "end")]))
    tmap = TopoMap.from_file(path)
    ix = tmap.index
    g = GlobalLocalizer(tmap, ix["mid"], RelocalizeConfig(nearest_told=nearest_told))
    best = g.arrive(np.array([2.6, 0.0]), 0.0, tmap.expected_walls(ix["mid"], 0.0))
    mid = g.belief[OFFSETS.index(0.0), ix["mid"]]
    far = g.belief[OFFSETS.index(0.0), ix["far"]]
    assert tmap.expected_walls(ix["mid"], 0.0) == tmap.expected_walls(ix["far"], 0.0)
    if nearest_told:
        assert tmap.names[best.landmark] == "mid" and mid > 10 * far
    else:
        assert far == pytest.approx(mid)
    # driven 9 m it was nearer far than mid when it woke: far, not mid
    g = GlobalLocalizer(tmap, ix["mid"], RelocalizeConfig(nearest_told=nearest_told))
    best = g.arrive(np.array([9.0, 0.0]), 0.0, tmap.expected_walls(ix["far"], 0.0))
    assert (tmap.names[best.landmark] == "far") or not nearest_told
