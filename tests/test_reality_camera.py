"""The camera and light models (``hil.reality.camera``, ``hil.reality.light``): each knob's
effect is there at ``seed`` and gone with the knob off, on small arrays; a seeded frame is the
same from a render worker as from the testbed; ``[[light]]`` zones are read and refused."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scenes import floor

from hil.reality.camera import (
    CameraCue,
    FrameDrops,
    expose,
    frame_statistics,
    next_exposure,
    optics,
    response,
)
from hil.reality.light import LightField, light_field, light_map
from hil.reality.spec import CameraRealism, LightRealism, realism_of
from hil.run.render_workers import RenderWorkers, Setup
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.worldfile import LightZone, WorldError, load_world, parse_world

REPO = Path(__file__).resolve().parent.parent
SEED = realism_of("seed")
H, W = 24, 32


def frame_of(cam: CameraRealism, ideal: np.ndarray, frame: int = 0, yaw_rate: float = 0.0,
             exposure: float = 1.0, robot: int = 1) -> np.ndarray:
    lens = optics(ideal.shape[1], ideal.shape[0], 60.0, cam.distortion, cam.vignetting)
    cue = CameraCue(frame, 0.0, yaw_rate, exposure)
    return expose(ideal, cam, response(7, robot, cam), cue, lens, 7, robot)[0]


def knob(name: str) -> CameraRealism:
    return SEED.only(name).camera


GREY = np.full((H, W, 3), 120, np.uint8)
EDGE = np.zeros((H, W, 3), np.uint8)
EDGE[:, W // 2:] = 200


def test_with_every_knob_off_the_model_is_the_identity() -> None:
    rng = np.random.default_rng(0)
    ideal = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    assert np.array_equal(frame_of(CameraRealism(), ideal), ideal)


def test_response_differs_robot_to_robot_at_seed_and_not_when_off() -> None:
    on = [response(7, r, knob("camera.response")) for r in (1, 2, 3)]
    assert len({g.gains for g in on}) == 3 and len({g.offsets for g in on}) == 3
    off = response(7, 1, CameraRealism())
    assert off.gains == (1.0, 1.0, 1.0) and off.offsets == (0.0, 0.0, 0.0)


def test_noise_is_there_at_seed_and_not_when_off_and_grows_with_gain() -> None:
    def noise(cam: CameraRealism) -> float:
        stats = frame_statistics({1: [frame_of(cam, GREY, f) for f in range(6)]})
        return max(stats.noise)

    assert noise(CameraRealism()) == 0.0
    quiet = noise(dataclasses.replace(knob("camera.noise"), corridor_gain_db=0.0))
    assert 0.5 < quiet < noise(knob("camera.noise"))  # the AGC's gain amplifies it
    again = frame_of(knob("camera.noise"), GREY, 3)
    assert np.array_equal(again, frame_of(knob("camera.noise"), GREY, 3))  # seeded
    assert not np.array_equal(again, frame_of(knob("camera.noise"), GREY, 4))


def test_auto_exposure_turns_down_for_a_bright_view_and_is_fixed_when_off() -> None:
    bright = 0.9
    assert next_exposure(1.0, bright, knob("camera.exposure")) < 1.0
    assert next_exposure(1.0, 0.1, knob("camera.exposure")) > 1.0
    assert next_exposure(1.0, bright, CameraRealism()) == 1.0
    darker = frame_of(knob("camera.exposure"), GREY, exposure=0.5)
    assert darker.mean() < GREY.mean() - 20


def test_turning_blurs_an_edge_and_not_when_off() -> None:
    def ramp(cam: CameraRealism) -> int:  # pixels between the edge's two sides
        row = frame_of(cam, EDGE, yaw_rate=6.0)[H // 2, :, 1].astype(int)
        return int(((row > 10) & (row < 190)).sum())

    assert ramp(CameraRealism()) == 0
    assert ramp(knob("camera.blur")) >= 2


def test_vignetting_darkens_the_corners_and_not_when_off() -> None:
    seen = frame_of(knob("camera.vignetting"), GREY)
    assert seen[0, 0].mean() < seen[H // 2, W // 2].mean() - 10
    assert np.array_equal(frame_of(CameraRealism(), GREY), GREY)


def test_distortion_bends_an_edge_and_not_when_off() -> None:
    seen = frame_of(knob("camera.distortion"), EDGE)
    assert not np.array_equal(seen, EDGE)
    assert np.array_equal(frame_of(CameraRealism(), EDGE), EDGE)


def test_compression_changes_a_busy_frame_and_not_when_off() -> None:
    busy = np.random.default_rng(1).integers(0, 256, (H, W, 3), dtype=np.uint8)
    assert not np.array_equal(frame_of(knob("camera.compression"), busy), busy)


def test_drops_give_the_frame_before_seeded_and_none_when_off() -> None:
    frames = [np.full((2, 2, 3), i, np.uint8) for i in range(250)]

    def delivered(rate: float) -> list[int]:
        drops = FrameDrops(7, rate)
        return [int(drops.deliver(1, i, f)[0, 0, 0]) for i, f in enumerate(frames)]

    seed = delivered(SEED.camera.drop_rate)
    repeats = sum(a == b for a, b in zip(seed, seed[1:], strict=False))
    assert 0 < repeats < 30 and seed == delivered(SEED.camera.drop_rate)
    assert delivered(0.0) == list(range(250))


def test_frame_statistics_reports_noise_and_the_spread_of_responses() -> None:
    cam = knob("camera.response")
    stats = frame_statistics({r: [frame_of(cam, GREY, f, robot=r) for f in range(3)]
                              for r in (1, 2, 3, 4)})
    assert stats.noise == (0.0, 0.0, 0.0) and stats.robots == 4 and stats.frames == 3
    assert min(stats.response_spread) > 0.005
    with pytest.raises(ValueError, match="two or more frames"):
        frame_statistics({1: [GREY]})


def test_a_zone_lights_its_stretch_and_fades_past_its_edge() -> None:
    field = LightField((LightZone((0.0, 0.0), (4.0, 0.0), 1.0, 2.5),))
    x = np.array([2.0, 2.0, 2.0], np.float32)
    y = np.array([0.5, 1.5, 3.0], np.float32)
    assert np.allclose(field.level(x, y, 0.0), [2.5, 1.75, 1.0])
    flicker = LightField((LightZone((0.0, 0.0), (0.0, 0.0), 1.0, 1.0, 0.5, 1.0),))
    assert flicker.level(x[:1] * 0, y[:1] * 0, 0.25)[0] == pytest.approx(1.5)


def test_each_pixel_is_lit_where_what_it_sees_lies() -> None:
    """A camera at the origin looking along +x at a wall (every pixel 3 m, or 6 m, down the
    view axis): the zone at x = 3 lights the near wall and not the far one."""
    near, far = 0.05, 30.0
    field = LightField((LightZone((3.0, -5.0), (3.0, 5.0), 0.5, 2.0),))

    def seen(z: float) -> np.ndarray:
        depth = np.full((H, W), (far - far * near / z) / (far - near), np.float32)
        return light_map(field, depth, (0.0, 0.0, 0.6), (1.0, 0.0, 0.6), 45.0, near, far, 0.0)

    assert np.allclose(seen(3.0), 2.0, atol=1e-3) and np.allclose(seen(6.0), 1.0)


def test_light_is_drawn_for_a_world_without_zones_and_off_at_ideal() -> None:
    spec = load_world(REPO / "worlds" / "nu-3west.toml")
    assert light_field(spec, LightRealism(), 3) is None
    drawn = light_field(spec, SEED.light, 3)
    assert drawn is not None and len(drawn.zones) > 0
    assert drawn == light_field(spec, SEED.light, 3)
    assert {z.level for z in drawn.zones} != {1.0}


WORLD = floor("w", {"a": (0, 0), "b": (10, 0)}, [("a", "b")])


def test_light_zones_are_read_from_a_world_file() -> None:
    spec = parse_world(WORLD + '[[light]]\ncorridor = ["a", "b"]\nspan = [0.2, 0.4]\n'
                       'level = 2.0\n[[light]]\nat = "b"\nradius = 1.5\nlevel = 0.4\n'
                       'flicker = 0.3\nflicker_hz = 2\n', "w.toml")
    assert spec.lights == (LightZone((2.0, 0.0), (4.0, 0.0), 0.9, 2.0),
                           LightZone((10.0, 0.0), (10.0, 0.0), 1.5, 0.4, 0.3, 2.0))
    lit = light_field(spec, SEED.light, 3)
    assert lit is not None and lit.zones == spec.lights  # the file's, not drawn ones


@pytest.mark.parametrize(("zone", "line"), [
    ('at = [3.0, 5.0]\nlevel = 2', "w.toml:19: light[0].at: (3.00, 5.00) is off the map"),
    ('corridor = ["a", "c"]\nlevel = 2', "w.toml:19: light[0].corridor: unknown landmark 'c'"),
    ('at = "c"\nlevel = 2', "w.toml:19: light[0].at: unknown landmark 'c'"),
    ('at = "a"\nlevel = 0', "w.toml:20: light[0].level: must be 0.01 to 100, got 0"),
    ('at = "a"\nlevel = 2\nflicker = 1.5', "w.toml:21: light[0].flicker: must be 0 to 1"),
    ('corridor = ["a", "b"]\nspan = [0.5, 0.2]\nlevel = 2', "w.toml:20: light[0].span:"),
    ('level = 2', "w.toml:18: light[0]: give one of 'corridor'"),
    ('at = "a"\nlevel = 2\nshade = 1', "w.toml:21: light[0].shade: unknown field"),
])
def test_a_bad_light_zone_is_one_line_with_its_place(zone: str, line: str) -> None:
    with pytest.raises(WorldError) as caught:
        parse_world(WORLD + "[[light]]\n" + zone + "\n", "w.toml")
    assert len(caught.value.problems) == 1 and caught.value.problems[0].startswith(line), \
        caught.value.problems


def test_a_seeded_frame_is_the_same_from_a_worker_as_from_the_testbed() -> None:
    """Noise, exposure, light, blur and all: one worker draws what the testbed draws, and
    the auto-exposure's state comes back the same."""
    spec = load_world(REPO / "worlds" / "nu-3west.toml")
    with World(spec, 2, seed=4, camera=CameraConfig(64, 48), realism=SEED) as world:
        for robot in world.robots:
            robot.set_velocity_targets(0.3, 0.6)
        world.step_for(0.5)
        setup = Setup(world.spec, world.starts, world.seed, world.camera, world.physics_hz,
                      world.control_hz, realism=SEED)
        with RenderWorkers(setup, 1) as pool:
            drawn = [pool.render(world, [1, 2]) for _ in range(2)]
            theirs = dict(world.exposures)
        world.exposures.clear()
        for frames in drawn:
            for rid in (1, 2):
                assert np.array_equal(frames[rid], world.render_camera(rid)), rid
        assert world.exposures == theirs and theirs[1] != 1.0


