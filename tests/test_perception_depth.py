"""Polly-style depth on testbed frames: floor labelling, the depth profile against ray-cast
ground truth, wall fits and the vanishing point (seed 7.5.4)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pybullet as pb
import pytest
from scenes import WORLDS, true_ranges

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import CameraGeometry, DepthSensor
from hivemind.worldfile import load_world

SIZES = [(160, 120), (80, 60)]
# (x, y, heading deg): mid-corridor, off-centre and turned, at a junction, before a dead end,
# in the diagonal corridor, looking into a T.
POSES = [(2.0, 0.0, 0.0), (2.0, 0.3, 6.0), (10.0, 0.0, 90.0), (16.0, 0.0, 0.0),
         (7.0, 3.0, 135.0), (10.0, 4.2, 90.0), (12.0, 6.0, 180.0)]


@pytest.fixture(scope="module", params=SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def scene(request: pytest.FixtureRequest) -> Iterator[tuple[World, DepthSensor]]:
    w, h = request.param
    spec = dataclasses.replace(load_world(WORLDS / "nu-3west.toml"), objects=[])  # no balls
    with World(spec, 1, camera=CameraConfig(width=w, height=h)) as world:
        yield world, DepthSensor(CameraGeometry(w, h))


def place(world: World, x: float, y: float, heading: float) -> None:
    world.teleport(1, x, y, math.radians(heading))
    world.step()


@pytest.mark.parametrize("pose", POSES)
def test_depth_profile_matches_ray_cast_wall_distances(
        scene: tuple[World, DepthSensor], pose: tuple[float, float, float]) -> None:
    world, sensor = scene
    place(world, *pose)
    depth = sensor.measure(world.render_camera(1))
    ok = np.isfinite(depth.x) & ~depth.blocked
    assert ok.sum() > 0.8 * len(ok)
    bearings = np.arctan2(depth.y[ok], depth.x[ok])
    truth = true_ranges(world, bearings)
    measured = depth.range[ok]
    rel = np.abs(measured - truth) / truth
    # A row is a few percent of range at 3 m (twice that at 80x60); columns at a depth
    # discontinuity (a corner's edge) may see either side.
    coarse = 160 / sensor.geometry.width
    assert np.median(rel) < 0.03 * coarse
    assert np.mean(rel < 0.08 * coarse) > 0.85


def test_floor_labelling_agrees_with_the_renderer(scene: tuple[World, DepthSensor]) -> None:
    world, sensor = scene
    cam = world.camera
    for pose in POSES[:4]:
        place(world, *pose)
        eye, target = world.camera_pose(1)
        view = pb.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=world.client)
        proj = pb.computeProjectionMatrixFOV(cam.vfov_deg, cam.width / cam.height, cam.near,
                                             cam.far)
        _, _, rgba, _, seg = pb.getCameraImage(cam.width, cam.height, view, proj, shadow=0,
                                               renderer=pb.ER_TINY_RENDERER,
                                               physicsClientId=world.client)
        image = np.asarray(rgba, np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3]
        is_floor = (np.asarray(seg).reshape(cam.height, cam.width) & 0xFFFFFF) == world.floor_id
        labelled = sensor.floor_mask(image)
        assert np.mean(labelled == is_floor) > 0.999


@pytest.mark.parametrize("yaw_deg", [-6.0, -3.0, 0.0, 3.0, 6.0])
def test_both_walls_and_the_vanishing_point_give_the_heading_in_a_corridor(
        scene: tuple[World, DepthSensor], yaw_deg: float) -> None:
    world, sensor = scene
    place(world, 4.8, 6.1, yaw_deg)  # between aaron and donna, slightly off-centre
    depth = sensor.measure(world.render_camera(1))
    assert depth.left_wall.wall and depth.right_wall.wall
    offset = depth.heading_offset(sensor.geometry)
    assert offset is not None
    assert abs(math.degrees(offset) - yaw_deg) < 1.0
    assert depth.centre > 2.5  # the centre sees down the corridor
    if yaw_deg == 0.0:  # near the middle of a 1.8 m corridor, left and right look alike
        assert abs(depth.left - depth.right) < 0.5


def test_a_wall_across_is_not_a_side_wall(scene: tuple[World, DepthSensor]) -> None:
    world, sensor = scene
    place(world, 17.0, 0.0, 0.0)  # 1.9 m from reader's end wall, facing it
    depth = sensor.measure(world.render_camera(1))
    assert not depth.left_wall.wall and not depth.right_wall.wall
    assert 1.6 < depth.centre < 2.1  # the end wall's face is 1.85 m away


def test_the_depth_map_does_not_hang(scene: tuple[World, DepthSensor]) -> None:
    import time

    world, sensor = scene
    place(world, *POSES[0])
    image = world.render_camera(1)
    sensor.measure(image)
    t0 = time.perf_counter()
    for _ in range(20):
        sensor.measure(image)
    # A hang guard, not the figure: `hil bench perception` measures the cycle (a few ms).
    assert (time.perf_counter() - t0) / 20 < 0.05


def test_a_noisy_colour_sample_is_no_obstacle_and_an_obstacle_stays_where_it_is() -> None:
    """At seed realism one noisy colour sample (2 x 2 pixels: the framegrabber keeps one a
    block) off the floor's colour in a few centre columns a metre ahead read as the floor's
    end there, and follow-corridor crept down a clear corridor at 0.1 m/s. A run of three
    non-floor rows outlasts a sample; a real obstacle's lowest row does not move."""
    from hivemind.perception import DEFAULT_FLOOR, DepthConfig
    from hivemind.perception._calibrate import rgb_of

    g = CameraGeometry(160, 120)
    img = np.empty((120, 160, 3), np.float64)
    img[:50], img[50:] = (150.0, 150.0, 150.0), rgb_of(DEFAULT_FLOOR.y, DEFAULT_FLOOR.nu,
                                                        DEFAULT_FLOOR.nv)
    for c in range(56, 104, 6):  # a sample off-colour in every sixth centre column
        img[110:112, c:c + 2] = (150.0, 150.0, 150.0)
    img[90:100, 20:30] = (40.0, 120.0, 40.0)  # a box on the floor, left of the path
    frame = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    now = DepthSensor(g).measure(frame)
    pairs = DepthSensor(g, config=DepthConfig(solid_rows=2)).measure(frame)
    assert pairs.centre < 1.2 < 3.0 < now.centre  # the phantom, and the wall's distance
    assert now.rows[25] == pairs.rows[25] == 99  # the box's lowest row, either way


