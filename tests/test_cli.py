"""The ``hil`` command line, run as a user runs it: a real child process."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import pytest

REPO = Path(__file__).resolve().parent.parent


def hil(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hil.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)


def test_help_lists_the_commands() -> None:
    result = hil("--help")
    assert result.returncode == 0
    for command in ("world", "view", "bench", "demo"):
        assert command in result.stdout


def test_world_check_summarises() -> None:
    result = hil("world", "check", "worlds/nu-3west.toml")
    assert result.returncode == 0, result.stderr
    assert "worlds/nu-3west.toml: ok" in result.stdout
    assert "landmarks:  13" in result.stdout
    assert "total length 55.5 m" in result.stdout


def test_world_check_reports_problems_and_fails(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[[landmark]]\nname = "a"\nx = 0\ny = 0\n\n[[corridor]]\nfrom = "a"\n'
                   'to = "b"\n')
    result = hil("world", "check", str(bad))
    assert result.returncode == 2  # the user's to fix, as from every command
    assert result.stderr == f"hil world check: {bad}:8: corridor[0].to: unknown landmark 'b'\n"


def test_world_render_writes_a_png(tmp_path: Path) -> None:
    png = tmp_path / "map.png"
    result = hil("world", "render", "worlds/nu-3west.toml", "--png", str(png))
    assert result.returncode == 0, result.stderr
    image = cv2.imread(str(png))
    assert image is not None and image.shape[1] > 600


def test_world_generate_office_round_trips(tmp_path: Path) -> None:
    out = tmp_path / "grid.toml"
    assert hil("world", "generate", "office", "--rows", "2", "--cols", "3", "-o",
               str(out)).returncode == 0
    result = hil("world", "check", str(out))
    assert result.returncode == 0 and "landmarks:  6" in result.stdout


def test_bench_sim_prints_json() -> None:
    result = hil("bench", "sim", "--robots", "1,2", "--camera", "64x48", "--seconds", "0.5",
                 "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["conditions"]["camera_hz"] == 10.0
    assert [(r["robots"], r["camera"]) for r in report["results"]] == [(1, "64x48"),
                                                                      (2, "64x48")]
    for r in report["results"]:
        assert r["realtime_factor"] > 0 and r["ms_per_frame"] > 0
        assert r["frames"] == 5 * r["robots"]  # 10 Hz for 0.5 s
        assert r["sonar_pings"] >= 15 * r["robots"]  # one per 31.25 ms slot


def test_bench_team_runs_the_task_and_says_how_near_the_limit_it_is() -> None:
    """The team's real program (find green, through the console) for 6 sim s: every
    process's CPU per sim second, the speed all cores would allow, and the share reached."""
    result = hil("bench", "team", "--robots", "1", "--camera", "64x48", "--task", "find green",
                 "--seconds", "6", "--render-workers", "1", "--json")
    assert result.returncode == 0, result.stderr
    (r,) = json.loads(result.stdout)["results"]
    assert r["task"] == "find green" and r["loop_overruns"] == 0
    assert set(r["cpu_s_per_sim_s"]) == {"robots", "testbed", "render_workers", "console"}
    assert r["render_workers"] == 1
    cpu = sum(r["cpu_s_per_sim_s"].values())
    slack = 0.0005 * len(r["cpu_s_per_sim_s"])  # each figure is rounded to 3 places
    cores = os.cpu_count() or 1
    assert cores / (cpu + slack) <= r["limit_speed"] <= cores / (cpu - slack)
    assert 0 < r["efficiency"] <= 1.05  # lockstep cannot beat every core busy
    assert r["efficiency"] == pytest.approx(r["sim_speed"] / r["limit_speed"], rel=0.01)


def test_demo_runs_and_writes_its_outputs(tmp_path: Path) -> None:
    result = hil("demo", "--seconds", "2", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout[result.stdout.index("{"):])
    assert report["world"] == "nu-3west" and len(report["robots"]) == 2
    for name in ("map.png", "scene.html", "camera-1.png", "camera-2.png"):
        assert (tmp_path / name).exists()


def _helps(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str]]:
    yield parser.prog, parser.format_help()
    for action in parser._actions:  # noqa: SLF001 - argparse keeps its subparsers here
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                yield from _helps(sub)


def test_every_help_speaks_plain_text() -> None:
    """--help is for people: no reST literals (``x``) leak out of module docstrings."""
    from hil.cli import build_parser as hil_parser
    from hivemind.cli import build_parser as hivemind_parser

    helps = [*_helps(hil_parser()), *_helps(hivemind_parser())]
    assert len(helps) > 20
    assert [prog for prog, text in helps if "``" in text] == []


def test_report_draws_the_balls_the_run_had_not_the_world_files(tmp_path: Path) -> None:
    """A random placement's ball is the record's (RUN/record.sqlite meta), the one
    hil.run.placement drew for the seed; 'hil report --png' draws it. A record from before
    the record said so still draws, with the world file's balls."""
    import shutil
    import sqlite3

    from hil.run.placement import place
    from hil.run.record import read_record
    from hil.run.scenario import task_scenario
    from hil.view.timeline import balls_of
    from hivemind.worldfile import load_world

    world = str(Path(REPO) / "worlds" / "nu-3west.toml")
    run = hil("run", "--task", "find green", "--placement", "random", "--seed", "3",
              "--robots", "1", "--duration", "1.5", "--camera", "64x48", "--runs",
              str(tmp_path))  # the task is typed at 1 s: a run must outlast it
    assert run.returncode in (0, 3), run.stderr
    (record,) = tmp_path.glob("*/record.sqlite")
    meta = read_record(record)["meta"]
    spec = load_world(world)
    _, placed = place(task_scenario("find green", world, 1, 3, 1.5, placement="random"), spec)
    assert balls_of(meta, spec) == placed.objects != spec.objects  # its own green ball
    assert meta["placement"] == "random"
    png = tmp_path / "t.png"
    assert hil("report", str(record), "--png", str(png)).returncode == 0
    assert cv2.imread(str(png)) is not None
    old = tmp_path / "old" / "record.sqlite"
    old.parent.mkdir()
    shutil.copy(record, old)
    with sqlite3.connect(old) as db:
        db.execute("DELETE FROM meta WHERE key IN ('objects', 'placement')")
    assert balls_of(read_record(old)["meta"], spec) == spec.objects
    out = hil("report", str(old), "--png", str(tmp_path / "old.png"))
    assert out.returncode == 0, out.stderr


def test_campaign_help_names_campaign_files_that_exist() -> None:
    import re

    out = hil("campaign", "--help")
    named = re.findall(r"worlds/\S+\.toml", out.stdout)
    assert named, out.stdout
    assert [n for n in named if not (Path(REPO) / n).is_file()] == []
