"""An obstacle, not the corridor's end (issue 34, people): see-wall-ahead and the stop at a
wall tell a ball, a bin or a person in the corridor from a wall across it; a robot that
stops at one waits, then gives way, and never commits to a landmark there. Each test fails
with its mechanism switched off (``obstacles = False``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scenes import floor, pilot_in

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind import events
from hivemind.behaviors import Pilot, Sensed
from hivemind.behaviors._follow import FollowConfig, FollowCorridor
from hivemind.behaviors._obstacle_wait import WAIT_S, ObstacleWait
from hivemind.behaviors._vision import Vision
from hivemind.perception import (
    DEFAULT_COLOURS,
    DEFAULT_FLOOR,
    CameraGeometry,
    Depth,
    WallDetectors,
    sees_past,
)
from hivemind.perception._depth import NO_FIT
from hivemind.places import TopoMap
from hivemind.roles import PoolRegistry, Role, roleset
from hivemind.worldfile import COLOURS, parse_world

G = CameraGeometry(160, 120)
BEARINGS = np.array([G.bearing_of_column(c) for c in range(G.width)])


def profile(half_width: float, across: float | None = None,
            thing: tuple[float, float, float] | None = None, near_blind: float = 0.9) -> Depth:
    """The depth map a robot on the centre line of a straight corridor would get: each
    column's ray to the first of the side walls (``half_width``), a wall ``across`` at that
    range, and a ``thing`` (forward, lateral, half width: a ball, a person's legs) facing
    the robot; nearer than ``near_blind`` the camera sees no floor (the column is blocked)."""
    xs: list[float] = []
    ys: list[float] = []
    for b in BEARINGS:
        hits: list[float] = []
        if abs(math.sin(b)) > 1e-9:
            hits.append(half_width / abs(math.tan(b)))
        if across is not None:
            hits.append(across)
        if thing is not None:
            fx, fy, half = thing
            if abs(fx * math.tan(b) - fy) <= half:
                hits.append(fx)
        reach = min(hits, default=math.inf)
        xs.append(reach if reach <= 25.0 else math.nan)
        ys.append(reach * math.tan(b) if reach <= 25.0 else math.nan)
    x, y = np.array(xs), np.array(ys)
    blocked = np.isfinite(x) & (x < near_blind)
    rng = np.where(np.isfinite(x), np.hypot(x, y), 30.0)
    third = len(x) // 3
    return Depth(np.zeros(len(x), dtype=np.intp), x, y, rng, blocked,
                 float(rng[:third].min()), float(np.quantile(rng[third:-third], 0.06)),
                 float(rng[-third:].min()), NO_FIT, NO_FIT, None)


@pytest.mark.parametrize("half_width, thing", [
    (0.55, (1.6, 0.0, 0.1)),  # a ball in a 1.1 m service corridor
    (0.9, (2.0, 0.0, 0.225)),  # a person standing on a 1.8 m corridor's centre line
    (0.9, (2.4, 0.1, 0.3)),  # a bin
], ids=["ball-narrow", "person", "bin"])
def test_see_wall_ahead_takes_an_obstacle_for_no_wall(
        half_width: float, thing: tuple[float, float, float]) -> None:
    detectors = WallDetectors(G)
    assert detectors.measure(profile(half_width, across=3.0), half_width).ahead  # a wall
    with_it = profile(half_width, thing=thing)
    assert detectors.measure(with_it, half_width).ahead is False
    detectors.obstacles = False
    assert detectors.measure(with_it, half_width).ahead  # off: the old median calls it a wall


def test_stopped_at_something_the_camera_sees_past_it_unless_it_is_a_wall() -> None:
    """Stopped 0.78 m from it, the thing itself below the camera's view: past a ball or a
    person the corridor goes on; past a wall across, a T's crossbar or a corner, nothing."""
    def past(depth: Depth, half_width: float) -> bool:
        return sees_past(depth.x, depth.y, depth.blocked, BEARINGS, 0.78, half_width)

    assert past(profile(0.55, thing=(0.78, 0.0, 0.1)), 0.55)  # the ball in a narrow corridor
    assert past(profile(0.9, thing=(0.78, 0.0, 0.225), near_blind=0.0), 0.9)  # a person's legs
    assert not past(profile(0.55, across=0.78), 0.55)
    assert not past(profile(0.9, across=0.78), 0.9)
    assert not past(profile(0.9, across=0.78, thing=(0.5, 0.0, 0.2)), 0.9)


def test_an_obstacle_is_waited_for_then_given_way_to() -> None:
    wait = ObstacleWait()
    assert not wait.waited(10.0, 0.8)
    assert not wait.waited(10.0 + WAIT_S - 0.1, 0.8)
    assert wait.waited(10.0 + WAIT_S, 0.8) and wait.given_way == 1
    wait.clear()  # it moved
    assert not wait.waited(30.0, 0.8)


SERVICE = floor("service", {"east": (0.0, 0.0), "west": (12.0, 0.0)}, [("east", "west")],
                width=1.1) + '\n[[object]]\ncolour = "green"\nat = [6.0, 0.0]\n'


def test_a_ball_in_a_narrow_corridor_is_no_landmark(tmp_path: Path, on: bool = True) -> None:
    """Issue 34's unseen floor: a ball lying in a service corridor too narrow to pass it. The
    robot waits at it and backs off to try again; it never commits to a landmark there.
    Switched off (``on=False``: run by hand, 3 s), it stops at the ball as at a wall and,
    refused for want of a landmark there, takes the likeliest one at 17.4 s: the robot is
    lost."""
    path = tmp_path / "service.toml"
    path.write_text(SERVICE)
    got: list[dict[str, object]] = []
    events.install(got.append)
    try:
        with World(parse_world(SERVICE, str(path)), 1,
                   camera=CameraConfig(width=80, height=60)) as world:
            pilot, robot = pilot_in(world, path, "east", 0.0, (80, 60))
            pilot.arrival.obstacles = on  # type: ignore[attr-defined]
            pilot.signals.detectors.obstacles = on  # type: ignore[attr-defined]
            pilot.goto("west")  # type: ignore[attr-defined]
            for _ in range(230):
                robot.cycle()  # type: ignore[attr-defined]
            x, _, _ = world.robot(1).pose()
    finally:
        events.install(None)
    committed = [e for e in got if e["event"] == "arrived"]
    if not on:
        assert committed and x < 6.0  # at the ball, where no landmark is
        return
    assert not committed and x < 6.0
    states = [e["state"] for e in got if e["event"] == "obstacle"]
    assert "waiting" in states and "giving-way" in states


def _seen_green(top: tuple[int, int], floor_targets: bool) -> bool:
    """Whether the pilot's green tracker has a cluster on a grey frame with a green patch
    over rows ``top`` (160 x 120)."""
    registry = PoolRegistry()
    vision = Vision(G, DEFAULT_FLOOR, DEFAULT_COLOURS, registry)
    vision.floor_targets = floor_targets
    (green,) = [m for m in vision.colours.items if m.name == "green"]
    vision.colours.bind_item(green, roleset(Role.TARGET))
    vision.trackers.track(Role.TARGET)
    image = np.full((G.height, G.width, 3), 110, dtype=np.uint8)
    image[top[0]:top[1], 72:88] = np.array(COLOURS["green"]) * 255
    for _ in range(3):
        vision.look(Sensed(0.0, image, (0.0, 0.0, 0.0), (0.0, 0.0), [math.nan] * 16), False)
    return bool(vision.trackers.see_object() & Role.TARGET.bit)


def test_a_passerbys_top_in_the_task_colour_is_no_target() -> None:
    """A person's top (0.85-1.45 m up) is higher than the camera (0.6 m): at 3 m it fills rows
    0-16 of 120, above the horizon (29.5), where nothing the tasks look for is. A ball or the
    intruder's legs stand on the floor, below it. Off, the trackers take the top."""
    top = (0, int(G.project(3.0, 0.0, 0.85)[0]))  # type: ignore[index]
    assert top[1] < G.horizon_row
    assert not _seen_green(top, True)
    assert _seen_green(top, False)
    assert _seen_green((int(G.project(3.0, 0.0, 0.2)[0]), int(G.project(3.0, 0.0, 0.0)[0])),  # type: ignore[index]
                       True)  # a ball 3 m ahead


TEE = TopoMap.from_text(floor("tee", {"west": (0.0, 0.0), "mid": (10.0, 0.0),
                                      "east": (20.0, 0.0), "spur": (10.0, -6.0)},
                              [("west", "mid"), ("mid", "east"), ("mid", "spur")]))


def _stopped_at_a_wall(off: tuple[float, float], along_leg: float) -> tuple[Pilot, Sensed]:
    """A pilot at ``mid`` making for the spur (heading 270), dead-reckoned ``off`` from the
    landmark after ``along_leg`` m of odometer, stopped 0.78 m from a wall across (the
    main corridor's): for 2 s, as follow-corridor held it."""
    pilot = Pilot(TEE, G, "mid", 270.0)
    pilot.goto("spur")
    pilot.phase = "driving"
    pilot.reckoner.displacement = np.array(off)
    pilot.reckoner.since_anchor = along_leg
    pilot.vision.depth = profile(0.9, across=0.78)
    pilot.arrival.armed = False
    pilot.arrival.wall_stop.since = 8.0
    sonar = [math.nan] * 16
    sonar[11] = 0.58  # the front sonar: 0.78 m from the base's centre
    return pilot, Sensed(10.0, None, (0.0, 0.0, 0.0), (0.0, 0.0), sonar)


def test_a_wall_short_of_leaving_the_landmark_along_the_leg_is_a_blocked_leg() -> None:
    """Given way (backed off 0.8 m, stepped aside 0.8 m: 1.6 m of odometer) and stopped at a
    wall 0.3 m down the leg: the leg is blocked, no arrival. Off, it arrives at the wall (at
    seed's people a comb's robot so committed to its own landmark 1.4 m off it 37 times)."""
    pilot, s = _stopped_at_a_wall((0.8, -0.3), 1.6)
    features = pilot.signals.update(s.t, 1.6, None, 0.9, 0.0, s.sonar)
    assert pilot.arrival.driving(s, features, pilot.leg) == "blocked"
    pilot.arrival.obstacles = False
    assert pilot.arrival.driving(s, features, pilot.leg) == "wall"


def test_blocked_off_the_landmarks_centre_the_robot_steps_back_to_it() -> None:
    pilot, s = _stopped_at_a_wall((0.8, -0.3), 1.6)
    assert pilot.give_way.leg_blocked(s, pilot.leg, TEE.index["spur"], s.t) == "turning-aside"
    assert pilot.turn.goal is not None
    assert abs(math.degrees(pilot.turn.goal) % 360.0 - 180.0) < 25.0  # back west, to mid
    pilot, s = _stopped_at_a_wall((0.8, -0.3), 1.6)
    pilot.give_way.homing = False
    assert pilot.give_way.leg_blocked(s, pilot.leg, TEE.index["spur"], s.t) == "backing"


@pytest.mark.parametrize("on", [True, False])
def test_what_stays_three_waits_is_taken_as_it_is(on: bool) -> None:
    """Stood at the same thing (it looks passable: a person's legs) for three waits in all,
    given way in between and the stop flickering off and on: it stays, and is taken as it
    is. Half way down the spur's corridor the leg is blocked (the route goes round); just
    short of the spur, where the map puts the corridor's end, it is the wall arrival there
    (a bare wall at seed's noise fooled the obstacle rule for 120 s). Off: wait and give
    way for ever."""
    for along, stays in ((2.0, "blocked"), (5.5, "wall")):
        pilot, s = _stopped_at_a_wall((0.0, -along), along)
        pilot.arrival.obstacle_stays = on
        pilot.vision.depth = profile(0.9, thing=(0.78, 0.0, 0.225), near_blind=0.0)
        features = pilot.signals.update(s.t, along, None, 0.9, 0.0, s.sonar)
        got = []
        t = s.t
        for _ in range(3):  # a wait, then a give-way and the leg again (a new leg)
            for _ in range(int(WAIT_S / 0.1) + 2):
                t += 0.1
                got.append(pilot.arrival.driving(dataclasses.replace(s, t=t), features,
                                                 pilot.leg))
            pilot.arrival.new_leg()
            t += 5.0  # backing, turning: no obstacle time
        per_wait = len(got) // 3
        assert set(got[:2 * per_wait]) == {"obstacle"}  # two waits: a passerby's time
        assert got[2 * per_wait:].count(stays) == (1 if on else 0)
        assert set(got) <= {"obstacle", stays}


@pytest.mark.parametrize("stalls", [True, False])
def test_a_robot_held_where_it_is_whatever_follow_corridor_says_has_stopped(
        stalls: bool) -> None:
    """Half way from mid to east, the camera sees the corridor open ahead (follow-corridor
    says go) but the robot makes no headway: wedged against a bin beside the corridor, as at
    seed (it stood silent for 140 s). Past ``STALL_S`` and the wall stop time the stop is
    taken like any other; making headway it never is. Off (``stalls``): it stands for ever."""
    from hivemind.behaviors._arrival import STALL_S

    pilot = Pilot(TEE, G, "mid", 0.0)
    pilot.goto("east")
    pilot.phase = "driving"
    pilot.reckoner.displacement = np.array([5.0, 0.0])
    pilot.reckoner.since_anchor = 5.0
    pilot.vision.depth = profile(0.9)
    pilot.arrival.armed = False
    pilot.arrival.wall_stop.stalls = stalls
    s = Sensed(10.0, None, (0.0, 0.0, 0.0), (0.0, 0.0), [math.nan] * 16)
    features = pilot.signals.update(s.t, 5.0, None, 0.9, 0.0, s.sonar)
    assert pilot.follow.translation(pilot.vision.depth, s.sonar) > 0.1  # it would drive
    causes = [pilot.arrival.driving(dataclasses.replace(s, t=10.0 + 0.1 * n), features,
                                    pilot.leg) for n in range(int((STALL_S + 4.0) / 0.1))]
    assert any(c is not None for c in causes) is stalls
    assert all(c is None for c in causes[:int(STALL_S / 0.1)])  # not before STALL_S
    pilot.arrival.new_leg()
    moving = []
    for n in range(int((STALL_S + 4.0) / 0.1)):  # 0.3 m/s of headway
        pilot.reckoner.displacement = np.array([5.0 + 0.03 * n, 0.0])
        moving.append(pilot.arrival.driving(dataclasses.replace(s, t=30.0 + 0.1 * n),
                                            features, pilot.leg))
    assert moving == [None] * len(moving)


def test_a_stall_is_counted_through_the_moments_follow_corridor_holds_the_robot() -> None:
    """Wedged, with follow-corridor's word flickering: it holds the robot 0.8 s, then
    says go for 0.8 s, and so on, and the robot never moves. Neither the wall stop (a
    moment at a time) nor the headway count may restart at each hold: the stop is taken."""
    from hivemind.behaviors._arrival import STALL_S

    pilot = Pilot(TEE, G, "mid", 0.0)
    pilot.goto("east")
    pilot.phase = "driving"
    pilot.reckoner.displacement = np.array([5.0, 0.0])
    pilot.reckoner.since_anchor = 5.0
    pilot.arrival.armed = False
    pilot.vision.depth = profile(0.9)
    near = [math.nan] * 16
    near[11] = 0.3  # the front sonar hears something close: follow-corridor holds
    s = Sensed(10.0, None, (0.0, 0.0, 0.0), (0.0, 0.0), [math.nan] * 16)
    features = pilot.signals.update(s.t, 5.0, None, 0.9, 0.0, s.sonar)
    assert pilot.follow.translation(pilot.vision.depth, near) < 0.02
    assert pilot.follow.translation(pilot.vision.depth, s.sonar) > 0.1
    causes = []
    for n in range(int((STALL_S + 6.0) / 0.1)):  # 0.8 s held, 0.8 s told to go, ...
        sonar = near if (n // 8) % 2 else s.sonar
        causes.append(pilot.arrival.driving(dataclasses.replace(s, t=10.0 + 0.1 * n,
                                                                sonar=sonar),
                                            features, pilot.leg))
    assert any(c is not None for c in causes)


@pytest.mark.parametrize("half", [0.01, 0.02, 0.035])
def test_a_few_noisy_columns_are_no_thing_to_pass_and_a_ball_is(half: float) -> None:
    """At seed one frame in ten held a 'thing' 0-7 cm wide a metre ahead on a clear corridor
    (a few columns the camera's noise ended short); each began pass-obstacle's hold, 2.5 s at
    ``pass_speed``, and the town crier drove at 0.35 m/s for half its run. A ball (0.2 m
    across) is still passed; with the width floor off (0) the noise is passed too."""
    follow = FollowCorridor(G, FollowConfig(max_speed=1.0))
    noise = profile(0.9, thing=(1.0, 0.0, half))
    assert follow.obstacle(noise, 0.0) is None
    follow.step(noise, (math.nan,) * 16, 0.0)
    assert follow.arbiter.winner != "pass-obstacle" and not follow.passing
    ball = profile(0.9, thing=(1.2, 0.0, 0.1))
    follow.step(ball, (math.nan,) * 16, 0.0)
    assert follow.arbiter.winner == "pass-obstacle"
    off = FollowCorridor(G, FollowConfig(max_speed=1.0, pass_min_width=0.0))
    assert off.obstacle(noise, 0.0) is not None
