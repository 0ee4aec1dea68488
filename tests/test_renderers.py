"""``--renderer egl``: OpenGL frames that perception reads as it reads TinyRenderer's, a
machine without EGL told so and drawn for all the same, and nothing said on stdout.

EGL here is Mesa's software OpenGL (llvmpipe): CI installs it, and a machine without it fails
the first test rather than skipping it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from scenes import BALLS, look_at
from test_perception_tracker import ball, pool_for, settle

from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import DEFAULT_FLOOR, CameraGeometry, floor_fits, learn_floor
from hivemind.roles import Role
from hivemind.worldfile import parse_world

REPO = Path(__file__).resolve().parent.parent
SIGHTINGS = [(0.9, 0.0), (1.5, 0.0), (2.0, 12.0), (3.0, -15.0), (5.0, 5.0), (8.0, 0.0)]
NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/egl-vendor.json"}  # glvnd finds none


@pytest.fixture(scope="module")
def worlds() -> Iterator[dict[str, World]]:
    made = {r: World(parse_world(BALLS), 1, camera=CameraConfig(160, 120, renderer=r))
            for r in ("tiny", "egl")}
    try:
        yield made
    finally:
        for world in made.values():
            world.close()


def test_egl_frames_are_read_as_tinyrenderer_frames_are(worlds: dict[str, World]) -> None:
    assert worlds["egl"].renderer.startswith("egl ("), worlds["egl"].renderer_problem
    g = CameraGeometry(160, 120)
    for colour in ("red", "green", "blue"):
        for distance, bearing in SIGHTINGS:
            seen = {}
            for name, world in worlds.items():
                look_at(world, ball(world, colour), distance, bearing)
                trackers = pool_for(g, colour)
                settle(trackers, world.render_camera(1))
                seen[name] = (bool(trackers.see_object() & Role.OBJECT.bit),
                              bool(trackers.near_object() & Role.OBJECT.bit),
                              trackers.x_coords()[Role.OBJECT], trackers.y_coords()[Role.OBJECT])
            where = f"{colour} ball {distance} m at {bearing} deg: {seen}"
            assert seen["tiny"][:2] == seen["egl"][:2], where
            assert abs(seen["tiny"][2] - seen["egl"][2]) <= 2, where
            assert abs(seen["tiny"][3] - seen["egl"][3]) <= 2, where
    # The floor a robot learns from one renderer's frame fits the other's.
    frames = {}
    for name, world in worlds.items():
        look_at(world, ball(world, "red"), 3.0, 0.0)
        frames[name] = world.render_camera(1)
    for learnt, other in (("tiny", "egl"), ("egl", "tiny")):
        model = learn_floor(frames[learnt], DEFAULT_FLOOR) or DEFAULT_FLOOR
        assert floor_fits(frames[learnt], model), learnt
        assert floor_fits(frames[other], model), (learnt, other)


def hil_run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--robots", "1", "--duration", "1",
         "--speed", "max", *args], cwd=REPO, capture_output=True, text=True, timeout=120,
        env={**os.environ, **(env or {})})


def test_a_run_drawn_with_egl_says_so_and_keeps_stdout_for_its_summary(tmp_path: Path
                                                                       ) -> None:
    done = hil_run("--renderer", "egl", "--runs", str(tmp_path))
    assert done.returncode == 0, done.stderr[-2000:]
    assert "camera frames drawn with egl (" in done.stderr
    summary = json.loads(done.stdout)  # only the summary: the plugin's chatter kept off
    assert summary["camera_frames"] > 0


def test_without_egl_the_run_draws_with_tinyrenderer_and_says_why(tmp_path: Path) -> None:
    done = hil_run("--renderer", "egl", "--runs", str(tmp_path), env=NO_EGL)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "--renderer egl: EGL cannot draw on this machine" in done.stderr
    assert "the cameras are drawn with TinyRenderer" in done.stderr
    assert json.loads(done.stdout)["camera_frames"] > 0
