"""The [camera], [floor] and [colours.*] tables of a robot's configuration."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.world.sensors import CameraConfig
from hivemind.perception import DEFAULT_COLOURS, DEFAULT_FLOOR, CameraGeometry
from hivemind.perception.config import ConfigError, load


def test_the_defaults_are_the_testbeds_camera() -> None:
    cfg = load(None)
    testbed = CameraConfig()
    cam = cfg.camera
    assert (cam.width, cam.height, cam.hfov_deg, cam.height_m, cam.forward_m, cam.tilt_deg) == (
        testbed.width, testbed.height, testbed.hfov_deg, testbed.height_m, testbed.forward_m,
        testbed.tilt_deg)
    assert cfg.floor == DEFAULT_FLOOR and cfg.colours == DEFAULT_COLOURS


def test_a_config_file_overrides_the_camera_and_the_colours(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("""
[camera]
width = 80
height = 60
tilt_deg = 15.0

[colours.red]
nv = [140.0, 15.0, 120.0, 160.0, 5.0, 20.0]

[colours.yellow]
nu = [-60.0, 15.0, -80.0, -40.0, 5.0, 20.0]
nv = [30.0, 15.0, 10.0, 50.0, 5.0, 20.0]
""")
    cfg = load(path)
    assert cfg.camera == CameraGeometry(80, 60, tilt_deg=15.0)
    names = [m.name for m in cfg.colours]
    assert names == ["red", "green", "blue", "yellow"]
    red = cfg.colours[0]
    assert red.nv.mean == 140.0 and red.nu == DEFAULT_COLOURS[0].nu


@pytest.mark.parametrize("text", [
    "[camera]\nwidht = 80\n",
    "[colours.red]\nnu = [1.0, 2.0]\n",
    "[colours.purple]\nnu = [0.0, 15.0, -20.0, 20.0, 5.0, 20.0]\n",
    "[floor]\ny = 80\nhue = 3\n",
    "[camera\n",
])
def test_mistakes_are_reported(tmp_path: Path, text: str) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(ConfigError):
        load(path)


def test_the_robot_program_refuses_a_bad_config_before_opening_devices(tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = tmp_path / "robot.toml"
    bad.write_text("[camera]\nwidht = 160\n")
    world = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"
    result = subprocess.run(
        [sys.executable, "-m", "hivemind.cli", "robot", "--id", "1", "--base", "/nonexistent",
         "--map", str(world), "--config", str(bad)],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert str(bad) in result.stderr and "widht" in result.stderr
