"""One exit-code table for every command (``hivemind.exit_codes``, the README's "Exit status"),
checked on the real commands as a user runs them: a bad speed, camera, world, scenario or
task is exit 2 and one line ``PROG COMMAND: message`` naming the path as it was typed, from
``hil run`` and every bench alike, never a traceback and never a run started."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from hil.campaign.spec import parse_campaign
from hil.run.options import parse_speed
from hivemind.exit_codes import ExitCode
from hivemind.worldfile import WorldError

REPO = Path(__file__).resolve().parent.parent
BAD_WORLD = '[[landmark]]\nname = "a"\nx = 0\ny = 0\n\n[[corridor]]\nfrom = "a"\nto = "b"\n'
TWO_PROBLEMS = BAD_WORLD + '\n[[corridor]]\nfrom = "a"\nto = "c"\n'
BAD_WORLD_SAYS = "bad.toml:8: corridor[0].to: unknown landmark 'b'"


def command(tmp_path: Path, argv: list[str]) -> subprocess.CompletedProcess[str]:
    """``hil ARGV`` (or ``hivemind ARGV[1:]``) in ``tmp_path``, where bad.toml is a bad world."""
    (tmp_path / "bad.toml").write_text(BAD_WORLD)
    (tmp_path / "bad2.toml").write_text(TWO_PROBLEMS)
    program = ["hivemind.cli", *argv[1:]] if argv[0] == "hivemind" else ["hil.cli", *argv]
    return subprocess.run([sys.executable, "-m", *program], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)


def said(stderr: str) -> list[str]:
    """What stderr says, less argparse's usage (pybullet's banner is never printed)."""
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith(
        ("usage:", "  "))]


SPEEDS = ["fast", "0", "-1", "nan"]
SPEED_TAKERS = [["run"], ["bench", "team"], ["bench", "tasks"]]


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("prog", SPEED_TAKERS, ids=" ".join)
def test_a_bad_speed_is_one_line_and_exit_2_from_run_and_each_bench(
        tmp_path: Path, prog: list[str], speed: str) -> None:
    out = command(tmp_path, [*prog, "--speed", speed])
    assert out.returncode == ExitCode.BAD_INPUT == 2, out.stderr
    assert "Traceback" not in out.stderr
    assert said(out.stderr) == [
        f"hil {' '.join(prog)}: error: argument --speed: --speed must be a number above 0 "
        f"(sim seconds per wall second, 1 = real time) or 'max', got {speed!r}"]
    assert not (tmp_path / "runs").exists()  # refused before anything started


CAMERA_TAKERS = [["run"], ["bench", "team"], ["bench", "tasks"], ["bench", "sim"],
                 ["bench", "perception"], ["bench", "faults"]]


@pytest.mark.parametrize("prog", CAMERA_TAKERS, ids=" ".join)
def test_a_bad_camera_size_is_one_line_and_exit_2(tmp_path: Path, prog: list[str]) -> None:
    out = command(tmp_path, [*prog, "--camera", "160by120"])
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert said(out.stderr) == [f"hil {' '.join(prog)}: error: argument --camera: --camera must "
                                "be WIDTHxHEIGHT, e.g. 160x120, got '160by120'"]


WORLD_TAKERS = [["world", "check", "W"], ["world", "render", "W", "--png", "map.png"],
                ["view", "W", "--static", "scene.html"], ["demo", "W"], ["run", "--world", "W"],
                ["run", "--world", "W", "--task", "find green"],
                ["base", "serve", "--world", "W"], ["bench", "sim", "--world", "W"],
                ["bench", "team", "--world", "W"], ["bench", "tasks", "--world", "W"],
                ["bench", "perception", "--world", "W"],
                ["bench", "base-latency", "--world", "W"]]


def _prog(argv: list[str]) -> str:
    """The command's name as its messages begin: ``hil run``, ``hil bench team``."""
    words = 2 if argv[0] in ("world", "base", "bench") else 1
    return "hil " + " ".join(argv[:words])


@pytest.mark.parametrize("argv", WORLD_TAKERS, ids=" ".join)
def test_a_bad_world_is_exit_2_from_every_command_naming_it_as_typed(
        tmp_path: Path, argv: list[str]) -> None:
    out = command(tmp_path, ["bad.toml" if a == "W" else a for a in argv])
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert said(out.stderr) == [f"{_prog(argv)}: {BAD_WORLD_SAYS}"]
    assert str(tmp_path) not in out.stderr  # the path as typed, not resolved
    assert not (tmp_path / "runs").exists() and not (tmp_path / "map.png").exists()


@pytest.mark.parametrize("argv", [WORLD_TAKERS[0], WORLD_TAKERS[4], WORLD_TAKERS[7]],
                         ids=" ".join)
