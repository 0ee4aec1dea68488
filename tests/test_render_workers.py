"""Render workers draw what the testbed would draw, and a dead one costs speed, not the run."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import psutil
import pytest

from hil.run.render_workers import RenderWorkers, Setup
from hil.run.scenario import load_scenario
from hil.run.testbed import RunConfig, Testbed
from hil.world.intruder import Intruder, IntruderConfig
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.worldfile import load_world

REPO = Path(__file__).resolve().parent.parent


def test_a_worker_draws_the_testbeds_frames_to_the_bit() -> None:
    """Robots that have driven and turned, and the intruder on the move: every camera the
    same, pixel for pixel, from one worker and from two."""
    spec = load_world(REPO / "worlds" / "nu-3west.toml")
    intruder = IntruderConfig(colour="green", start="hammond")
    with World(spec, 3, seed=4, camera=CameraConfig(96, 72)) as world:
        world.agents.append(Intruder(world, spec, intruder))
        for i, robot in enumerate(world.robots):
            robot.set_velocity_targets(0.4 + 0.2 * i, 0.3 - 0.2 * i)
        world.step_for(3.0)
        setup = Setup(world.spec, world.starts, world.seed, world.camera, world.physics_hz,
                      world.control_hz, intruder)
        for workers in (1, 2):
            with RenderWorkers(setup, workers) as pool:
                frames = pool.render(world, [1, 2, 3])
            for rid in (1, 2, 3):
                assert np.array_equal(frames[rid], world.render_camera(rid)), (workers, rid)


def test_render_workers_must_be_at_least_one() -> None:
    spec = load_world(REPO / "worlds" / "nu-3west.toml")
    with pytest.raises(ValueError, match="render workers must be 1 or more, got 0"):
        RenderWorkers(Setup(spec, (), 0, CameraConfig(), 240, 60), 0)


def test_a_run_whose_render_worker_dies_goes_on_drawing_its_own_frames(tmp_path: Path
                                                                       ) -> None:
    scenario = load_scenario(REPO / "worlds" / "scenarios" / "find-green.toml")
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path, duration=6.0,
                                     camera=CameraConfig(64, 48), render_workers=2)
    with Testbed(config) as tb:
        tb.start()
        assert tb.render_workers is not None
        victim = tb.render_workers.pids[0]
        os.kill(victim, signal.SIGKILL)  # before the first frame: the run must notice
        psutil.Process(victim).wait(timeout=30)
        summary = tb.run()
        lost = [e for e in tb.notes.events if "the testbed draws the frames" in e.get("note", "")]
    assert summary.sim_seconds == pytest.approx(6.0, abs=0.05) and summary.deaths == ()
    assert len(lost) == 1 and f"render worker {victim} died" in lost[0]["note"]
    # 10 Hz, both robots, not one frame missed: 60 exposures each, all delivered a period
    # later but the last (the run ends at its exposure)
    assert summary.camera_frames == 2 * 59


@pytest.mark.parametrize("workers", [0, 2])
def test_a_frame_reaches_its_robot_one_camera_period_after_its_exposure(
        tmp_path: Path, workers: int) -> None:
    """The pipeline (``hil.run.cameras``): what a robot wakes to at t was exposed at t - 0.1 s
    and says so, whoever draws it."""
    scenario = load_scenario(REPO / "worlds" / "scenarios" / "find-green.toml")
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path, duration=2.0,
                                     camera=CameraConfig(64, 48), render_workers=workers)
    with Testbed(config) as tb:
        tb.start()
        summary = tb.run()
        delivered = tb.rig.publishers[1].wait_newer(0, timeout=0)
    assert summary.sim_seconds == pytest.approx(2.0, abs=1e-6)
    assert delivered is not None
    _, exposed_at, count = delivered
    assert exposed_at == pytest.approx(1.9, abs=1e-6)
    assert count == 19  # exposed at 0.1 ... 2.0 s, delivered at 0.2 ... 2.0 s
