"""meshcat serves the scene on 127.0.0.1, and a real headless browser draws it."""

from __future__ import annotations

import urllib.request
from pathlib import Path

import cv2
import numpy as np

from hil.testing.browser import screenshot
from hil.view.meshcat_viewer import Viewer
from hil.world.pybullet_world import World
from hivemind.worldfile import load_world

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"


def distinct_colours(png: Path) -> int:
    image = cv2.imread(str(png))
    assert image is not None
    quantised = (image // 16).reshape(-1, 3)
    return len(np.unique(quantised, axis=0))


def test_viewer_serves_the_scene_and_chromium_draws_it(tmp_path: Path) -> None:
    with World(load_world(WORLD)) as world, Viewer() as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        viewer.draw(world)
        with urllib.request.urlopen(viewer.url, timeout=10) as response:
            assert response.status == 200
            assert b"meshcat" in response.read().lower()
        world.robot(1).set_velocity_targets(0.5, 0.0)
        world.step_for(0.5)
        viewer.update(world)
        live = screenshot(viewer.url, tmp_path / "live.png")
        html = tmp_path / "scene.html"
        html.write_text(viewer.static_html())
    static = screenshot(html.as_uri(), tmp_path / "static.png")
    # A blank or failed page is one or two flat colours; the scene has floor, walls, sky.
    assert distinct_colours(static) > 20
    assert distinct_colours(live) > 20
    # the carpet's brown is on screen: the map was drawn, not just the background
    image = cv2.imread(str(static)).astype(int)
    b, g, r = image[:, :, 0], image[:, :, 1], image[:, :, 2]
    assert ((r > g) & (g > b) & (r - b > 25) & (r < 140)).mean() > 0.05


def white_pixels(png: Path) -> int:
    image = cv2.imread(str(png))
    assert image is not None
    return int((image.min(axis=2) > 245).sum())


def test_what_a_robot_says_is_shown_over_it_and_taken_down(tmp_path: Path) -> None:
    with World(load_world(WORLD)) as world, Viewer() as viewer:
        viewer.draw(world)
        viewer.update(world)
        before = white_pixels(screenshot(viewer.url, tmp_path / "before.png"))
        viewer.say(1, "Do not attempt to run, human intruder!", world.time, for_s=1.0)
        during = white_pixels(screenshot(viewer.url, tmp_path / "during.png"))
        world.step_for(1.1)
        viewer.update(world)
        after = white_pixels(screenshot(viewer.url, tmp_path / "after.png"))
    assert during > before + 200  # the bubble: white, with dark letters
    assert after < during - 200  # and gone once its time is up


def test_the_intruder_is_drawn_in_its_colour(tmp_path: Path) -> None:
    from hil.world.intruder import Intruder, IntruderConfig

    def red(png: Path) -> int:
        image = cv2.imread(str(png)).astype(int)
        b, g, r = image[:, :, 0], image[:, :, 1], image[:, :, 2]
        return int(((r > 150) & (g < 80) & (b < 80)).sum())

    spec = load_world(WORLD)
    with World(spec) as world, Viewer() as viewer:
        viewer.draw(world)
        without = red(screenshot(viewer.url, tmp_path / "without.png"))
        intruder = Intruder(world, spec, IntruderConfig(colour="red", start="hammond"))
        world.agents.append(intruder)
        viewer.draw(world)
        with_it = red(screenshot(viewer.url, tmp_path / "with.png"))
    assert with_it > without + 30  # its red legs, besides the red ball


def label_pixels(png: Path, bgr: tuple[int, int, int]) -> np.ndarray:
    """Where the picture is (within a few levels) the given colour: a tile's paper."""
    image = cv2.imread(str(png)).astype(int)
    return np.asarray(np.abs(image - np.array(bgr)).max(axis=2) < 12)


def test_the_view_labels_landmarks_robots_modes_time_scale_and_north(tmp_path: Path) -> None:
    """What a newcomer needs to read the picture: the landmark names, each robot's tag with
    what it is doing (it follows the robot, and grows with a longer mode), the sim time,
    a scale bar and north. Looked at in headless Chromium, tile colours counted."""
    grey, orange = (70, 70, 70), (0, 120, 230)  # landmark tiles; robot tags (BGR)
    spec = load_world(WORLD)
    with World(spec) as world, Viewer() as viewer:
        viewer.draw(world)
        first = screenshot(viewer.url, tmp_path / "first.png")
        viewer.set_mode(1, "search-and-approach")
        world.teleport(1, 10.0, 6.0, 0.0)  # donna, on the south corridor
        world.step_for(0.1)
        viewer.update(world)
        viewer.show_time(65.0)  # the clock tile's text changes: 1:05
        moved = screenshot(viewer.url, tmp_path / "moved.png")
        for name in spec.landmarks:  # without its labels, the same scene
            viewer.vis[f"hil/landmarks/{name}"].delete()
        bare = screenshot(viewer.url, tmp_path / "bare.png")
    named = label_pixels(first, grey).sum()
    assert named > 40 * len(spec.landmarks) and label_pixels(bare, grey).sum() < named / 10
    tags_first, tags_moved = label_pixels(first, orange), label_pixels(moved, orange)
    assert tags_moved.sum() > tags_first.sum() * 1.3  # "robot 1: search-and-approach"
    moved_rows = np.nonzero(tags_moved)[0]
    assert moved_rows.max() > np.nonzero(tags_first)[0].max() + 40  # tag went south with it
    clock = cv2.imread(str(first)).astype(int) - cv2.imread(str(moved)).astype(int)
    south = clock[int(clock.shape[0] * 0.7):]  # the clock and the scale lie south of the map
    assert (np.abs(south).max(axis=2) > 60).sum() > 30  # the time changed
    ink = label_pixels(first, (255, 255, 255)).sum()  # scale, clock, north: white tiles
    assert ink > 400
