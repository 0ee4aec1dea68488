"""hivemind/ is robot code: it must not import the testbed, the emulator or pybullet, and its
timers go through the clock interface (sim time depends on it)."""

from __future__ import annotations

import ast
from pathlib import Path

HIVEMIND = Path(__file__).resolve().parent.parent / "hivemind"
FORBIDDEN = {"hil", "firmware_emu", "pybullet", "pybullet_data"}
CLOCK_MODULE = HIVEMIND / "drivers" / "clock.py"
# Timers. (perf_counter is allowed: benchmarks measure CPU cost with it, no timer reads it.)
TIMERS = {"time", "monotonic", "sleep", "time_ns", "monotonic_ns"}


def imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


def test_hivemind_never_imports_the_testbed() -> None:
    offenders = {str(p.relative_to(HIVEMIND)): sorted(imported_roots(p) & FORBIDDEN)
                 for p in HIVEMIND.rglob("*.py") if imported_roots(p) & FORBIDDEN}
    assert offenders == {}


def test_hivemind_timers_use_the_clock_interface() -> None:
    offenders = []
    for path in HIVEMIND.rglob("*.py"):
        if path == CLOCK_MODULE:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id == "time"
                    and node.attr in TIMERS):
                offenders.append(f"{path.relative_to(HIVEMIND)}:{node.lineno} time.{node.attr}")
            elif isinstance(node, ast.ImportFrom) and node.module == "time":
                offenders += [f"{path.relative_to(HIVEMIND)}:{node.lineno} from time import "
                              f"{a.name}" for a in node.names if a.name in TIMERS]
    assert offenders == []