def test_a_noisy_dark_carpet_is_floor_and_grey_trousers_on_it_are_not() -> None:
    """A dark carpet (Y 82) under a noisy camera (seed realism: chroma s.d. about 3 against
    the floor's tolerance of 8) is riddled with non-floor pixels, and a clear corridor read
    about a metre (the robot crept all task). With the chroma averaged over the window the
    frame's own noise asks for, it reads the far wall; a grey box of the floor's brightness
    (a passer-by's trousers) is still no floor, and a clean frame is labelled as before."""
    from hivemind.perception import DEFAULT_FLOOR, DepthConfig
    from hivemind.perception._calibrate import rgb_of

    g = CameraGeometry(160, 120)
    rng = np.random.default_rng(7415)
    img = np.empty((120, 160, 3), np.float64)
    img[:50], img[50:] = (150.0, 150.0, 150.0), rgb_of(DEFAULT_FLOOR.y, DEFAULT_FLOOR.nu,
                                                        DEFAULT_FLOOR.nv)
    img[88:100, 14:30] = (82.0, 82.0, 82.0)  # grey trousers, left of the path
    clean = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    # The camera's colour noise spans rows (a colour sample is coarser than a pixel):
    # independent column to column, three rows tall.
    noise = rng.normal(0.0, 3.0, (40, 160, 3)).repeat(3, axis=0)
    noisy = np.clip(img + 0.5 + noise, 0, 255).astype(np.uint8)
    adaptive, fixed = DepthSensor(g), DepthSensor(g, config=DepthConfig(floor_noise=False))
    assert fixed.measure(noisy).centre < 2.0  # phantoms in the first metres
    now = adaptive.measure(noisy)
    assert now.centre > 3.0 and now.rows[22] >= 97  # the far wall; the trousers stand
    assert (adaptive.floor_mask(clean) == fixed.floor_mask(clean)).all()


def test_a_dim_stretch_of_corridor_is_still_floor(scene: tuple[World, DepthSensor]) -> None:
    """A dim stretch (a third of the usual light, through the camera's 1/2.2 gamma) takes the
    floor's Y out of the model's window: with the Y measured in the frame the depth map is
    the bright corridor's; with the model's Y fixed (``floor_light`` off) the floor ahead is
    "not floor" and the map reads the bottom row (the robot crept at 0.1 m/s at seed)."""
    world, sensor = scene
    place(world, *POSES[0])
    image = world.render_camera(1)
    bright = sensor.measure(image)
    dim = np.clip(image.astype(np.float64) * (1 / 3) ** (1 / 2.2), 0, 255).astype(np.uint8)
    fixed = DepthSensor(sensor.geometry, sensor.floor,
                        dataclasses.replace(sensor.config, floor_light=False))
    assert fixed.measure(image).centre == pytest.approx(bright.centre)  # same when lit as usual
    assert fixed.measure(dim).centre < 1.0  # the bottom row: blocked
    measured = sensor.measure(dim)
    assert measured.centre == pytest.approx(bright.centre, rel=0.1)
    assert np.mean(measured.blocked) < 0.05


