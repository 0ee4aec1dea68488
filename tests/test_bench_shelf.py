"""The shelf of docs/bench: README.md's table is what scripts/bench_shelf.py makes of shelf.toml
and the JSON in current/, every current JSON has its entry, and the check refuses a table or a
figure that drifted (a check is worth what it can refuse)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "scripts" / "bench_shelf.py"
BENCH = REPO / "docs" / "bench"
SENTRY = "current/tasks-sentry-generated.json"


def _load_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("bench_shelf", SCRIPT)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_shelf"] = module
    spec.loader.exec_module(module)
    return module


shelf = _load_script()


def run_shelf(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=60, cwd=REPO)


def copy_of_the_shelf(tmp_path: Path) -> Path:
    """shelf.toml, README.md and current/ in tmp_path, for a check to run on."""
    shutil.copytree(BENCH / "current", tmp_path / "current")
    for name in ("shelf.toml", "README.md"):
        shutil.copy(BENCH / name, tmp_path / name)
    return tmp_path


def check(folder: Path) -> subprocess.CompletedProcess[str]:
    return run_shelf("--check", "--manifest", str(folder / "shelf.toml"),
                     "--readme", str(folder / "README.md"))


def test_the_readme_table_is_up_to_date() -> None:
    result = run_shelf("--check")
    assert result.returncode == 0, (result.stdout[-3000:] + result.stderr
                                    + "\nrun: python scripts/bench_shelf.py")


def test_every_entry_names_a_file_and_every_current_json_has_an_entry() -> None:
    results = shelf.load_manifest(BENCH / "shelf.toml")
    named = [r.file for r in results]
    assert len(named) == len(set(named))
    assert all((BENCH / f).is_file() for f in named), [f for f in named
                                                       if not (BENCH / f).is_file()]
    on_shelf = {p.relative_to(BENCH).as_posix() for p in (BENCH / "current").glob("*.json")}
    assert set(named) == on_shelf
    assert not list(BENCH.glob("*.json")), "a JSON beside README.md: current/ or archive/"


def test_the_check_refuses_a_readme_with_one_figure_changed(tmp_path: Path) -> None:
    folder = copy_of_the_shelf(tmp_path)
    assert check(folder).returncode == 0  # the copy itself checks out
    readme = folder / "README.md"
    text = readme.read_text()
    assert "95/100 trapped" in text  # two sentry benches read so: the first is changed
    readme.write_text(text.replace("95/100 trapped", "96/100 trapped", 1))
    result = check(folder)
    assert result.returncode == 1
    assert "-| sentry green" in result.stdout and "96/100 trapped" in result.stdout
    assert "stale" in result.stderr


def test_the_check_refuses_a_json_whose_figure_changed(tmp_path: Path) -> None:
    folder = copy_of_the_shelf(tmp_path)
    sentry = folder / SENTRY
    bench = json.loads(sentry.read_text())
    bench["converge_or_trap"]["median"] = 58.3
    sentry.write_text(json.dumps(bench))
    result = check(folder)
    assert result.returncode == 1
    assert "+| sentry green" in result.stdout and "median trap 58.3 s" in result.stdout


def test_a_current_json_left_out_of_the_manifest_is_refused(tmp_path: Path) -> None:
    folder = copy_of_the_shelf(tmp_path)
    shutil.copy(folder / SENTRY, folder / "current" / "tasks-sentry-again.json")
    result = check(folder)
    assert result.returncode == 2
    assert "current/tasks-sentry-again.json: in current/ but not in shelf.toml" in result.stderr


def test_an_entry_whose_file_is_gone_is_refused(tmp_path: Path) -> None:
    folder = copy_of_the_shelf(tmp_path)
    (folder / SENTRY).unlink()
    result = check(folder)
    assert result.returncode == 2
    assert f"{SENTRY}: no such file" in result.stderr


def test_a_machine_that_contradicts_the_json_is_refused(tmp_path: Path) -> None:
    folder = copy_of_the_shelf(tmp_path)
    manifest = folder / "shelf.toml"
    text = manifest.read_text()
    entry = text.index(f'file = "{SENTRY}"')
    machine = text.index("AMD EPYC VM", entry)
    manifest.write_text(text[:machine] + "Intel Xeon VM" + text[machine + len("AMD EPYC VM"):])
    result = check(folder)
    assert result.returncode == 2
    assert "does not name its processor (AMD EPYC)" in result.stderr


def test_keys_walk_dicts_pick_list_elements_and_count() -> None:
    data = {"results": [{"robots": 1, "camera": "80x60", "speed": 9.4},
                        {"robots": 1, "camera": "160x120", "speed": 6.1},
                        {"robots": 2, "camera": "160x120", "speed": 3.1}],
            "failures": [{"outcome": "at_large"}, {"outcome": "escaped"}],
            "by_order": {"split": {"0.8": {"in_time": 0.96}}}}
    assert shelf.lookup(data, "results/robots=1,camera=160x120/speed") == 6.1
    assert shelf.lookup(data, "failures/outcome=escaped/#") == 1
    assert shelf.lookup(data, "failures/outcome=lost/#") == 0
    assert shelf.lookup(data, "by_order/split/0.8/in_time") == 0.96
    with pytest.raises(shelf.ShelfError, match="2 elements picked"):
        shelf.lookup(data, "results/robots=1/speed")
    with pytest.raises(shelf.ShelfError, match="no 'median'"):
        shelf.lookup(data, "by_order/split/median")
    assert shelf.lookup(data, "results/2/speed") == 3.1  # an element by number
    with pytest.raises(shelf.ShelfError, match="no element 3"):
        shelf.lookup(data, "results/3/speed")


def test_a_rate_of_runs_shows_as_a_count() -> None:
    figure = shelf.Figure(key="success_rate", of="runs", show="{}/{} trapped")
    assert shelf.render_figure(figure, {"success_rate": 0.95, "runs": 100}) == "95/100 trapped"