def test_a_world_with_several_problems_lists_each_then_one_line(
        tmp_path: Path, argv: list[str]) -> None:
    out = command(tmp_path, ["bad2.toml" if a == "W" else a for a in argv])
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert said(out.stderr) == ["bad2.toml:8: corridor[0].to: unknown landmark 'b'",
                                "bad2.toml:12: corridor[1].to: unknown landmark 'c'",
                                f"{_prog(argv)}: bad2.toml: 2 problems"]


@pytest.mark.parametrize(("argv", "says"), [
    (["run", "nope.toml"], "hil run: nope.toml: cannot read: No such file or directory"),
    (["run", "--world", "nope.toml"],
     "hil run: nope.toml: cannot read: No such file or directory"),
    (["bench", "team", "--world", "nope.toml"],
     "hil bench team: nope.toml: cannot read: No such file or directory"),
    (["bench", "faults", "--scenario", "nope.toml"],
     "hil bench faults: nope.toml: cannot read: No such file or directory"),
    (["campaign", "nope.toml"], "hil campaign: nope.toml: cannot read: No such file or directory"),
    (["run", "--task", "dance"], "hil run: 'dance': I don't know the word \"dance\""),
    (["bench", "team", "--task", "dance"], "hil bench team: 'dance': I don't know the word"),
    (["bench", "tasks", "--task", "dance"], "hil bench tasks: 'dance': I don't know the word"),
    (["bench", "tasks", "--worlds", "nope-*.toml"],
     "hil bench tasks: no world files match 'nope-*.toml'"),
    (["bench", "team", "--robots", "1,0"], "--robots must be 1 to 64, got 0"),
    (["bench", "sim", "--seconds", "0"], "--seconds must be more than 0 seconds, got 0"),
    (["bench", "faults", "--crash-window", "9"], "--crash-window wants A,B (sim seconds)"),
    (["fault", "crash", "robot1", "--runs", "runs"],
     "hil fault: no live run (start one with 'hil run')"),
    (["fault", "crash", "robot1", "--run", "elsewhere"],
     "hil fault: elsewhere is not a run directory (no devices.json)"),
    (["view", "--attach", "--runs", "runs"], "hil view: no live run (start one with 'hil run')"),
    (["view", "--rate", "0"], "--rate must be more than 0, got 0"),
    (["replay", "--speed", "0", "nope"], "--speed must be more than 0, got 0"),
    (["replay", "nope"], "no run record at nope"),
    (["hivemind", "console"], "hivemind console: --net URL is required"),
    (["hivemind", "rules", "check", "nope.rules"],
     "hivemind rules check: nope.rules: No such file or directory"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, argv: list[str], says: str) -> None:
    out = command(tmp_path, argv)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    lines = said(out.stderr)
    assert len(lines) == 1 and says in lines[0], out.stderr
    assert not (tmp_path / "runs").exists()


def test_a_scenario_is_held_to_the_speeds_the_command_line_is(tmp_path: Path) -> None:
    world = REPO / "worlds" / "nu-3west.toml"
    (tmp_path / "sc.toml").write_text(f'[scenario]\nworld = "{world}"\nspeed = 0\n')
    out = command(tmp_path, ["run", "sc.toml"])
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert said(out.stderr) == ["hil run: sc.toml:3: scenario.speed: speed must be a number "
                                "above 0 (sim seconds per wall second, 1 = real time) or "
                                "'max', got 0"]


def test_a_judged_run_that_fails_exits_3(tmp_path: Path) -> None:
    # Two sim seconds are too few to find anything: the team fails, and says so by status.
    out = command(tmp_path, ["run", "--task", "find green", "--duration", "2", "--camera",
                             "80x60", "--render-workers", "0", "--runs", "runs"])
    assert out.returncode == ExitCode.TEAM_FAILED == 3, out.stderr[-2000:]
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("value", ["fast", 0, -1, float("nan"), float("inf"), True, None])
def test_scenarios_and_campaigns_refuse_the_speeds_the_command_line_does(value: object) -> None:
    with pytest.raises(ValueError, match="must be a number above 0"):
        parse_speed(value)
    assert parse_speed("max") is None and parse_speed(2) == parse_speed("2") == 2.0


def test_a_campaign_camera_is_checked_where_it_is_written() -> None:
    text = ('[campaign]\ncamera = "big"\n[matrix]\nworlds = ["worlds/nu-3west.toml"]\n'
            'tasks = ["find green"]\n')
    with pytest.raises(WorldError) as caught:
        parse_campaign(text, str(REPO / "c.toml"))
    assert any(re.search(r"c\.toml:2: campaign\.camera: must be WIDTHxHEIGHT", p)
               for p in caught.value.problems), caught.value.problems


def test_the_readme_table_is_the_code_table() -> None:
    readme = (REPO / "README.md").read_text()
    section = readme.split("### Exit status", 1)[1].split("\n\n", 2)[2]
    rows = re.findall(r"^\| (\d+) \| `(\w+)` \|", section, flags=re.MULTILINE)
    assert [(int(code), name) for code, name in rows] == [(c.value, c.name) for c in ExitCode]
