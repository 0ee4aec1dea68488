"""Shared fixtures. Every test runs under a leak check: a child process, pty,
socket or shared-memory segment that a test creates and leaves behind fails it. Each is
the test's only if its process tree made it: processes are its descendants, ptys and
sockets its own descriptors, segments those ``SegmentWatch`` attributes to its tree (a
campaign's semaphores beside it are not its leak)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from hil.testing.leaks import SegmentWatch, descendants, open_descriptors

REPO = Path(__file__).resolve().parent.parent
WORLDS = REPO / "worlds"


@dataclass(frozen=True)
class Resources:
    processes: frozenset[int]
    fds: frozenset[tuple[int, str]]

    @classmethod
    def snapshot(cls) -> Resources:
        return cls(frozenset(descendants()), frozenset(open_descriptors().items()))

    def leaked_since(self, before: Resources) -> list[str]:
        leaks = [f"process {pid}" for pid in sorted(self.processes - before.processes)]
        leaks += [f"fd {fd} -> {target}" for fd, target in sorted(self.fds - before.fds)]
        return leaks


@pytest.fixture(autouse=True)
def leak_check(request: pytest.FixtureRequest) -> Iterator[None]:
    """Fail a test that leaves processes, ptys, sockets or shm segments behind."""
    if request.node.get_closest_marker("no_leak_check"):
        yield
        return
    before = Resources.snapshot()
    segments = SegmentWatch().start()
    try:
        yield
    finally:
        segments.stop()
    leaks = Resources.snapshot().leaked_since(before) + segments.leaked()
    if leaks:
        pytest.fail("test leaked resources:\n  " + "\n  ".join(leaks), pytrace=False)


@pytest.fixture(autouse=True, scope="session")
def robot_state_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Robots and consoles started by tests keep their incarnation counters here, not in
    the home folder (children inherit the variable)."""
    from hivemind.peer.incarnation import STATE_ENV

    folder = tmp_path_factory.mktemp("robot-state")
    previous = os.environ.get(STATE_ENV)
    os.environ[STATE_ENV] = str(folder)
    yield folder
    if previous is None:
        os.environ.pop(STATE_ENV, None)
    else:
        os.environ[STATE_ENV] = previous


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "no_leak_check: skip the resource leak check")
    # multiprocessing's resource tracker is a long-lived helper process started on first use
    # of shared memory: start it now so it is not taken for a test's leak.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
