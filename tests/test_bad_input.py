"""Every bad input a newcomer may type gets one clear line on stderr and exit status 2: no
traceback, and nothing half-made left behind in the working folder. (``hil`` commands, and
``hivemind`` ones where the first word says so.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

WORLD = str(Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml")

BAD = [
    (["run", "--robots", "0"], "--robots must be 1 to 64, got 0"),
    (["run", "--robots", "-2"], "--robots must be 1 to 64, got -2"),
    (["run", "--robots", "1000"], "--robots must be 1 to 64, got 1000"),
    (["run", "--robots", "two"], "--robots must be a whole number"),
    (["run", "--task", ""], "--task must not be empty"),
    (["run", "--duration", "-5"], "--duration must be 0 or more seconds, got -5"),
    (["run", "--duration", "nan"], "--duration must be 0 or more seconds"),
    (["run", "--camera", "0x0"], "--camera must be 16x12 to 1280x960, got 0x0"),
    (["run", "--camera", "big"], "--camera must be WIDTHxHEIGHT"),
    (["run", "--speed", "-1"], "--speed must be a number above 0"),
    (["run", "--render-workers", "-1"], "--render-workers must be 0 to 64, got -1"),
    (["run", "--camera-fps", "25"], "camera fps 25: with 240 Hz physics it must be one of 1, 2,"),
    (["run", "--camera-fps", "ten"], "camera fps must be a whole number, got 'ten'"),
    (["report", "runs/nope"], "no run record at runs/nope"),
    (["replay", "runs/nope"], "no run record at runs/nope"),
    (["report", "notes.txt"], "notes.txt is not a run record"),
    (["view", "--attach", "runs/nope"], "runs/nope is not a run directory"),
    (["world", "generate", "office", "--rows", "0"], "--rows must be 1 to 20, got 0"),
    (["world", "generate", "office", "--spacing", "0.5"], "must exceed the corridor width"),
    (["world", "generate", "loop", "--landmarks", "99"], "--landmarks must be 2 to 40"),
    (["world", "generate", "office", "-o", "/nonexistent/x.toml"], "no folder /nonexistent"),
    (["fault", "crash", "robot1", "--reboot-after", "-5"], "--reboot-after must be 0 or more"),
    (["fault", "loss", "--p", "7"], "--p must be 0 to 1, got 7"),
    (["hivemind", "robot", "--id", "0", "--base", "/dev/null"], "--id must be 1 to 65535 (0 is"),
    (["base", "serve", "--world", WORLD, "--robots", "0"], "--robots must be 1 to 64, got 0"),
    (["base", "serve", "--world", WORLD, "--watchdog", "-1"],
     "--watchdog must be 0 or more seconds, got -1"),
    (["base", "serve", "--world", WORLD, "--tty-mode", "999"], "--tty-mode must be octal"),
    (["base", "serve", "--world", WORLD, "--profile", "gazebo"], "invalid choice: 'gazebo'"),
]


@pytest.mark.parametrize(("argv", "says"), BAD,
                         ids=[" ".join(a).replace(WORLD, "W") for a, _ in BAD])
def test_bad_input_is_one_clear_line_and_exit_2(tmp_path: Path, argv: list[str],
                                                says: str) -> None:
    (tmp_path / "notes.txt").write_text("not a record\n")
    before = set(tmp_path.iterdir())
    program = ["hivemind.cli", *argv[1:]] if argv[0] == "hivemind" else ["hil.cli", *argv]
    out = subprocess.run([sys.executable, "-m", *program], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    lines = [line for line in out.stderr.splitlines()
             if line.strip() and not line.startswith(("pybullet build time", "usage:", "  "))]
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr
    assert len(lines) == 1 and says in lines[0], out.stderr
    assert set(tmp_path.iterdir()) == before  # nothing half-made


def test_a_closed_pipe_is_no_traceback(tmp_path: Path) -> None:
    world = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"
    hil = subprocess.Popen([sys.executable, "-m", "hil.cli", "world", "check", str(world)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert hil.stdout is not None and hil.stderr is not None
    hil.stdout.close()  # as '| head' does once it has its lines
    err = hil.stderr.read().decode()
    hil.stderr.close()
    assert hil.wait(timeout=120) in (0, 141) and "Traceback" not in err
