"""The tracker under a real camera's faults (docs/perception.md, "Noise, persistence and
calibration"): the chroma noise floor, acquisition on one blob, see-object? in k of n
frames, and the per-cycle adaptation following the light. Small synthetic frames (numpy):
a grey wall, a dark baseboard, the carpet, and where wanted the green ball."""

from __future__ import annotations

import numpy as np

from hivemind.perception import CameraGeometry, TrackerConfig, TrackerPool, colour_pool, nuv
from hivemind.perception._noise import noise_floor, tolerance_for
from hivemind.perception._nuv import Y_MIN, tables
from hivemind.roles import Role, roleset

G = CameraGeometry(160, 120)
WALL, BASEBOARD, CARPET = (150, 150, 150), (14, 14, 14), (100, 78, 52)
GREEN = (20, 154, 30)  # NU -34, NV -70 at Y 100: the green model's colour
BALL = (86, 80, 7)  # row, column, radius (px)
OFF = TrackerConfig(noise_floor=False, compact=False, confirm=(1, 1))


def scene(rng: np.random.Generator, ball: bool = False, noise: float = 3.0,
          light: float = 1.0, green: tuple[int, int, int] = GREEN) -> np.ndarray:
    """A corridor view: wall, a 12-row dark baseboard, carpet; sensor noise of ``noise``
    levels a channel; ``light`` scales it all (encoded levels)."""
    img = np.empty((120, 160, 3), np.float64)
    img[:60], img[60:72], img[72:] = WALL, BASEBOARD, CARPET
    if ball:
        rr, cc = np.mgrid[0:120, 0:160]
        r, c, rad = BALL
        img[(rr - r) ** 2 + (cc - c) ** 2 <= rad * rad] = green
    img = img * light + noise * rng.standard_normal(img.shape)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def green_pool(config: TrackerConfig | None = None) -> TrackerPool:
    colours = colour_pool()
    (model,) = [m for m in colours.items if m.name == "green"]
    colours.bind_item(model, roleset(Role.OBJECT))
    pool = TrackerPool(G, colours, config=config)
    pool.track(Role.OBJECT)
    return pool


def sightings(pool: TrackerPool, frames: list[np.ndarray]) -> int:
    count = 0
    for frame in frames:
        pool.update(frame)
        count += bool(pool.see_object() & Role.OBJECT.bit)
    return count


def test_the_noise_floor_is_measured_from_the_frame() -> None:
    rng = np.random.default_rng(7000)
    tol = tolerance_for(colour_pool().items, TrackerConfig().colour_threshold)
    assert 6.0 < tol < 10.0  # green's acquisition box lies 33 NV from grey, over 4 s.d.
    t = tables()

    def floor(frame: np.ndarray) -> float:
        nu, nv, idx = t.convert(frame)
        return noise_floor(t.y[idx], nu, nv, tol)

    assert floor(scene(rng, noise=0.0)) == Y_MIN  # an ideal camera: no noise, no floor
    noisy = floor(scene(rng, noise=3.0))
    assert noisy > Y_MIN  # the baseboard's chroma is noise ...
    assert noisy < 60.0  # ... the ball's (Y 100) and the carpet's are not
    assert floor(scene(rng, noise=6.0)) >= noisy  # more gain, more noise, a higher floor


def test_dark_noise_is_no_sighting_with_the_noise_floor_and_one_without() -> None:
    rng = np.random.default_rng(7001)
    frames = [scene(rng) for _ in range(6)]
    only_floor = TrackerConfig(compact=False, confirm=(1, 1))
    assert sightings(green_pool(only_floor), frames) == 0
    assert sightings(green_pool(OFF), frames) > 0  # the baseboard's noise read as green
    assert sightings(green_pool(), frames) == 0  # everything on


def test_acquisition_takes_one_blob_not_pixels_scattered_over_the_frame() -> None:
    rng = np.random.default_rng(7002)
    frame = scene(rng, ball=True, noise=0.0)
    specks = scene(rng, noise=0.0)
    for img in (frame, specks):  # 40 bright green specks on the wall (fringes, flecks)
        img[rng.integers(0, 55, 40), rng.integers(0, 160, 40)] = GREEN
    only_compact = TrackerConfig(noise_floor=False, confirm=(1, 1))
    assert sightings(green_pool(only_compact), [specks]) == 0
    assert sightings(green_pool(OFF), [specks]) == 1
    pool = green_pool(only_compact)
    pool.update(frame)
    cluster = pool.trackers[0].cluster
    assert cluster is not None and abs(cluster.mean[1] - BALL[0]) < 1.0  # on the ball
    off = green_pool(OFF)
    off.update(frame)
    assert off.trackers[0].cluster is not None
    assert abs(off.trackers[0].cluster.mean[1] - BALL[0]) > 10.0  # pulled up the wall


def test_see_object_needs_k_of_the_last_n_frames() -> None:
    rng = np.random.default_rng(7003)
    glimpse = [scene(rng, ball=True)] * 2 + [scene(rng)] * 4
    assert sightings(green_pool(), glimpse) == 0  # two frames of it are no sighting
    assert sightings(green_pool(OFF), glimpse) == 2
    steady = [scene(rng, ball=True) for _ in range(5)]
    pool = green_pool()
    seen = []
    for frame in steady:
        pool.update(frame)
        seen.append(bool(pool.see_object() & Role.OBJECT.bit))
    need = TrackerConfig().confirm[0]
    assert seen == [False] * (need - 1) + [True] * (len(steady) - need + 1)


def test_the_tracker_follows_the_ball_through_a_change_of_light() -> None:
    """Into a dim stretch under a warm lamp: the light falls to 40 % and the ball's green
    turns yellower over 30 frames; the cluster keeps it every frame and its NU, NV follow
    the ball's, where a tracker held to its initial colour would not."""
    rng = np.random.default_rng(7004)
    pool = green_pool()
    model = pool.trackers[0].model
    assert model is not None
    steps = 30
    for k in range(steps):
        s = k / (steps - 1)
        colour = (int(20 + 16 * s), 154, int(30 - 10 * s))  # red up, blue down: warmer
        frame = scene(rng, ball=True, light=1.0 - 0.6 * s, green=colour)
        pool.update(frame)
        if k >= TrackerConfig().confirm[0]:
            assert pool.see_object() & Role.OBJECT.bit, f"lost at frame {k}"
    _, bnu, bnv = nuv(np.array(colour, np.float64) * 0.4)
    cluster = pool.trackers[0].cluster
    assert cluster is not None
    assert abs(cluster.mean[3] - float(bnv)) < 3.0 and abs(cluster.mean[2] - float(bnu)) < 3.0
    assert abs(float(bnv) - model.nv.mean) > 12.0  # the ball's colour moved that far
