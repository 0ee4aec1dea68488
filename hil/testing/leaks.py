"""What a process holds of the operating system that a run or a test must give back: child
processes, ptys and sockets, shared-memory segments. The leak-check fixture of the test suite
and the benchmarks' leftover counts read them here (processes through psutil)."""

from __future__ import annotations

import contextlib
import os
import subprocess
from collections.abc import Iterator
from typing import Any

import psutil


def descendants(pid: int | None = None) -> set[int]:
    """Live descendants of ``pid`` (default: this process), zombies excluded."""
    try:
        children = psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return set()
    found = set()
    for child in children:
        try:
            if child.status() != psutil.STATUS_ZOMBIE:
                found.add(child.pid)
        except psutil.NoSuchProcess:
            continue
    return found


def processes_naming(text: str) -> list[int]:
    """Pids of live processes whose command line contains ``text`` (e.g. a run directory):
    how a run's leftovers are found, whoever started them."""
    found = []
    for proc in psutil.process_iter(["cmdline"]):
        cmdline = proc.info.get("cmdline") or []
        if any(text in part for part in cmdline):
            found.append(proc.pid)
    return found


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used (0 once it is gone)."""
    try:
        times = psutil.Process(pid).cpu_times()
    except psutil.NoSuchProcess:
        return 0.0
    return float(times.user + times.system)


def open_descriptors() -> dict[int, str]:
    """This process's open ptys and sockets: descriptor -> what it points at. (psutil lists
    regular files and connections, not ptys, so this reads the descriptor links.)"""
    kinds: dict[int, str] = {}
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith(("/dev/pts/", "/dev/ptmx", "socket:")):
            kinds[int(fd)] = target
    return kinds


def shm_segments() -> set[str]:
    """Names of the shared-memory segments on this machine."""
    try:
        return set(os.listdir("/dev/shm"))
    except FileNotFoundError:
        return set()


def orphaned_segments(before: set[str]) -> list[str]:
    """Segments made since ``before`` whose makers are all gone: left behind. A segment's
    name carries the pid of the process that made it (``hil-PID-cam1``, ``sem.mp-...`` has
    none); one whose maker still runs is another session's, in use, not a leak."""
    def makers(name: str) -> list[int]:
        return [int(part) for part in name.replace(".", "-").split("-") if part.isdigit()]

    return sorted(name for name in shm_segments() - before
                  if not any(psutil.pid_exists(pid) for pid in makers(name)))


def memory_mb(pid: int) -> dict[str, float]:
    """A process's resident memory, the part of it no other process shares (USS: what one
    more such process costs the machine) and its proportional share (PSS), MB; zeros once
    it is gone."""
    try:
        info = psutil.Process(pid).memory_full_info()
    except psutil.Error:
        return {"rss": 0.0, "uss": 0.0, "pss": 0.0}
    return {"rss": info.rss / 2**20, "uss": info.uss / 2**20,
            "pss": getattr(info, "pss", info.uss) / 2**20}


@contextlib.contextmanager
def reaped(proc: subprocess.Popen[Any]) -> Iterator[subprocess.Popen[Any]]:
    """A child a test started, killed and waited for on the way out if it is still running
    (the test failed before it stopped it): nothing is left behind either way."""
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