def test_a_noisy_camera_still_sees_the_floor(scene: tuple[World, DepthSensor]) -> None:
    """Sensor noise and JPEG blocks scatter pixels out of the floor's chroma box; pairs of
    them stacked in a column read as the floor's end right ahead. Labelled on chroma averaged
    over a window sized from the measured noise the corridor is free again; without the
    window (``floor_noise`` off) the centre reads about a metre. Both ask a pair of rows to
    end the floor (``solid_rows`` 2), so the window is tested alone: a run of three also
    outlasts much of this pixel-by-pixel noise."""
    world, base = scene
    place(world, *POSES[0])
    image = world.render_camera(1)
    bright = base.measure(image)
    noise = np.random.default_rng(7).normal(0.0, 5.0, image.shape)
    noisy = np.clip(image + noise, 0, 255).astype(np.uint8)
    sensor = DepthSensor(base.geometry, base.floor,
                         dataclasses.replace(base.config, solid_rows=2))
    plain = DepthSensor(base.geometry, base.floor,
                        dataclasses.replace(base.config, solid_rows=2, floor_noise=False))
    nu, nv, _ = sensor.tables.convert(image)
    assert sensor.smoothed(nu, nv)[0] == 1  # ideal: no window
    assert plain.measure(noisy).centre < 0.6 * bright.centre
    assert sensor.measure(noisy).centre == pytest.approx(bright.centre, rel=0.15)


def _carpet(rng: np.random.Generator, sd: float, block: int, nv_shift: float = 0.0
            ) -> np.ndarray:
    """A pale wall over the default carpet (its NV moved by ``nv_shift``), grey trousers of
    the carpet's brightness left of the path, and noise of ``sd`` levels per channel drawn
    per ``block`` x ``block`` pixels (a camera's colour is coarser than its pixels)."""
    from hivemind.perception import DEFAULT_FLOOR as F
    from hivemind.perception._calibrate import rgb_of

    img = np.empty((120, 160, 3), np.float64)
    img[:50], img[50:] = (150.0, 150.0, 150.0), rgb_of(F.y, F.nu, F.nv + nv_shift)
    img[88:100, 14:30] = (82.0, 82.0, 82.0)
    rows, cols = -(-70 // block), -(-160 // block)
    noise = rng.normal(0.0, sd, (rows, cols, 3)).repeat(block, 0).repeat(block, 1)
    img[50:] += noise[:70, :160]
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("seed", range(3))
def test_the_chroma_window_is_as_wide_as_the_noise_measured_through_it(seed: int) -> None:
    """Noise that is the same over blocks of pixels (4 x 4 here; the JPEG's blocks, a colour
    sample's 2 x 2) is not divided by k in a window of side k. A window sized so from the
    raw spread (3 px here) left the floor riddled with holes and the centre read about a
    metre (the town crier drove 0.35 m/s down clear corridors at seed); the window widened
    until the averaged chroma's own spread is inside the tolerance reads the far wall, and
    the trousers stand."""
    from hivemind.perception import DepthConfig

    g = CameraGeometry(160, 120)
    frame = _carpet(np.random.default_rng(7430 + seed), sd=4.0, block=4)
    sensor = DepthSensor(g)
    nu, nv, _ = sensor.tables.convert(frame)
    window, nu_s, nv_s = sensor.smoothed(nu, nv)
    assert window >= 7
    assert sensor.spread(nu_s[sensor.patch], nv_s[sensor.patch]) * 4.0 <= 8.0 or window == 9
    depth = sensor.measure(frame)
    assert depth.centre > 3.0 and depth.rows[22] >= 97
    assert DepthSensor(g, config=DepthConfig(floor_noise=False)).measure(frame).centre < 2.0


@pytest.mark.parametrize("seed", range(3))
def test_the_floors_chroma_is_measured_in_the_frame_but_never_nearer_grey(seed: int) -> None:
    """A camera's black offsets give a dim floor more chroma than the model's (at seed NU, NV
    9.5, -9.2 against 8.1, -7.1). The floor's chroma 6 NV off the model's, under light noise:
    with the box on the model's (``floor_chroma`` off) the floor ahead is holes and the centre
    reads a metre; centred on the floor right ahead (at most half the tolerance over) it
    reads the far wall, and the trousers stand. The same 6 towards grey is not followed: the
    box would take in grey walls and clothes."""
    from hivemind.perception import DEFAULT_FLOOR, DepthConfig

    g = CameraGeometry(160, 120)
    rng = np.random.default_rng(7440 + seed)
    away, towards = _carpet(rng, 2.0, 2, nv_shift=6.0), _carpet(rng, 2.0, 2, nv_shift=-6.0)
    sensor, fixed = DepthSensor(g), DepthSensor(g, config=DepthConfig(floor_chroma=False))
    depth = sensor.measure(away)
    assert depth.centre > 3.0 and depth.rows[22] >= 97
    assert fixed.measure(away).centre < 2.0
    nu, nv, _ = sensor.tables.convert(away)
    c_nu, c_nv = sensor.chroma_centre(nu[sensor.patch], nv[sensor.patch])
    assert c_nv == pytest.approx(DEFAULT_FLOOR.nv + 4.0)  # half the tolerance, no more
    nu, nv, _ = sensor.tables.convert(towards)
    assert sensor.chroma_centre(nu[sensor.patch], nv[sensor.patch]) == (DEFAULT_FLOOR.nu,
                                                                        DEFAULT_FLOOR.nv)
