"""Colour calibration at start-up (``hivemind.perception.ColourCalibrator``): a robot whose
camera's colour response is off measures it on the floor it stands on, and its trackers
and floor labelling see through it. Small synthetic frames: a wall, the configured carpet,
a blue ball; the camera's response is a gain per channel on the levels."""

from __future__ import annotations

import math

import numpy as np

from hivemind.behaviors import Sensed
from hivemind.behaviors._vision import Vision
from hivemind.perception import (
    DEFAULT_FLOOR,
    Axis,
    CameraGeometry,
    ColourCalibrator,
    ColourModel,
    DepthSensor,
    FloorModel,
    TrackerPool,
    colour_pool,
    reaches,
    rises_above_camera,
)
from hivemind.perception._calibrate import rgb_of
from hivemind.roles import PoolRegistry, Role, roleset

G = CameraGeometry(160, 120)
CARPET = rgb_of(DEFAULT_FLOOR.y, DEFAULT_FLOOR.nu, DEFAULT_FLOOR.nv)
BLUE = rgb_of(50.0, 123.3, -52.8)  # the blue ball's colour to a configured camera
# A robot with its own narrow table for blue (the seed's per-robot tables): +-12.5 in NU.
NARROW_BLUE = ColourModel("blue", Axis(123.3, 5.0, 115.3, 131.3, 3.0, 8.0),
                          Axis(-52.8, 5.0, -60.8, -44.8, 3.0, 8.0))
RESPONSE = (1.25, 1.0, 0.8)  # red up, blue down: a white balance well off


def frame(rng: np.random.Generator, gains: tuple[float, float, float] = (1.0, 1.0, 1.0),
          floor: np.ndarray = CARPET, light: float = 1.0) -> np.ndarray:
    img = np.empty((120, 160, 3), np.float64)
    img[:50], img[50:] = (150.0, 150.0, 150.0), floor
    rr, cc = np.mgrid[0:120, 0:160]
    img[(rr - 70) ** 2 + (cc - 60) ** 2 <= 36] = BLUE
    img = img * np.asarray(gains) * light + rng.standard_normal(img.shape)
    out: np.ndarray = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    return out


def calibrated(frames: list[np.ndarray]) -> ColourCalibrator:
    cal = ColourCalibrator(DEFAULT_FLOOR)
    for f in frames:
        cal.look(f)
    return cal


def blue_pool() -> TrackerPool:
    colours = colour_pool([NARROW_BLUE])
    colours.bind_item(NARROW_BLUE, roleset(Role.OBJECT))
    pool = TrackerPool(G, colours)
    pool.track(Role.OBJECT)
    return pool


def seen(pool: TrackerPool, frames: list[np.ndarray]) -> bool:
    for f in frames:
        pool.update(f)
    return bool(pool.see_object() & Role.OBJECT.bit)


def test_a_camera_with_its_configured_response_is_left_alone() -> None:
    rng = np.random.default_rng(7010)
    result = calibrated([frame(rng, light=0.8) for _ in range(5)]).result()  # dimmer: no matter
    assert result is not None and result.outcome == "matches" and result.gains == (1.0, 1.0, 1.0)


def test_the_response_is_measured_on_the_floor_and_the_ball_found_only_with_it() -> None:
    rng = np.random.default_rng(7011)
    frames = [frame(rng, RESPONSE, light=0.9) for _ in range(8)]
    cal = calibrated(frames[:5])
    assert cal.ready
    result = cal.result()
    assert result is not None and result.corrected
    r, g, b = result.gains
    assert abs(r / g - 1.25) < 0.03 and abs(b / g - 0.8) < 0.03  # the response, up to light
    assert "correcting" in result.describe()
    with_cal, without = blue_pool(), blue_pool()
    with_cal.calibrate(result.tables())
    assert seen(with_cal, frames[5:])
    assert not seen(without, frames[5:])  # the ball's NU is 27 off the robot's table
    # The floor labelling sees the carpet through the correction too.
    bottom = slice(90, 120)
    fixed = DepthSensor(G, DEFAULT_FLOOR, nuv_tables=result.tables()).floor_mask(frames[5])
    raw = DepthSensor(G, DEFAULT_FLOOR).floor_mask(frames[5])
    assert fixed[bottom].mean() > 0.95 and raw[bottom].mean() < 0.05


def test_a_floor_no_camera_could_make_of_the_carpet_is_another_floor() -> None:
    rng = np.random.default_rng(7012)
    tile = np.array([120.0, 120.0, 135.0])  # a bluish grey tile, not the configured carpet
    result = calibrated([frame(rng, floor=tile) for _ in range(5)]).result()
    assert result is not None and result.outcome == "other floor"
    assert result.gains == (1.0, 1.0, 1.0)  # the colours stay as configured


