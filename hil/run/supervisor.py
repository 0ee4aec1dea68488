"""Supervised child processes: the robot and console processes of a run.

A child is started in its own process group with its stdout and stderr going
to a log file in the run directory. ``start`` returns once the child prints its
readiness line (``READY ...``, which the robot entry point writes once its
devices are open) into that log, or raises with the log's tail if it exits or
stays silent. ``stop`` escalates SIGTERM, a grace period, then SIGKILL, to the whole
group. ``poll`` reports children that died on their own; nothing restarts them
unless a fault schedule or the user says so.

A child also gets SIGTERM from the kernel when its supervisor dies (Linux's
``PR_SET_PDEATHSIG``), so even a ``kill -9`` of the testbed or a benchmark leaves no robot
running on, re-parented to init. (The signal follows the thread that started the child:
start children from a thread that lives as long as they should.)
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import logging
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger(__name__)

READY = "READY"


PR_SET_PDEATHSIG = 1


def exit_with_parent() -> Callable[[], None]:
    """A ``preexec_fn`` that has the child signalled (SIGTERM) when this process dies; if it
    died already, between the fork and now, the child leaves at once."""
    parent = os.getpid()
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True) if sys.platform.startswith(
        "linux") else None

    def in_child() -> None:
        if libc is not None:
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:
            os._exit(1)

    return in_child


class ChildFailed(RuntimeError):
    pass


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes]
    started_wall: float = field(default_factory=time.monotonic)
    ready_line: str = ""
    exit_code: int | None = None
    reported: bool = False
    log_offset: int = 0

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def send_line(self, text: str) -> bool:
        """Write a line to the child's standard input; False if it cannot take it."""
        if self.proc.stdin is None or not self.alive:
            return False
        try:
            self.proc.stdin.write(text.encode() + b"\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            return False
        return True


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


class Supervisor:
    def __init__(self, log_dir: Path, env: dict[str, str] | None = None) -> None:
        self.log_dir = log_dir
        self.env = env
        self.children: dict[str, Child] = {}

    def start(self, name: str, argv: Sequence[str], *, ready_timeout: float = 30.0,
              service: object = None) -> Child:
        """Start ``argv`` as ``name`` and wait for its readiness line.

        ``service`` is called (with no arguments) while waiting, so the testbed keeps
        serving the devices the child opens during its start-up.
        """
        child = self.launch(name, argv)
        try:
            child.ready_line = self._await_ready(child, child.log_offset, ready_timeout,
                                                 service)
        except BaseException:
            self.stop(name)
            raise
        log.info("%s started (pid %d): %s", name, child.pid, child.ready_line)
        return child

    def check_ready(self, child: Child) -> bool:
        """Non-blocking: has ``child`` printed its readiness line? Raises if it died first."""
        if child.ready_line:
            return True
        with open(child.log_path, "rb") as log_file:
            log_file.seek(child.log_offset)
            for line in log_file.read().split(b"\n")[:-1]:
                text = line.decode(errors="replace").strip()
                if text.startswith(READY):
                    child.ready_line = text
                    log.info("%s ready (pid %d): %s", child.name, child.pid, text)
                    return True
        if child.proc.poll() is not None:
            raise ChildFailed(f"{child.name} exited with code {child.proc.returncode} before "
                              f"it was ready; last lines of {child.log_path}:\n"
                              f"{_tail(child.log_path)}")
        return False

    def launch(self, name: str, argv: Sequence[str], *, stdin_pipe: bool = False) -> Child:
        """Start ``argv`` as ``name`` without waiting for readiness (see ``check_ready``).
        With ``stdin_pipe`` the child's standard input is a pipe (``Child.send_line``)."""
        if name in self.children and self.children[name].alive:
            raise ChildFailed(f"{name} is already running")
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        offset = log_path.stat().st_size if log_path.exists() else 0
        with open(log_path, "ab") as log_file:
            proc = subprocess.Popen(list(argv), stdout=log_file, stderr=subprocess.STDOUT,
                                    stdin=subprocess.PIPE if stdin_pipe else subprocess.DEVNULL,
                                    start_new_session=True, env=self.env,
                                    preexec_fn=exit_with_parent())
        child = Child(name, list(argv), log_path, proc, log_offset=offset)
        self.children[name] = child
        return child

    def wait_ready(self, child: Child, timeout: float = 30.0) -> str:
        """Block until a ``launch``ed child is ready (its readiness line); raises as ``start``."""
        if not child.ready_line:
            child.ready_line = self._await_ready(child, child.log_offset, timeout, None)
        return child.ready_line

    def _await_ready(self, child: Child, offset: int, timeout: float, service: object) -> str:
        deadline = time.monotonic() + timeout
        with open(child.log_path, "rb") as log_file:
            log_file.seek(offset)
            pending = b""
            while time.monotonic() < deadline:
                if callable(service):
                    service()
                chunk = log_file.read()
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    text = line.decode(errors="replace").strip()
                    if text.startswith(READY):
                        return text
                if child.proc.poll() is not None and not chunk:
                    break
                if not chunk:
                    time.sleep(0.005)
        code = child.proc.poll()
        why = f"exited with code {code}" if code is not None else f"not ready in {timeout:g} s"
        raise ChildFailed(f"{child.name} {why}; last lines of {child.log_path}:\n"
                          f"{_tail(child.log_path)}")

    def poll(self) -> list[Child]:
        """Children that exited since the last poll (each reported once)."""
        died = []
        for child in self.children.values():
            code = child.proc.poll()
            if code is not None and not child.reported:
                child.exit_code = code
                child.reported = True
                died.append(child)
                log.warning("%s (pid %d) exited with code %s", child.name, child.pid, code)
        return died

    def signal(self, name: str, sig: int) -> None:
        child = self.children[name]
        if child.alive:
            os.killpg(child.pid, sig)

    def stop(self, name: str, grace: float = 3.0) -> int | None:
        """SIGTERM, wait ``grace``, then SIGKILL the child's process group."""
        child = self.children.get(name)
        if child is None:
            return None
        if child.alive:
            try:
                os.killpg(child.pid, signal.SIGCONT)  # a stopped child cannot handle TERM
                os.killpg(child.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                child.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                log.warning("%s ignored SIGTERM for %.1f s: SIGKILL", name, grace)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(child.pid, signal.SIGKILL)
                child.proc.wait()
        # The group may hold grandchildren: make sure none outlive the child.
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(child.pid, signal.SIGKILL)
        if child.proc.stdin is not None:
            with contextlib.suppress(OSError):
                child.proc.stdin.close()
        child.exit_code = child.proc.returncode
        child.reported = True
        return child.exit_code

    def stop_all(self, grace: float = 3.0) -> None:
        for name in list(self.children):
            self.stop(name, grace)
