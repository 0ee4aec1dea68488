"""``hil bench tasks --merge``: the runs of several benches reported as one sample, and the
merges it refuses. The inputs are real bench outputs cut down to what a merge reads (task,
sample conditions, per-run outcomes and times), kept in tests/fixtures/bench so that archiving
docs/bench never moves them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from hil.bench import tasks
from hivemind.command_line import run_command

BENCH = Path(__file__).resolve().parent / "fixtures" / "bench"
SENTRY_160 = BENCH / "tasks-generated-sentry-160-40.json"
SENTRY_200 = BENCH / "tasks-generated-sentry-200-40-post.json"
SENTRY_200_FIRST_20 = BENCH / "tasks-generated-sentry-200-20.json"
ANNOUNCE_300 = BENCH / "tasks-generated-announce-300-20.json"


def merge_cli(paths: list[Path], capsys: pytest.CaptureFixture[str],
              out: Path | None = None) -> tuple[int, str, str]:
    parser = argparse.ArgumentParser()
    tasks.register(parser.add_subparsers(dest="bench"))
    argv = ["tasks", "--merge", *map(str, paths), "--json"]
    args = parser.parse_args(argv + (["--out", str(out)] if out else []))
    rc = run_command(args, "hil bench tasks")  # as the command runs it: errors exit 2
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def load(path: Path) -> Any:
    return json.loads(path.read_text())


def test_two_benches_merge_into_one_sample_of_all_their_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_file = tmp_path / "merged.json"
    rc, out, _ = merge_cli([SENTRY_160, SENTRY_200], capsys, out_file)
    assert rc == 0
    merged = json.loads(out)
    assert merged == load(out_file)
    a, b = load(SENTRY_160), load(SENTRY_200)
    runs = a["per_run"] + b["per_run"]
    assert len(merged["per_run"]) == 80
    assert merged["success_rate"] == round(sum(r["success"] for r in runs) / 80, 3)
    assert len(merged["failures"]) == len(a["failures"]) + len(b["failures"])
    assert merged["seed_figures"] == a["seed_figures"]  # still judged as capture
    assert merged["conditions"]["first_seed"] == 160
    assert [m["runs"] for m in merged["conditions"]["merged_from"]] == [40, 40]
    by_family = merged["by_family"]
    assert sum(f["runs"] for f in by_family.values()) == 80
    traps = sorted(r["converge_or_trap"] for r in runs if r.get("converge_or_trap") is not None)
    assert merged["converge_or_trap"]["n"] == len(traps)
    assert merged["converge_or_trap"]["max"] == round(traps[-1], 2)


def test_a_run_in_two_benches_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    # The 40-run bench repeated the 20-run one's seeds: merged, they would count twice.
    rc, out, err = merge_cli([SENTRY_200_FIRST_20, SENTRY_200], capsys)
    assert rc == 2 and out == ""
    assert "tasks-generated-sentry-200-40-post.json" in err
    assert "seed 200" in err and "also in" in err


def test_benches_of_two_tasks_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = merge_cli([SENTRY_160, ANNOUNCE_300], capsys)
    assert rc == 2 and out == ""
    assert "task 'announce Lunch is served'" in err


def test_benches_with_another_setting_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = load(SENTRY_200)
    other["conditions"]["camera"] = "320x240"
    changed = tmp_path / "sentry-320x240.json"
    changed.write_text(json.dumps(other))
    rc, _, err = merge_cli([SENTRY_160, changed], capsys)
    assert rc == 2
    assert "sentry-320x240.json: camera = '320x240'" in err


def test_a_file_that_is_not_a_bench_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    notes = tmp_path / "notes.json"
    notes.write_text('{"task": "sentry green"}')
    rc, _, err = merge_cli([SENTRY_160, notes], capsys)
    assert rc == 2
    assert "notes.json: not a 'hil bench tasks' JSON (no conditions, per_run)" in err
