"""A seed reruns exactly: lockstep runs of one scenario end in the same state, to the bit,
whether the camera frames are drawn in the testbed or by one or two render workers."""

from __future__ import annotations

from pathlib import Path

import psutil

from hil.run.scenario import load_scenario
from hil.run.summary import RunSummary
from hil.run.testbed import RunConfig, Testbed

SCENARIO = Path(__file__).resolve().parent.parent / "worlds" / "scenarios" / "find-green.toml"


def run(tmp_path: Path, render_workers: int) -> RunSummary:
    config = RunConfig.from_scenario(load_scenario(SCENARIO), runs_root=tmp_path, duration=24.0,
                                     render_workers=render_workers)
    with Testbed(config) as tb:
        tb.start()
        workers = tb.render_workers.pids if tb.render_workers is not None else []
        assert len(workers) == render_workers
        summary = tb.run()
    assert not [pid for pid in workers if psutil.pid_exists(pid)]  # the workers are gone
    return summary


def assert_same(here: RunSummary, other: RunSummary) -> None:
    for rid in (1, 2):
        a, b = here.robots[rid], other.robots[rid]
        assert a.pose == b.pose
        assert a.datagrams_sent == b.datagrams_sent
        assert a.bytes_sent == b.bytes_sent
        assert a.base is not None and b.base is not None
        assert a.base["frames_ok"] == b.base["frames_ok"]
    assert here.camera_frames == other.camera_frames
    assert here.radio is not None and other.radio is not None
    assert here.radio.links == other.radio.links
    assert here.verdict == other.verdict
    assert here.verdict is not None and here.verdict.times["first_sighting"] is not None


def test_the_same_seed_gives_the_same_run_with_none_one_or_two_render_workers(
        tmp_path: Path) -> None:
    here = run(tmp_path / "0", 0)
    for n in (1, 2):
        assert_same(here, run(tmp_path / str(n), n))
