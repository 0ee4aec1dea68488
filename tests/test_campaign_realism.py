"""A campaign's realism (hil.campaign): the matrix's realism axis and the [realism] table make
cells that carry their realism whole, a failed cell's rerun makes the same realism again, and
the report groups success and perception against the truth by realism. Spec-level: no run but
one cut off at its wall limit."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from realisms import realism_file, two_knobs_on

from hil.campaign.cell import Cell, realism_of_data, rerun_options, rerun_scenario
from hil.campaign.report import summarise
from hil.campaign.spec import load_campaign
from hil.cli import build_parser
from hil.commands.run import run_config
from hil.reality.spec import realism_of
from hil.run.scenario import load_scenario

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"
CAMPAIGN = f"""
[campaign]
robots = 1
camera = "64x48"
duration = 4

[matrix]
worlds = ["{WORLD}"]
tasks = ["find green"]
seeds = 2
"""


def test_the_realism_axis_makes_a_cell_for_each_realism(tmp_path: Path) -> None:
    realism, _ = two_knobs_on()
    realism_file(realism, tmp_path / "mine.toml")  # a file beside the campaign file
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN + 'realism = ["ideal", "seed", "mine.toml"]\n')
    cells = load_campaign(path).cells
    assert len(cells) == 6 and len({c.key for c in cells}) == 6
    assert [c.realism_name for c in cells[:6:2]] == ["ideal", "seed",
                                                    str(tmp_path / "mine.toml")]
    assert cells[0].realism == {} and "realism" not in cells[0].key  # ideal: as before
    again = realism_of_data(Cell.from_json(cells[4].as_json()).realism)
    assert again == realism_of(str(tmp_path / "mine.toml"))  # whole, through its JSON


def test_the_realism_table_is_every_runs_realism(tmp_path: Path) -> None:
    realism, _ = two_knobs_on()
    lines = ["", "[realism]", 'preset = "seed"']  # the seed's, two settings overridden
    want = realism_of("seed").settings()
    for section, values in realism.settings().items():
        changed = {k: v for k, v in values.items()
                   if v != getattr(type(getattr(realism, section))(), k)}
        if changed:
            lines += [f"[realism.{section}]"] + [f"{k} = {str(v).lower()}"
                                                  for k, v in changed.items()]
            want[section].update(changed)
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN + "\n".join(lines) + "\n")
    cells = load_campaign(path).cells
    assert {c.realism_name for c in cells} == {"c.toml [realism]"}
    assert realism_of_data(cells[0].realism).settings() == want


def test_a_reruns_realism_is_the_cells(tmp_path: Path) -> None:
    """A named realism reruns with --realism; one no option names (a campaign's table)
    reruns from the scenario the report writes, its [realism] table in it."""
    options = rerun_options("find green", "world", 3, "64x48", 1, 4.0, None, "seed:people")
    words = shlex.split(f"hil run --world {WORLD} {options}")
    config = run_config(build_parser(words[1:]).parse_args(words[1:]))
    assert config.realism is not None and config.realism.name == "seed:people"

    realism, _ = two_knobs_on()
    cell = Cell("find green", "nu-3west", WORLD.read_text(), "nu-3west", "world", 3,
                realism={"name": "c.toml [realism]", "settings": realism.settings()})
    (tmp_path / "w.toml").write_text(cell.world_text)
    (tmp_path / "s.toml").write_text(rerun_scenario(cell, "w.toml"))
    scenario = load_scenario(tmp_path / "s.toml")
    assert scenario.realism is not None
    assert scenario.realism.settings() == realism.settings()


def _result(realism: str, ok: bool, false_positives: int) -> dict[str, Any]:
    return {"task": "find green", "family": "office", "realism": realism, "success": ok,
            "seed": 0, "outcome": "converged" if ok else "not_found",
            "perception": {"commits": 10, "correct": 10 - false_positives,
                           "wrong_landmark": 0, "false_positives": false_positives,
                           "passes": 8, "missed": 2, "sightings": 3, "false_sightings": 1,
                           "driven_m": 50.0, "robot_minutes": 2.0}}


def test_the_report_groups_success_and_perception_by_realism() -> None:
    results = [_result("ideal", True, 0), _result("ideal", True, 0),
               _result("seed", True, 1), _result("seed", False, 2)]
    report = summarise(results)
    ideal, seed = report["by_realism"]["ideal"], report["by_realism"]["seed"]
    assert (ideal["successes"], seed["successes"], seed["runs"]) == (2, 1, 2)
    assert ideal["perception"]["landmark_false_positives_per_100m"] == 0.0
    assert seed["perception"]["landmark_false_positives_per_100m"] == 3.0  # 3 in 100 m
    assert seed["perception"]["landmark_miss_rate"] == 0.25
    assert seed["perception"]["false_sightings_per_min"] == 0.5
    assert report["tasks"]["find green"]["by_realism"]["seed"]["runs"] == 2
    assert [f["realism"] for f in report["failures"]] == ["seed"]


def test_a_run_that_reports_nothing_is_still_given_its_whole_rerun(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A cell whose child reports nothing (here stopped at its wall limit; at seed one died
    on a spoilt frame) is given the rerun it would have reported: the world's command and
    the 'hil run' that makes the same run, realism and all, not the world's command alone."""
    from hil.campaign.cell import execute, realism_data
    from hil.world.generate import Generated, floor_toml, grow

    made = Generated("office", 6, 5, floor_toml(grow("office", 6, 5)))
    world = made.name
    cell = Cell("find green", world, made.text, "office", "random", 11, make=made.command,
                robots=1, camera="64x48", duration=20.0, wall_limit=0.5,
                realism=realism_data(realism_of("seed")))
    result = execute(cell.as_json())
    assert result["outcome"] == "timeout"
    make, run = result["rerun"]
    assert make == f"{made.command} -o {world}.toml"
    monkeypatch.chdir(tmp_path)
    subprocess.run([sys.executable, "-m", "hil.cli", *shlex.split(make)[1:]], check=True,
                   capture_output=True, timeout=120)
    assert Path(f"{world}.toml").read_text() == made.text  # the command makes the world
    words = shlex.split(run)
    config = run_config(build_parser(words[1:]).parse_args(words[1:]))
    assert config.realism is not None and config.realism.name == "seed"
    assert (config.seed, config.robots, config.duration) == (11, 1, 20.0)
    assert f"--world {world}.toml" in run and "--placement random" in run
