"""Supervised children: readiness, crash reports, SIGTERM -> grace -> SIGKILL."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from hil.run.supervisor import ChildFailed, Supervisor

READY_THEN_WAIT = "import sys, time; print('READY devices open', flush=True); time.sleep(60)"
IGNORES_TERM = ("import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
                "print('READY', flush=True); time.sleep(60)")


def test_start_returns_once_ready_and_stop_terminates(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path)
    child = sup.start("robot1", [sys.executable, "-c", READY_THEN_WAIT])
    assert child.ready_line == "READY devices open" and child.alive
    assert sup.stop("robot1") == -signal.SIGTERM
    assert not child.alive


def test_a_child_that_ignores_sigterm_is_killed_after_the_grace(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path)
    sup.start("stubborn", [sys.executable, "-c", IGNORES_TERM])
    started = time.monotonic()
    assert sup.stop("stubborn", grace=0.5) == -signal.SIGKILL
    assert time.monotonic() - started < 5


def test_a_child_that_dies_during_start_up_is_reported_with_its_log(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path)
    with pytest.raises(ChildFailed, match=r"(?s)broken exited with code 3.*no base at /dev/x"):
        sup.start("broken", [sys.executable, "-c",
                             "import sys; print('no base at /dev/x', file=sys.stderr); "
                             "sys.exit(3)"])


def test_silent_child_times_out(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path)
    with pytest.raises(ChildFailed, match="not ready in 0.5 s"):
        sup.start("mute", [sys.executable, "-c", "import time; time.sleep(60)"],
                  ready_timeout=0.5)
    assert not sup.children["mute"].alive


def test_poll_reports_a_crash_once(tmp_path: Path) -> None:
    sup = Supervisor(tmp_path)
    child = sup.start("robot2", [sys.executable, "-c", READY_THEN_WAIT])
    assert sup.poll() == []
    sup.signal("robot2", signal.SIGKILL)
    child.proc.wait(timeout=10)
    died = sup.poll()
    assert [c.name for c in died] == ["robot2"] and died[0].exit_code == -signal.SIGKILL
    assert sup.poll() == []
    sup.stop_all()
