"""Approach, turn-to and unwedge (seed 7.5.1-7.5.3), and the pilot behind goto(role) (7.4.4)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from scenes import BALLS, WORLDS, look_at, nearest_landmark, pilot_in

from hil.run.in_process import InProcessRobot
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.behaviors import Pilot, PilotConfig, TurnTo, Unwedge, approach
from hivemind.control import GotoContext, MethodStep, make_goto
from hivemind.perception import CameraGeometry, TrackerConfig, TrackerPool, colour_pool
from hivemind.places import TopoMap, place_pool
from hivemind.roles import PoolRegistry, Role, roleset
from hivemind.worldfile import load_world, parse_world


def test_approach_drives_to_the_ball_and_stops_when_near() -> None:
    size = (160, 120)
    g = CameraGeometry(*size)
    with World(parse_world(BALLS), 1, camera=CameraConfig(width=size[0], height=size[1])) as world:
        (red,) = [o.spec for o in world.objects if o.spec.colour == "red"]
        look_at(world, (red.x, red.y), 3.0, 12.0)  # off to the left, 3 m away
        colours = colour_pool()
        colours.bind_item(colours.items[0], roleset(Role.OBJECT))
        trackers = TrackerPool(g, colours)
        trackers.track(Role.OBJECT)
        for _ in range(TrackerConfig().confirm[0] - 1):  # see-object? once confirmed
            trackers.update(world.render_camera(1))
        body = world.robot(1)
        for _ in range(150):
            trackers.update(world.render_camera(1))
            b = approach(Role.OBJECT, trackers, g)
            assert b.active
            body.set_velocity_targets(b.motor.translation, b.motor.rotation)
            world.step_for(0.1)
            if b.motor.translation < 0.01 and abs(b.motor.rotation) < 0.02:
                break
        assert trackers.near_object() & Role.OBJECT.bit
        x, y, _ = body.pose()
        gap = math.dist((x, y), (red.x, red.y))
        assert 0.7 < gap < 1.1  # near_distance is 1 m from the base's centre
        assert not world.bumpers(1).any()
        trackers.untrack(Role.OBJECT)
        assert not approach(Role.OBJECT, trackers, g).active


@pytest.mark.parametrize("goal_deg", [90.0, -135.0, 180.0, 10.0])
def test_turn_to_turns_in_place_to_the_heading(goal_deg: float) -> None:
    spec = dataclasses.replace(load_world(WORLDS / "office-3x4.toml"), objects=[])
    with World(spec, 1) as world:
        world.teleport(1, 5.0, 5.0, 0.0)  # the middle of a crossing
        world.step()
        body = world.robot(1)
        turn = TurnTo()
        turn.start(math.radians(goal_deg))
        for _ in range(100):
            b = turn.step(body.pose()[2])
            if turn.done:
                break
            assert b.motor.translation == 0.0
            body.set_velocity_targets(0.0, b.motor.rotation)
            world.step_for(0.1)
        body.stop()
        world.step_for(0.5)
        assert turn.done
        err = math.degrees(math.remainder(body.pose()[2] - math.radians(goal_deg), 2 * math.pi))
        assert abs(err) < 4.0  # tolerance 2 deg, plus the deceleration after the last step
        x, y, _ = body.pose()
        assert math.dist((x, y), (5.0, 5.0)) < 0.02


def test_unwedge_turns_a_robot_that_cannot_move_towards_the_open_side() -> None:
    unwedge = Unwedge()
    t = 0.0
    fired = None
    while t < 5.0:
        b = unwedge.step(t, commanded_v=0.4, measured_v=0.0, room_left=0.5, room_right=3.0)
        if b.active:
            fired = t
            break
        t += 0.1
    assert fired is not None and 1.4 < fired < 1.7  # t_stuck = 1.5 s of no motion
    assert b.motor.rotation < 0 and b.motor.translation == 0.0  # open space on the right
    # It is open loop: it turns for turn_time whatever the inputs say.
    assert unwedge.step(fired + 0.5, 0.0, 0.3, 3.0, 0.5).active
    assert not unwedge.step(fired + 1.3, 0.0, 0.3, 3.0, 0.5).active
    # Waiting or turning in place is not being stuck.
    quiet = Unwedge()
    assert not any(quiet.step(k * 0.1, 0.0, 0.0, 1.0, 1.0).active for k in range(50))


def test_goto_of_a_role_bound_to_a_landmark_drives_there() -> None:
    """The control runtime's generic goto (goto-place) running the pilot's goto-landmark."""
    path = WORLDS / "nu-3west.toml"
    size = (80, 60)
    spec = dataclasses.replace(load_world(path), objects=[])
    with World(spec, 1, camera=CameraConfig(width=size[0], height=size[1])) as world:
        pilot, robot = pilot_in(world, path, "gauntlet", 270.0, size)
        assert isinstance(pilot, Pilot)
        registry = PoolRegistry()
        places = place_pool(pilot.map, registry)
        ctx = GotoContext(trackers=pilot.trackers.pool, places=places,
                          see_object=pilot.trackers.see_object,
                          approach=lambda role, now: MethodStep(),
                          goto_landmark=pilot.goto_landmark)
        places.bind_item("pinku", roleset(Role.DESTINATION))
        call = make_goto().invoke(Role.DESTINATION, ctx)
        for _ in range(600):
            step = call.step(world.time)
            assert step.running == ("goto-place",)
            robot.cycle()  # type: ignore[attr-defined]
            if step.done:
                break
        assert step.done and step.finished_by == "goto-place"
        truth, off = nearest_landmark(world, pilot)
        assert pilot.map.names[truth] == "pinku" and off < 0.4
        assert [pilot.map.names[a.landmark] for a in pilot.arrivals] == ["lynn", "brian",
                                                                         "pinku"]


@pytest.mark.parametrize("on", [True, False], ids=["approach_vp_correction", "off"])
def test_closing_in_on_a_target_the_vanishing_point_keeps_the_heading(on: bool) -> None:
    """A sentry chasing the intruder drives no leg, and its heading had no correction: at
    seed it drifted 10 deg in 88 m (L-21-s1100033003), and the robot believed itself 9.5 m
    beside the corridor. Closing in on a ball down a corridor with its heading 8 deg off,
    the corridor it is in corrects it; off, the error stays."""
    size = (160, 120)
    with World(parse_world(BALLS), 1, camera=CameraConfig(width=size[0], height=size[1])) as world:
        world.teleport(1, 0.0, 0.0, 0.0)  # at east, facing down the corridor
        world.step()
        tmap = TopoMap.from_text(BALLS)
        config = dataclasses.replace(PilotConfig(), approach_vp_correction=on)
        pilot = Pilot(tmap, CameraGeometry(*size), "east", -8.0, config)  # believes 8 deg right
        (red,) = [m for m in pilot.colours.items if m.name == "red"]
        pilot.colours.bind_item(red, Role.OBJECT.bit)
        pilot.trackers.track(Role.OBJECT)
        pilot.approach_role = Role.OBJECT
        robot = InProcessRobot(world, 1, pilot)
        for _ in range(200):  # the red ball is 6 m down the corridor
            v, w = robot.cycle()
            if world.robot(1).pose()[0] > 3.5:
                break
        x, _, yaw = world.robot(1).pose()
        assert x > 3.5  # it closed in
        error = abs(math.degrees(pilot.reckoner.heading - yaw))
        if on:
            assert error < 2.0
        else:
            assert error > 6.0
