"""The leak check's attribution of shared-memory segments: a segment is the test's only if
its own process tree made or holds it. A process outside the tree (started so that it is no
descendant: a launcher starts it in a new session and exits) may make, hold and leave
segments beside a test without failing it; a segment the test, or a child of it, makes
and leaves is still reported, and so is one it holds after unlinking it.

Each test looks with its own ``SegmentWatch`` at moments it chooses (``poll``), so nothing
waits on the watch's thread."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import subprocess
import sys
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing import shared_memory

import psutil

from hil.testing.leaks import SHM, SegmentWatch, descendants

GUARD = 20.0
# Starts argv[1] as a program in a new session and exits: its child is reparented away
# from the test, outside its tree, yet keeps the test's pipes as stdin and stdout.
LAUNCH = ("import subprocess, sys\n"
          "subprocess.Popen([sys.executable, '-c', sys.argv[1], *sys.argv[2:]],"
          " start_new_session=True)\n")
# Makes a multiprocessing semaphore (sem.mp-..., as Dask's workers do) and holds it until
# its stdin closes; its exit unlinks it.
HOLD_SEMAPHORE = ("import multiprocessing, os, sys\n"
                  "lock = multiprocessing.get_context('spawn').Lock()\n"
                  "print(os.getpid(), 'sem.' + lock._semlock.name.lstrip('/'), flush=True)\n"
                  "sys.stdin.read()\n")
# Makes /dev/shm/NAME, holds it open until its stdin closes, and leaves it behind.
LEAVE_FILE = ("import os, sys\n"
              "fd = os.open('/dev/shm/' + sys.argv[1], os.O_CREAT | os.O_RDWR, 0o600)\n"
              "print(os.getpid(), sys.argv[1], flush=True)\n"
              "sys.stdin.read()\n")


@dataclass
class Outsider:
    pid: int
    segment: str
    launcher: subprocess.Popen[str]

    def finish(self) -> None:
        """Let it exit (its stdin closes) and wait until it has."""
        assert self.launcher.stdin is not None and self.launcher.stdout is not None
        self.launcher.stdin.close()
        self.launcher.stdout.close()
        with contextlib.suppress(psutil.NoSuchProcess):
            psutil.Process(self.pid).wait(timeout=GUARD)


@contextlib.contextmanager
def outsider(program: str, *args: str) -> Iterator[Outsider]:
    """A process outside the test's tree running ``program``, once it has said its pid and
    the segment it made; let exit (and waited for) on the way out."""
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCH, program, *args],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert launcher.wait(timeout=GUARD) == 0
    assert launcher.stdout is not None
    pid, segment = launcher.stdout.readline().split()
    found = Outsider(int(pid), segment, launcher)
    try:
        assert found.pid not in descendants()
        yield found
    finally:
        found.finish()


def unlink(segment: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(SHM + segment)


def test_a_semaphore_an_outsider_makes_and_holds_is_not_the_tests() -> None:
    watch = SegmentWatch().start(thread=False)
    with outsider(HOLD_SEMAPHORE) as other:
        watch.poll()
        assert other.segment in os.listdir(SHM)
        assert watch.leaked() == []


def test_a_segment_an_outsider_leaves_behind_is_not_the_tests() -> None:
    segment = f"leaktest-{uuid.uuid4().hex}"
    watch = SegmentWatch().start(thread=False)
    try:
        with outsider(LEAVE_FILE, segment) as other:
            watch.poll()  # seen while its maker holds it
        assert not psutil.pid_exists(other.pid)
        assert segment in os.listdir(SHM)
        assert watch.leaked() == []
    finally:
        unlink(segment)


def test_a_segment_the_test_makes_and_leaves_is_reported() -> None:
    watch = SegmentWatch().start(thread=False)
    made = shared_memory.SharedMemory(create=True, size=64)
    try:
        watch.poll()
        made.close()
        assert watch.leaked() == [f"shared memory {SHM}{made.name}"
                                  f" (held by pid {os.getpid()})"]
    finally:
        made.unlink()


def test_a_segment_made_and_left_before_the_watch_looked_is_still_reported() -> None:
    watch = SegmentWatch().start(thread=False)
    made = shared_memory.SharedMemory(create=True, size=64)
    made.close()  # its maker no longer holds it when the watch first looks
    try:
        leaked = watch.leaked()
        assert leaked == [f"shared memory {SHM}{made.name} (made while the test ran;"
                          " nobody alive holds it or is named by it)"]
    finally:
        made.unlink()


def test_a_segment_a_child_leaves_behind_is_reported() -> None:
    segment = f"leaktest-{uuid.uuid4().hex}"
    watch = SegmentWatch().start(thread=False)
    try:
        subprocess.run([sys.executable, "-c", LEAVE_FILE, segment], check=True,
                       stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, timeout=GUARD)
        assert [line.split(" (")[0] for line in watch.leaked()] == [
            f"shared memory {SHM}{segment}"]
    finally:
        unlink(segment)


def test_a_semaphore_the_test_holds_is_found_by_its_inode() -> None:
    """Its maker maps it under the temporary name sem_open made it as, since unlinked."""
    watch = SegmentWatch().start(thread=False)
    lock = multiprocessing.get_context("spawn").Lock()
    try:
        segment = "sem." + lock._semlock.name.lstrip("/")  # type: ignore[attr-defined]
        assert watch.leaked() == [f"shared memory {SHM}{segment} (held by pid {os.getpid()})"]
    finally:
        del lock  # its finalizer unlinks it


def test_a_segment_the_test_unlinks_but_still_holds_is_reported() -> None:
    watch = SegmentWatch().start(thread=False)
    made = shared_memory.SharedMemory(create=True, size=64)
    made.unlink()
    try:
        assert watch.leaked() == [f"shared memory {SHM}{made.name} (deleted)"
                                  " still held by the test process"]
    finally:
        made.close()
