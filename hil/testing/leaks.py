"""What a process holds of the operating system that a run or a test must give back: child
processes, ptys and sockets, shared-memory segments. The leak-check fixture of the test suite
and the benchmarks' leftover counts read them here (processes through psutil)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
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


SHM = "/dev/shm/"


def shm_inodes() -> dict[str, int]:
    """The segments on this machine, name -> inode. The inode is a segment's identity: a
    semaphore's maker maps it under a temporary name it has since unlinked (glibc's
    sem_open creates ``sem.XXXXXX``, maps it, then links it as ``sem.mp-...``)."""
    found = {}
    for name in shm_segments():
        with contextlib.suppress(OSError):
            found[name] = os.stat(SHM + name).st_ino
    return found


def held_segments(pid: int) -> dict[int, str]:
    """The /dev/shm files a process maps or has open: inode -> the path it holds (with
    `` (deleted)`` once unlinked). Empty for a process that is gone or not ours to read."""
    held: dict[int, str] = {}
    text = ""
    with contextlib.suppress(OSError), open(f"/proc/{pid}/maps") as maps:
        text = maps.read()  # a browser's maps run to thousands of lines: search, then split
    if SHM in text:
        for line in text.splitlines():
            fields = line.split(maxsplit=5)
            if len(fields) == 6 and fields[5].startswith(SHM):
                held[int(fields[4])] = fields[5]
    with contextlib.suppress(OSError):
        for fd in os.listdir(f"/proc/{pid}/fd"):
            with contextlib.suppress(OSError):
                link = f"/proc/{pid}/fd/{fd}"
                target = os.readlink(link)
                if target.startswith(SHM):
                    held[os.stat(link).st_ino] = target
    return held


def segment_holders(inodes: set[int], pids: Iterable[int]) -> dict[int, int]:
    """A process among ``pids`` that holds each of ``inodes`` (inode -> pid; absent: none
    does); it stops reading processes once each has one."""
    holders: dict[int, int] = {}
    for pid in pids:
        if len(holders) == len(inodes):
            break
        for inode in inodes & held_segments(pid).keys():
            holders.setdefault(inode, pid)
    return holders


def named_pids(segment: str) -> list[int]:
    """The pids a testbed segment's name carries (``hil-PID-cam1``, ``hil-test-TAG-PID``);
    none for another's names (``sem.mp-`` names are random)."""
    if not segment.startswith("hil-"):
        return []
    return [int(part) for part in segment.split("-") if part.isdigit()]


@dataclass
class SegmentOwner:
    """Whose a segment is: "ours" (the watched tree's), "theirs" (a process outside it) or
    "unknown" (nobody alive holds it and its name names nobody alive), and why."""

    whose: str
    why: str


def attribute(segments: dict[str, int], tree: set[int]) -> dict[int, SegmentOwner]:
    """Whose each segment (name -> inode) is now: held (mapped or open) by the tree or
    named for one of its processes is ours; named for, or held only by, a live process
    outside it is theirs. The processes outside are read once for all, and only for the
    segments nothing else settles."""
    owners: dict[int, SegmentOwner] = {}
    in_tree = segment_holders(set(segments.values()), sorted(tree))
    for name, inode in segments.items():
        named = named_pids(name)
        outsiders = [pid for pid in named if pid not in tree and psutil.pid_exists(pid)]
        if inode in in_tree:
            owners[inode] = SegmentOwner("ours", f"held by pid {in_tree[inode]}")
        elif set(named) & tree:
            owners[inode] = SegmentOwner("ours", f"named for pid {min(set(named) & tree)}")
        elif outsiders:
            owners[inode] = SegmentOwner("theirs", f"named for pid {outsiders[0]}, outside")
    rest = set(segments.values()) - owners.keys()
    outside = segment_holders(rest, (pid for pid in psutil.pids() if pid not in tree))
    for inode in rest:
        owners[inode] = (SegmentOwner("theirs", f"held by pid {outside[inode]}, outside")
                         if inode in outside else
                         SegmentOwner("unknown", "nobody alive holds it or is named by it"))
    return owners


def combine(first: SegmentOwner | None, last: SegmentOwner) -> SegmentOwner:
    """A segment's verdict from what was seen when it appeared and at the end: ours if
    either says so, theirs if either says so and neither ours; unknown counts as ours (a
    check that cannot clear a segment refuses it)."""
    seen = [v for v in (first, last) if v is not None]
    for whose in ("ours", "theirs"):
        for verdict in seen:
            if verdict.whose == whose:
                return verdict
    return SegmentOwner("ours", "made while the test ran; " + last.why)


@dataclass
class SegmentWatch:
    """Attributes the /dev/shm segments that appear while it watches to the process tree of
    ``root`` (this process by default) or to processes outside it. It looks at each new
    segment as it appears (a thread polls the folder's names, which costs a directory
    listing), when its maker almost surely still holds it, and again at the end; see
    ``leaked``. Segments the tree holds under names since unlinked are leaks too."""

    root: int = field(default_factory=os.getpid)
    interval: float = 0.05
    before: dict[str, int] = field(default_factory=dict)
    first_sight: dict[int, SegmentOwner] = field(default_factory=dict)
    tree: set[int] = field(default_factory=set)
    held_before: set[int] = field(default_factory=set)
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self, *, thread: bool = True) -> SegmentWatch:
        self.before = shm_inodes()
        self.tree = {self.root} | descendants(self.root)
        self.held_before = set(held_segments(self.root))
        if thread:
            self._thread = threading.Thread(target=self._run, name="segment-watch",
                                            daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.poll()

    def poll(self) -> None:
        """Look at the segments that appeared since the last look (tests call it to look
        at a moment they choose)."""
        fresh = {name: inode for name, inode in shm_inodes().items()
                 if self.before.get(name) != inode and inode not in self.first_sight}
        if not fresh:
            return
        self.tree |= descendants(self.root)
        self.first_sight.update(attribute(fresh, self.tree))

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def leaked(self) -> list[str]:
        """The test's segments, one line each: a segment made while it watched and still
        there that its tree made or holds (the verdict at first sight and now combined);
        and a segment the root holds now but did not at the start, unlinked or not."""
        self.poll()
        self.tree |= descendants(self.root)
        linked = shm_inodes()
        made = {name: inode for name, inode in linked.items()
                if self.before.get(name) != inode}
        now = attribute(made, self.tree)
        lines = []
        for name, inode in sorted(made.items()):
            verdict = combine(self.first_sight.get(inode), now[inode])
            if verdict.whose == "ours":
                lines.append(f"shared memory {SHM}{name} ({verdict.why})")
        # unlinked, so no name above shows it, but its memory lives while the test holds it
        held = held_segments(self.root)
        unlinked = held.keys() - self.held_before - set(linked.values())
        lines += [f"shared memory {held[inode]} still held by the test process"
                  for inode in sorted(unlinked)]
        return lines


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
