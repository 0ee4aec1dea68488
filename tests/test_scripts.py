"""Every script in scripts/ runs headless, with the short arguments its ``# test-args:`` line
gives (``{tmp}`` becomes a temporary folder). A script without that line fails this test."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).resolve().parent.parent / "scripts").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_runs_headless(script: Path, tmp_path: Path) -> None:
    match = re.search(r"^# test-args:(.*)$", script.read_text(), re.MULTILINE)
    assert match, f"{script.name} has no '# test-args:' line"
    args = match.group(1).replace("{tmp}", str(tmp_path)).split()
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True,
                            text=True, timeout=240, cwd=script.parent.parent,
                            env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                                 "HOME": str(tmp_path)})
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