def test_the_pilots_vision_calibrates_at_start_up_and_not_when_switched_off() -> None:
    rng = np.random.default_rng(7013)
    frames = [frame(rng, RESPONSE) for _ in range(20)]
    clear = [math.nan] * 16  # nothing ahead on the sonar

    def run(calibrate: bool) -> Vision:
        vision = Vision(G, DEFAULT_FLOOR, [NARROW_BLUE], PoolRegistry(), calibrate=calibrate)
        vision.colours.bind_item(NARROW_BLUE, roleset(Role.OBJECT))
        vision.trackers.track(Role.OBJECT)
        for k, f in enumerate(frames):  # 10 Hz; the floor is looked at after 1 s
            vision.look(Sensed(0.1 * k, f, (0.0, 0.0, 0.0), (0.0, 0.0), clear), False)
        return vision

    on, off = run(True), run(False)
    assert on.gains != (1.0, 1.0, 1.0) and off.gains == (1.0, 1.0, 1.0)
    assert on.trackers.see_object() & Role.OBJECT.bit
    assert not off.trackers.see_object() & Role.OBJECT.bit


GREY = FloorModel(y=107.5, nu=1.6, nv=-0.4)  # a grey carpet: a wall's chroma


def wall_frame(rng: np.random.Generator) -> np.ndarray:
    """A corridor wall half a metre away filling the view: one even surface, not the floor."""
    img = np.full((120, 160, 3), (150.0, 150.0, 140.0)) + 2.0 * rng.standard_normal((120, 160, 3))
    out: np.ndarray = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    return out


def skirting_frame(rng: np.random.Generator, floor: np.ndarray) -> np.ndarray:
    """A wall a metre ahead: its dark skirting fills most of the floor patch, floor below."""
    img = np.empty((120, 160, 3), np.float64)
    img[:90], img[90:112], img[112:] = (150.0, 150.0, 140.0), (70.0, 70.0, 72.0), floor
    img += 2.0 * rng.standard_normal(img.shape)
    out: np.ndarray = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    return out


def test_the_start_up_checks_skip_a_wall_that_rises_above_the_horizon() -> None:
    """A robot turning on the spot at start-up sweeps its camera across a wall close by, an
    even surface the front sonar need not report (2 Hz, deaf to a smooth wall met obliquely).
    Calibrated on it, a robot on a grey carpet (a wall's chroma) corrected its colours by the
    wall's and learnt the wall for the floor, and then saw no floor (find at seed, issue 34).
    The floor ends below the horizon and a wall goes on above it: the wall frames are neither
    calibrated on nor learnt, and the colours and the floor stay as configured. So is a wall a
    metre ahead whose skirting fills most of the patch: the floor there does not reach 1.5 m."""
    rng = np.random.default_rng(7614)
    grey = rgb_of(GREY.y, GREY.nu, GREY.nv)
    walls = [wall_frame(rng) if k % 3 else skirting_frame(rng, grey) for k in range(6)]
    floors = [frame(rng, floor=grey) for _ in range(12)]  # then down the corridor
    assert rises_above_camera(walls[1], G.horizon_row, GREY)  # walls[0]: the skirting
    assert not rises_above_camera(floors[0], G.horizon_row, GREY)
    reach = G.row_of_floor_distance(1.5)
    assert reaches(floors[0], reach, GREY) and not reaches(walls[0], reach, GREY)
    clear = [math.nan] * 16

    def run(walls_seen: bool) -> Vision:
        vision = Vision(G, GREY, [NARROW_BLUE], PoolRegistry())
        vision.walls_seen = walls_seen
        for k, f in enumerate([floors[0]] * 10 + walls + floors):  # 10 Hz; looks from 1 s
            vision.look(Sensed(0.1 * k, f, (0.0, 0.0, 0.0), (0.0, 0.0), clear), k >= 10)
        return vision

    on, off = run(True), run(False)
    assert on.calibrator is None  # judged: no floor in the first looks, colours as they were
    assert on.gains == (1.0, 1.0, 1.0) and on.depth_sensor.floor == GREY
    assert on.depth_sensor.floor_mask(floors[-1])[100:, 40:120].mean() > 0.95
    assert off.gains != (1.0, 1.0, 1.0)  # the wall's colours taken for the camera's
    assert off.depth_sensor.floor != GREY  # and the wall learnt for the floor
