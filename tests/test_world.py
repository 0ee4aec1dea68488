"""The physical world: driving, walls, sonar, camera, bumpers."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hil.world import magellan
from hil.world.magellan import OdometryNoise
from hil.world.pybullet_world import World
from hil.world.sensors import SONAR_BEARINGS, CameraConfig, SonarConfig
from hivemind.worldfile import parse_world

CORRIDOR = """
[world]
name = "corridor"
corridor_width = 1.8

[[landmark]]
name = "east"
x = 0.0
y = 0.0

[[landmark]]
name = "west"
x = 10.0
y = 0.0

[[corridor]]
from = "east"
to = "west"

[[robot]]
id = 1
at = "east"
offset = [1.0, 0.0]
"""


def corridor_world(extra: str = "", **kwargs: object) -> World:
    spec = parse_world(textwrap.dedent(CORRIDOR) + textwrap.dedent(extra), "corridor.toml")
    return World(spec, **kwargs)  # type: ignore[arg-type]


def turn_to(world: World, robot_id: int, yaw: float) -> None:
    """Turn in place until the robot faces ``yaw`` (a closed loop on ground truth)."""
    robot = world.robot(robot_id)
    for _ in range(world.control_hz * 10):  # hang guard: 10 s of sim time
        error = math.remainder(yaw - robot.pose()[2], 2 * math.pi)
        if abs(error) < 0.01 and abs(robot.velocity()[1]) < 0.05:
            break
        robot.set_velocity_targets(0.0, max(-1.5, min(1.5, 3.0 * error)))
        world.step()
    robot.stop()
    world.step()
    assert abs(math.remainder(yaw - robot.pose()[2], 2 * math.pi)) < 0.03


@pytest.fixture
def world() -> Iterator[World]:
    w = corridor_world(sonar=SonarConfig(noise_sigma=0.01))
    yield w
    w.close()


def test_physics_rate_must_be_a_multiple_of_the_control_rate() -> None:
    with pytest.raises(ValueError, match="integer multiple"):
        corridor_world(physics_hz=240, control_hz=70)


def test_drive_one_metre_per_second_for_two_seconds(world: World) -> None:
    robot = world.robot(1)
    x0, y0, _ = robot.pose()
    robot.set_velocity_targets(1.0, 0.0)
    world.step_for(2.0)
    x1, y1, yaw = robot.pose()
    # 2 m less what the 0.5 s ramp at the motors' 2 m/s^2 loses (v^2 / 2a = 0.25 m)
    expected = 2.0 - 1.0 ** 2 / (2 * magellan.MAX_ACCEL)
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(expected, abs=0.03)
    assert abs(y1 - y0) < 0.01 and abs(yaw) < 0.01
    distance, rotation = robot.odometry()
    assert distance == pytest.approx(expected, abs=0.05)  # noise: 0.01 m per sqrt(m)
    assert abs(rotation) < 0.05
    # at speed, 2 s at 1 m/s is 2 m
    world.step_for(2.0)
    x2, y2, _ = robot.pose()
    assert math.hypot(x2 - x1, y2 - y1) == pytest.approx(2.0, abs=0.02)


def test_turning_in_place(world: World) -> None:
    robot = world.robot(1)
    robot.set_velocity_targets(0.0, 1.0)
    world.step_for(1.0)
    _, _, yaw = robot.pose()
    expected = 1.0 - 1.0 ** 2 / (2 * magellan.MAX_ROT_ACCEL)
    assert yaw == pytest.approx(expected, abs=0.02)
    assert robot.odometry()[1] == pytest.approx(expected, abs=0.05)


def test_odometry_noise_is_seeded() -> None:
    """The same seed gives the same odometry; another seed other noise (were the seed ignored,
    every run would match and the first assertion alone would still pass)."""
    runs = []
    for seed in (7, 7, 8):
        with corridor_world(seed=seed) as w:
            w.robot(1).set_velocity_targets(0.8, 0.3)
            w.step_for(1.5)
            runs.append(w.robot(1).odometry())
    assert runs[0] == runs[1]
    assert runs[2] != runs[0]


def test_cannot_pass_through_a_wall(world: World) -> None:
    robot = world.robot(1)
    turn_to(world, 1, math.pi / 2)  # face south, the corridor's wall
    robot.set_velocity_targets(magellan.TOP_SPEED, 0.0)
    world.step_for(3.0)
    _, y, _ = robot.pose()
    wall_face = 0.9 - world.spec.wall_thickness / 2
    assert y <= wall_face - magellan.RADIUS + 0.02
    assert y > 0.4  # it did drive up to the wall
    assert abs(robot.velocity()[0]) < 0.05  # and the wall stopped it


@pytest.mark.parametrize("name", ["nu-3west.toml", "office-3x4.toml"])
def test_every_wall_is_solid(name: str) -> None:
    """A ray across the middle of every wall segment hits it (collision shapes are built for
    all walls, however many)."""
    import pybullet as pb

    from hivemind.worldfile import load_world

    worlds = Path(__file__).resolve().parent.parent / "worlds"
    with World(load_world(worlds / name), 0) as w:
        assert len(w.walls) > 16
        for wall in w.walls:
            (cx, cy), yaw = wall.centre, wall.yaw
            nx, ny = -math.sin(yaw), math.cos(yaw)
            hit = pb.rayTest([cx + nx * 0.5, cy + ny * 0.5, 0.5],
                             [cx - nx * 0.5, cy - ny * 0.5, 0.5], physicsClientId=w.client)[0]
            assert hit[0] in w.wall_collision_ids, f"{wall} has no collision shape"


def test_driving_into_a_wall_presses_the_front_bumpers() -> None:
    with corridor_world() as w:
        robot = w.robot(1)
        assert not w.bumpers(1).any()
        robot.set_velocity_targets(-1.0, 0.0)  # reverse east into the dead end's cap
        w.step_for(2.0)
        back = set(np.flatnonzero(w.bumpers(1)))
        robot.set_velocity_targets(1.0, 0.0)
        w.step_for(0.5)
        turn_to(w, 1, math.pi / 2)  # face south
        robot.set_velocity_targets(1.0, 0.0)  # and drive into the side wall
        w.step_for(2.0)
        front = set(np.flatnonzero(w.bumpers(1)))
    # panel k points at 247.5 - 22.5 k deg: 11 is straight ahead, 3 straight behind
    assert back and back <= {2, 3, 4}
    assert front and front <= {10, 11, 12}


def test_sonar_reads_a_wall_at_a_known_distance(world: World) -> None:
    ranges = world.sonar(1)
    # index 15 looks right (-90 deg): from y=0 the north wall's face is 0.85 m away;
    # the transducer sits 0.2 m out on the ring.
    expected_side = 0.9 - world.spec.wall_thickness / 2 - 0.2
    assert ranges[15] == pytest.approx(expected_side, abs=0.04)
    # index 3 looks straight back at the dead end's cap, 1.0 + 0.9 - 0.05 m behind the centre
    expected_back = 1.0 + 0.9 - world.spec.wall_thickness / 2 - 0.2
    assert ranges[3] == pytest.approx(expected_back, abs=0.04)
    # straight ahead the corridor runs 9 m more: beyond range, no echo
    assert math.isnan(ranges[11])


def test_sonar_noise_is_within_its_sigma() -> None:
    with corridor_world(sonar=SonarConfig(noise_sigma=0.01), seed=3) as w:
        readings = np.array([w.sonar(1, [15])[0] for _ in range(200)])
    assert abs(readings.std() - 0.01) < 0.003


def test_sonar_geometry_matches_the_spec() -> None:
    assert math.degrees(SONAR_BEARINGS[11]) == pytest.approx(0.0)
    assert math.degrees(SONAR_BEARINGS[15]) == pytest.approx(-90.0)
    assert math.degrees(SONAR_BEARINGS[0]) == pytest.approx(247.5)


BALL_LEFT = """
[[object]]
colour = "green"
at = [4.0, 0.5]
"""


def green_pixels(frame: np.ndarray) -> np.ndarray:
    r, g, b = (frame[:, :, i].astype(int) for i in range(3))
    return np.argwhere((g > 100) & (g > r + 50) & (g > b + 50))


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_green_ball_ahead_shows_on_the_expected_side(side: str) -> None:
    y = 0.5 if side == "left" else -0.5  # +y is the robot's left when it faces +x (west)
    with corridor_world(BALL_LEFT.replace("0.5]", f"{y}]"),
                        camera=CameraConfig(width=160, height=120)) as w:
        frame = w.render_camera(1)
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    pixels = green_pixels(frame)
    assert len(pixels) > 20
    centre_col = pixels[:, 1].mean()
    if side == "left":
        assert centre_col < 70
    else:
        assert centre_col > 90


def test_extra_robots_are_placed_in_free_space() -> None:
    with corridor_world(robots=5) as w:
        poses = [r.pose() for r in w.robots]
        assert [r.robot_id for r in w.robots] == [1, 2, 3, 4, 5]
        for i, a in enumerate(poses):
            for b in poses[i + 1:]:
                assert math.dist(a[:2], b[:2]) >= 2 * magellan.RADIUS


def test_battery_drains_slowly(world: World) -> None:
    v0 = world.robot(1).battery_voltage()
    world.robot(1).set_velocity_targets(1.0, 0.0)
    world.step_for(2.0)
    v1 = world.robot(1).battery_voltage()
    assert 0 < v0 - v1 < 0.01


def test_no_noise_model_gives_exact_odometry() -> None:
    with corridor_world(odometry=OdometryNoise.none()) as w:
        robot = w.robot(1)
        x0 = robot.pose()[0]
        robot.set_velocity_targets(0.7, 0.0)
        w.step_for(1.5)
        assert robot.odometry()[0] == pytest.approx(robot.pose()[0] - x0, abs=1e-6)


def test_reported_velocity_is_as_steady_as_a_motor_controllers() -> None:
    """The encoders' velocity at a 0.3 m/s cruise: right on average and steady (counts over
    magellan.VELOCITY_WINDOW_S), not one 4 ms step's count noise over 4 ms (sd 0.08 m/s)."""
    with corridor_world(seed=3) as w:
        robot = w.robot(1)
        robot.set_velocity_targets(0.3, 0.0)
        w.step_for(1.0)  # up to speed
        seen = []
        for _ in range(w.control_hz * 3):
            w.step()
            seen.append(robot.measured_velocity()[0])
    assert float(np.mean(seen)) == pytest.approx(0.3, abs=0.01)
    assert float(np.std(seen)) < 0.03
