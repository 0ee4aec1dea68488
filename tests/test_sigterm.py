"""SIGTERM to any long-running command, mid-run, leaves nothing behind: not one process it
started (checked by pid, so a child re-parented to init is caught too), no shared-memory
segment, no run-time socket or pid file. Each command is started for far longer than the
test, and killed once it says it is under way (a line it prints, never a sleep)."""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from hil.run.record import read_record
from hil.testing.leaks import descendants, orphaned_segments, processes_naming, shm_segments
from hil.testing.net import free_udp_port

ROOT = Path(__file__).resolve().parent.parent
WORLD = str(ROOT / "worlds" / "nu-3west.toml")

# (name, argv after the program, the line that says it is under way, exit statuses accepted)
COMMANDS = [
    ("hil run", ["hil.cli", "run", "--task", "find green", "--duration", "600", "--runs",
                 "{tmp}"], "run directory:", {143}),
    ("hil bench peer", ["hil.cli", "bench", "peer", "--robots", "3", "--seconds", "600"],
     "3 peers up", {143}),
    # A campaign of 3 runs: the first alone, then Dask's workers; stopped on Dask.
    ("hil bench tasks", ["hil.cli", "bench", "tasks", "--runs", "3", "--robots", "1",
                         "--duration", "4", "--camera", "64x48"], "worker(s)", {143}),
    ("hil base serve", ["hil.cli", "base", "serve", "--world", WORLD, "--robots", "1",
                        "--run-dir", "{tmp}/base"], '"tty":', {0}),
    ("hil view", ["hil.cli", "view", WORLD, "--seconds", "600"], "viewer: http", {0}),
    ("hivemind console", ["hivemind.cli", "console", "--net", "udp-broadcast://127.255.255.255:"
                          "{port}", "--db", "{tmp}/console.db", "--http", "127.0.0.1:0"],
     "READY console", {0}),
]


def _wait_for_line(proc: subprocess.Popen[bytes], text: str, timeout: float = 120.0) -> str:
    """Read the child's merged output until a line contains ``text`` (a hang guard only)."""
    assert proc.stdout is not None
    seen: list[str] = []
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout
        buffer = b""
        while time.monotonic() < deadline:
            if not sel.select(deadline - time.monotonic()):
                break
            chunk = os.read(proc.stdout.fileno(), 65536)
            if not chunk:
                break
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                seen.append(line.decode(errors="replace"))
                if text in seen[-1]:
                    return seen[-1]
    raise AssertionError(f"never printed {text!r}; it printed:\n" + "\n".join(seen[-20:]))


def _still_running(pids: set[int], grace: float = 10.0) -> list[str]:
    """Those of ``pids`` still running after ``grace`` s: a helper such as multiprocessing's
    resource tracker leaves a moment after its robot, a leaked process never does."""
    procs = []
    for pid in pids:
        try:
            procs.append(psutil.Process(pid))
        except psutil.NoSuchProcess:
            continue
    _, alive = psutil.wait_procs(procs, timeout=grace)
    running = []
    for proc in alive:
        try:
            if proc.status() != psutil.STATUS_ZOMBIE:
                running.append(f"{proc.pid} {' '.join(proc.cmdline()[:4])}")
        except psutil.NoSuchProcess:
            continue
    return running


@pytest.mark.parametrize(("name", "argv", "under_way", "statuses"), COMMANDS,
                         ids=[c[0] for c in COMMANDS])
def test_sigterm_mid_run_leaves_nothing(tmp_path: Path, name: str, argv: list[str],
                                        under_way: str, statuses: set[int]) -> None:
    shm_before = shm_segments()
    words = [w.format(tmp=tmp_path, port=free_udp_port()) for w in argv]
    proc = subprocess.Popen([sys.executable, "-m", *words], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    try:
        _wait_for_line(proc, under_way)
        started = descendants(proc.pid)
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[0].decode(errors="replace")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode in statuses, rest
    assert "Traceback" not in rest, rest
    assert not [line for line in rest.splitlines() if "distributed." in line], rest
    alive = _still_running(started)
    assert not alive, f"{name} left processes {alive}"
    assert not processes_naming(str(tmp_path)), f"{name} left processes naming its folder"
    left = orphaned_segments(shm_before)
    assert not left, f"{name} left shared memory {left}"
    leftovers = [p.name for p in tmp_path.rglob("*") if p.suffix in (".sock", ".pid")
                 or p.name.endswith("-journal")]
    assert not leftovers, f"{name} left {leftovers}"
    for record in tmp_path.glob("*/record.sqlite"):  # a judged run says it was stopped
        ((task, verdict),) = read_record(record)["verdicts"]
        assert (task, verdict["outcome"], verdict["stopped_by"]) == ("find", "stopped",
                                                                     "SIGTERM")
        assert verdict["success"] is False
