"""Landmark feature detectors on the testbed (seed 7.3.1): at each landmark of nu-3west the
delayed detectors give the map's walls; corridor? and landmark? along a real drive."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest
from scenes import WORLDS

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import (
    CameraGeometry,
    DepthSensor,
    DistanceDelay,
    FeatureConfig,
    LandmarkSignals,
    WallDetectors,
)
from hivemind.places import TopoMap
from hivemind.worldfile import load_world

NU = WORLDS / "nu-3west.toml"


@pytest.fixture(scope="module", params=[(160, 120), (80, 60)], ids=["160x120", "80x60"])
def nu_world(request: pytest.FixtureRequest) -> Iterator[tuple[World, CameraGeometry]]:
    w, h = request.param
    spec = dataclasses.replace(load_world(NU), objects=[])
    with World(spec, 1, camera=CameraConfig(width=w, height=h)) as world:
        yield world, CameraGeometry(w, h)


def test_at_each_landmark_the_detectors_give_the_maps_walls(
        nu_world: tuple[World, CameraGeometry]) -> None:
    """Every landmark, from every corridor into it: what the delayed detectors report at the
    centre is what the camera saw one delay earlier, plus the front sonars there."""
    world, g = nu_world
    tmap = TopoMap.from_file(NU)
    sensor, detectors = DepthSensor(g), WallDetectors(g)
    delay = FeatureConfig().delay
    wrong = []
    arrivals = 0
    for j in range(len(tmap)):
        for i in tmap.neighbours(j):
            heading = tmap.heading(i, j)
            u = (tmap.xy[j] - tmap.xy[i]) / tmap.distance(i, j)
            before = tmap.xy[j] - delay * u
            world.teleport(1, before[0], before[1], math.radians(heading))
            world.step()
            seen = detectors.measure(sensor.measure(world.render_camera(1)), 0.9)
            world.teleport(1, tmap.xy[j][0], tmap.xy[j][1], math.radians(heading))
            world.step()
            sonar_ahead = detectors._sonar_ahead(world.sonar(1))  # noqa: SLF001
            got = (bool(seen.ahead) or sonar_ahead, seen.left is not False,
                   seen.right is not False)
            arrivals += 1
            expected = tmap.expected_walls(j, heading).as_tuple()
            if got != expected:
                wrong.append((tmap.names[i], tmap.names[j], heading, expected, got))
    assert arrivals == 2 * len(tmap.corridors)
    assert wrong == []


def test_the_map_says_which_arrivals_look_like_a_corridor() -> None:
    tmap = TopoMap.from_file(NU)
    invisible = [(tmap.names[i], tmap.names[j]) for j in range(len(tmap))
                 for i in tmap.neighbours(j) if not tmap.visible(j, tmap.heading(i, j))]
    # The lounge sits on a straight diagonal with no alcove: from either side it looks like
    # more corridor. Every other arrival is recognisable.
    assert sorted(invisible) == [("aaron", "lounge"), ("pinku", "lounge")]


def test_distance_delay_releases_values_after_the_distance_travelled() -> None:
    d = DistanceDelay[str | None](2.0, None)
    assert d.update(0.0, "a") is None
    assert d.update(1.0, "b") is None
    assert d.update(2.0, "c") == "a"
    assert d.update(2.0, "d") == "a"  # standing still: nothing more released
    assert d.update(3.5, "e") == "b"
    d.reset()
    assert d.update(10.0, "f") is None


def drive_north_corridor(world: World, g: CameraGeometry) -> list[tuple[float, bool, bool]]:
    """Drive lynn -> reader down the centre line (steering on ground truth); returns
    (x, corridor?, landmark?) per 10 Hz cycle."""
    signals = LandmarkSignals(g)
    sensor = DepthSensor(g)
    world.teleport(1, 0.0, 0.0, 0.0)
    world.step()
    body = world.robot(1)
    odometer, last = 0.0, body.odometry()[0]
    out = []
    while body.pose()[0] < 17.5:
        x, y, yaw = body.pose()
        body.set_velocity_targets(0.6, -2.0 * yaw - 2.0 * y)
        world.step_for(0.1)
        d = body.odometry()[0]
        odometer, last = odometer + abs(d - last), d
        f = signals.update(world.time, odometer, sensor.measure(world.render_camera(1)), 0.9,
                           body.pose()[2], tuple(world.sonar(1)))
        out.append((body.pose()[0], f.corridor, f.landmark))
    return out


def test_landmark_is_true_at_the_landmarks_and_false_between_them(
        nu_world: tuple[World, CameraGeometry]) -> None:
    world, g = nu_world
    trace = drive_north_corridor(world, g)
    xs = np.array([t[0] for t in trace])
    corridor = np.array([t[1] for t in trace])
    landmark = np.array([t[2] for t in trace])
    for centre in (5.0, 10.0, 14.0):  # brian (an alcove), pinku (a junction), ming (an alcove)
        near = np.abs(xs - centre) < 0.12
        assert near.any() and landmark[near].all(), centre
    for lo, hi in ((2.6, 4.2), (6.4, 7.6), (11.8, 13.2), (15.4, 17.0)):  # corridor stretches
        between = (xs > lo) & (xs < hi)
        assert between.any() and corridor[between].all() and not landmark[between].any()
