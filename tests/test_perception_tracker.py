"""The colour pool and the adaptive tracker pool on frames the testbed renders (seed 7.1-7.2)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from scenes import BALLS, look_at

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import (
    DEFAULT_COLOURS,
    CameraGeometry,
    TrackerConfig,
    TrackerPool,
    colour_pool,
    nuv,
)
from hivemind.roles import Role, roleset
from hivemind.worldfile import parse_world

SIZES = [(160, 120), (80, 60)]


@pytest.fixture(scope="module", params=SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def scene(request: pytest.FixtureRequest) -> Iterator[tuple[World, CameraGeometry]]:
    w, h = request.param
    with World(parse_world(BALLS), 1, camera=CameraConfig(width=w, height=h)) as world:
        yield world, CameraGeometry(w, h)


def ball(world: World, colour: str) -> tuple[float, float]:
    (obj,) = [o.spec for o in world.objects if o.spec.colour == colour]
    return (obj.x, obj.y)


def pool_for(geometry: CameraGeometry, colour: str, r: Role = Role.OBJECT) -> TrackerPool:
    colours = colour_pool()
    (model,) = [m for m in colours.items if m.name == colour]
    colours.bind_item(model, roleset(r))
    trackers = TrackerPool(geometry, colours)
    trackers.track(r)
    return trackers


def settle(trackers: TrackerPool, image: np.ndarray, cycles: int = 3) -> None:
    for _ in range(cycles):  # bootstrap on the whole image, then lock on
        trackers.update(image)


@pytest.mark.parametrize(("distance", "bearing"), [(1.5, 0.0), (2.0, 12.0), (2.5, -15.0),
                                                   (3.0, 5.0), (1.2, -20.0)])
def test_a_ball_is_seen_where_the_camera_model_puts_it(
        scene: tuple[World, CameraGeometry], distance: float, bearing: float) -> None:
    world, g = scene
    look_at(world, ball(world, "red"), distance, bearing)
    trackers = pool_for(g, "red")
    settle(trackers, world.render_camera(1))
    assert trackers.see_object() & Role.OBJECT.bit
    row, col = g.project(distance * math.cos(math.radians(bearing)),
                         distance * math.sin(math.radians(bearing)), 0.1) or (0.0, 0.0)
    tol = 1.5 * g.width / 160
    assert abs(trackers.x_coords()[Role.OBJECT] - col) <= tol + 0.5  # coords are integers
    assert abs(trackers.y_coords()[Role.OBJECT] - row) <= tol + 0.5
    assert not trackers.near_object() & Role.OBJECT.bit  # all farther than 1 m
    # Other roles are not bound: nothing seen, coordinates -1.
    assert trackers.see_object() == Role.OBJECT.bit
    assert trackers.x_coords()[Role.TARGET] == -1


@pytest.mark.parametrize(("distance", "bearing", "near"), [
    (0.85, 0.0, True), (0.95, 3.0, True), (1.15, 0.0, False), (1.6, 0.0, False),
    (0.9, 14.0, False),  # close but not centred
])
def test_near_object_turns_true_at_the_near_distance_when_centred(
        scene: tuple[World, CameraGeometry], distance: float, bearing: float,
        near: bool) -> None:
    world, g = scene
    assert TrackerConfig().near_distance == 1.0
    look_at(world, ball(world, "red"), distance, bearing)
    trackers = pool_for(g, "red")
    settle(trackers, world.render_camera(1))
    assert trackers.see_object() & Role.OBJECT.bit
    assert bool(trackers.near_object() & Role.OBJECT.bit) == near


@pytest.mark.parametrize("colour", ["red", "green", "blue"])
def test_each_calibrated_colour_is_acquired_and_stays_within_its_model(
        scene: tuple[World, CameraGeometry], colour: str) -> None:
    world, g = scene
    look_at(world, ball(world, colour), 2.0, 6.0)
    trackers = pool_for(g, colour)
    settle(trackers, world.render_camera(1))
    tracker = trackers.pool.lookup(Role.OBJECT)
    assert tracker is not None and tracker.cluster is not None and tracker.model is not None
    mean_nu, mean_nv = tracker.cluster.mean[2:]
    assert tracker.model.nu.min_mean <= mean_nu <= tracker.model.nu.max_mean
    assert tracker.model.nv.min_mean <= mean_nv <= tracker.model.nv.max_mean
    # The other colours' trackers do not take this ball for theirs.
    for other in {"red", "green", "blue"} - {colour}:
        wrong = pool_for(g, other)
        settle(wrong, world.render_camera(1))
        assert not wrong.see_object()


def test_the_cluster_follows_the_ball_and_reacquires_it(
        scene: tuple[World, CameraGeometry]) -> None:
    world, g = scene
    trackers = pool_for(g, "green")
    target = ball(world, "green")
    xs = []
    for bearing in (-10.0, -6.0, -2.0, 2.0, 6.0, 10.0):  # the ball sweeps right to left
        look_at(world, target, 2.0, bearing)
        trackers.update(world.render_camera(1))
        xs.append(trackers.x_coords()[Role.OBJECT])
    assert all(b < a for a, b in zip(xs, xs[1:], strict=False))
    world.teleport(1, target[0] - 2.0, target[1], math.pi)  # facing away
    world.step()
    trackers.update(world.render_camera(1))
    assert not trackers.see_object()
    look_at(world, target, 2.0, 0.0)
    settle(trackers, world.render_camera(1), cycles=2)
    assert trackers.see_object() & Role.OBJECT.bit


def test_trackers_are_allocated_to_roles_from_the_pool(
        scene: tuple[World, CameraGeometry]) -> None:
    _, g = scene
    colours = colour_pool()
    red, green = colours.items[0], colours.items[1]
    colours.bind_item(red, roleset(Role.OBJECT))
    colours.bind_item(green, roleset(Role.TARGET))
    trackers = TrackerPool(g, colours, count=2)
    a = trackers.track(Role.OBJECT)
    b = trackers.track(Role.TARGET)
    assert a is not b and a.model == red and b.model == green
    assert trackers.track(Role.OBJECT) is a  # already tracking: same tracker
    assert trackers.tracking(Role.OBJECT) and trackers.tracking(Role.TARGET)
    trackers.untrack(Role.OBJECT)
    assert not trackers.tracking(Role.OBJECT) and a.model is None
    with pytest.raises(KeyError):
        trackers.track(Role.AGENT)  # no colour bound to agent


def test_nuv_of_the_rendered_balls_is_independent_of_shading() -> None:
    # A ball's pixels vary in intensity with the light; their NU, NV barely move.
    for model, rgb in zip(DEFAULT_COLOURS, [(0.85, 0.08, 0.08), (0.10, 0.75, 0.15),
                                             (0.10, 0.20, 0.85)], strict=True):
        shades = np.array([[255 * k * c for c in rgb] for k in (0.5, 0.7, 0.9)])
        y, nu, nv = nuv(shades)
        assert np.ptp(y) > 20
        assert np.ptp(nu) < 1e-6 and np.ptp(nv) < 1e-6
        assert model.nu.min_mean <= nu[0] <= model.nu.max_mean
        assert model.nv.min_mean <= nv[0] <= model.nv.max_mean
