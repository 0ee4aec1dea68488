"""Follow-corridor on the testbed (seed 7.5.4): the seed's four behaviors alone, no map."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scenes import WORLDS

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.behaviors import FollowCorridor
from hivemind.perception import CameraGeometry, DepthSensor
from hivemind.worldfile import load_world


def follow(world_file: Path, start: tuple[float, float, float], size: tuple[int, int],
           seconds: float = 60.0) -> tuple[list[tuple[float, float]], int, set[str]]:
    """Run follow-corridor alone; returns the true path, bumper cycles and who won."""
    spec = dataclasses.replace(load_world(world_file), objects=[])
    with World(spec, 1, camera=CameraConfig(width=size[0], height=size[1])) as world:
        world.teleport(1, start[0], start[1], math.radians(start[2]))
        world.step()
        geometry = CameraGeometry(*size)
        sensor, behavior = DepthSensor(geometry), FollowCorridor(geometry)
        body = world.robot(1)
        path, bumps, winners = [], 0, set()
        still = 0
        for _ in range(int(seconds * 10)):
            depth = sensor.measure(world.render_camera(1))
            b = behavior.step(depth, tuple(world.sonar(1)))
            winners.add(behavior.arbiter.winner or "")
            body.set_velocity_targets(b.motor.translation, b.motor.rotation)
            world.step_for(0.1)
            bumps += int(world.bumpers(1).any())
            x, y, _ = body.pose()
            path.append((x, y))
            still = still + 1 if abs(body.velocity()[0]) < 0.01 else 0
            if still >= 10:
                break
        return path, bumps, winners


@pytest.mark.parametrize("size", [(160, 120), (80, 60)], ids=["160x120", "80x60"])
def test_a_robot_follows_the_north_corridor_end_to_end_without_touching_a_wall(
        size: tuple[int, int]) -> None:
    # From lynn, 0.25 m off the centre line and 8 degrees off its heading, past brian's
    # alcove, pinku's junction and ming's alcove, to reader's dead end 18 m away.
    path, bumps, winners = follow(WORLDS / "nu-3west.toml", (0.6, 0.25, 8.0), size)
    assert bumps == 0
    x_end, y_end = path[-1]
    assert 17.5 < x_end < 18.5  # stopped short of the end wall (its face is at 18.85)
    assert max(abs(y) for _, y in path[len(path) // 4:]) < 0.45  # stays in the corridor
    assert {"follow-left-wall", "freespace-follower"} <= winners


def test_a_robot_follows_an_office_corridor_through_two_crossings() -> None:
    path, bumps, _ = follow(WORLDS / "office-3x4.toml", (0.5, 5.0, -5.0), (160, 120))
    assert bumps == 0
    x_end, y_end = path[-1]
    assert 14.5 < x_end < 16.0 and abs(y_end - 5.0) < 0.5


def test_a_robot_passes_a_ball_on_the_centre_line() -> None:
    """The green ball of nu-3west sits on the ming-reader centre line: pass-obstacle takes
    the robot round it (an addition to the seed's four; without it the robot stops there)."""
    from scenes import nearest_landmark, pilot_in

    path = WORLDS / "nu-3west.toml"
    with World(load_world(path), 1) as world:
        (green,) = [o.spec for o in world.objects if o.spec.colour == "green"]
        pilot, robot = pilot_in(world, path, "ming", 0.0, (160, 120))
        pilot.goto("reader")  # type: ignore[attr-defined]
        closest = math.inf
        winners = set()
        for _ in range(300):
            robot.cycle()  # type: ignore[attr-defined]
            x, y, _ = world.robot(1).pose()
            closest = min(closest, math.dist((x, y), (green.x, green.y)))
            winners.add(pilot.follow.arbiter.winner)  # type: ignore[attr-defined]
            if pilot.arrived:  # type: ignore[attr-defined]
                break
        assert pilot.arrived  # type: ignore[attr-defined]
        assert robot.log.bumps == 0  # type: ignore[attr-defined]
        assert closest > 0.184 + green.radius + 0.05  # never touched it
        assert "pass-obstacle" in winners
        truth, off = nearest_landmark(world, pilot)
        assert pilot.map.names[truth] == "reader" and off < 0.4  # type: ignore[attr-defined]


def test_the_front_sonar_drives_where_the_camera_sees_no_floor() -> None:
    """A frame with no floor in it (a dim stretch's dark floor, at seed) reads the bottom
    row in every column. With the front sonar hearing nothing ahead, vision is unsure and
    the robot goes by the sonar at ``pass_speed``; with the sonar hearing something near
    it stops for it; with the rule off it creeps at 0.1 m/s on the camera's word."""
    geometry = CameraGeometry(160, 120)
    depth = DepthSensor(geometry).measure(np.full((120, 160, 3), 40, np.uint8))
    assert depth.blocked.all() and depth.centre < 1.0
    follow = FollowCorridor(geometry)
    nothing = (math.nan,) * 16
    near = tuple(0.5 if k == 11 else math.nan for k in range(16))
    assert follow.translation(depth, nothing) == pytest.approx(follow.config.pass_speed)
    assert follow.translation(depth, near) == 0.0
    off = FollowCorridor(geometry, dataclasses.replace(follow.config, sonar_when_unsure=False))
    assert off.translation(depth, nothing) < 0.15