def test_the_light_of_all_zones_at_once_is_the_zone_by_zone_sum_to_the_bit() -> None:
    """``LightField.level`` works every zone at once; a loop over the zones in float32, as
    numpy casts the zones' numbers, gives the very same light (a point zone included)."""
    zones = (LightZone((0.0, 0.0), (4.0, 0.0), 1.0, 2.5),
             LightZone((2.0, 1.0), (2.0, 1.0), 0.7, 0.4, 0.3, 100.0),
             LightZone((1.0, -3.0), (1.3, 6.0), 0.5, 0.02))
    rng = np.random.default_rng(7000)
    x = rng.uniform(-2, 6, (15, 20)).astype(np.float32)
    y = rng.uniform(-4, 7, (15, 20)).astype(np.float32)
    t = 0.37
    want = np.ones(x.shape, dtype=np.float32)
    for z in zones:
        (ax, ay), dx, dy = z.a, z.b[0] - z.a[0], z.b[1] - z.a[1]
        length2 = dx * dx + dy * dy
        s = (np.clip(((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0) if length2 > 0
             else np.zeros_like(x))
        d = np.hypot(x - (ax + s * dx), y - (ay + s * dy))
        weight = np.clip((z.radius + 1.0 - d) / 1.0, 0.0, 1.0)
        level = z.level * (1.0 + z.flicker * math.sin(2 * math.pi * z.flicker_hz * t))
        want += (weight * (level - 1.0)).astype(np.float32)
    got = LightField(zones).level(x, y, t)
    assert got.dtype == np.float32
    assert np.array_equal(got, np.maximum(want, 0.02))


def test_a_frame_the_renderer_spoils_is_still_delivered_and_the_exposure_holds(
        tmp_path: Path) -> None:
    """pybullet's tiny renderer leaves NaN in its depth buffer (and black pixels) at rare
    singular poses. At seed, a render worker on a generated office died on one (an index off
    the encoding table) and its run ended ``error``: that pose, and a depth buffer with NaN,
    must give a frame and a finite exposure."""
    from hil.world.generate import floor_toml, grow

    path = tmp_path / "office.toml"
    path.write_text(floor_toml(grow("office", 24, 1030030900)))
    eye = (21.89144049869498, 11.165855023914006)  # robot 2's camera there at 17.2 s
    yaw = 3.0941170609596313
    with World(load_world(path), 1, seed=10300, camera=CameraConfig(160, 120),
               realism=SEED) as world:
        world.teleport(1, eye[0] - 0.1 * math.cos(yaw), eye[1] - 0.1 * math.sin(yaw), yaw)
        _, depth = world._render(*world.camera_pose(1), (0.0, 0.0, 1.0),  # noqa: SLF001
                                 with_depth=True)
        assert depth is not None and np.isnan(depth).sum() > 1000  # the renderer's fault
        frame = world.render_camera(1)
        assert frame.shape == (120, 160, 3) and math.isfinite(world.exposures[1])
    field = LightField((LightZone((3.0, -5.0), (3.0, 5.0), 0.5, 2.0),))
    spoilt = np.full((H, W), np.nan, np.float32)
    light = light_map(field, spoilt, (3.0, 0.0, 0.6), (4.0, 0.0, 0.6), 45.0, 0.05, 30.0, 0.0)
    assert np.allclose(light, 2.0, atol=1e-3)  # lit as at the lens, in the zone
    assert next_exposure(1.3, float("nan"), SEED.camera) == 1.3
