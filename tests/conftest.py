"""Shared fixtures. Every test runs under a leak check: a child process, pty,
socket or shared-memory segment that a test creates and leaves behind fails it."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from hil.testing.leaks import descendants, open_descriptors, shm_segments

REPO = Path(__file__).resolve().parent.parent
WORLDS = REPO / "worlds"


def _ours(segment: str) -> bool:
    """Whether a new segment could be this test's: testbed segments carry the pid of the
    process that made them (``hil-PID-...``, ``hil-test-TAG-PID``), so another session's
    concurrent run is not taken for our leak. Unknown names count."""
    if not segment.startswith("hil-"):
        return True
    return str(os.getpid()) in segment.split("-")


@dataclass(frozen=True)
class Resources:
    processes: frozenset[int]
    fds: frozenset[tuple[int, str]]
    shm: frozenset[str]

    @classmethod
    def snapshot(cls) -> Resources:
        return cls(
            frozenset(descendants()),
            frozenset(open_descriptors().items()),
            frozenset(shm_segments()),
        )

    def leaked_since(self, before: Resources) -> list[str]:
        leaks = [f"process {pid}" for pid in sorted(self.processes - before.processes)]
        leaks += [f"fd {fd} -> {target}" for fd, target in sorted(self.fds - before.fds)]
        leaks += [f"shared memory /dev/shm/{name}" for name in sorted(self.shm - before.shm)
                  if _ours(name)]
        return leaks


@pytest.fixture(autouse=True)
def leak_check(request: pytest.FixtureRequest) -> Iterator[None]:
    """Fail a test that leaves processes, ptys, sockets or shm segments behind."""
    if request.node.get_closest_marker("no_leak_check"):
        yield
        return
    before = Resources.snapshot()
    yield
    leaks = Resources.snapshot().leaked_since(before)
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
