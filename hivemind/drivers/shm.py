"""Shared-memory segments for devices the testbed serves (the sim clock, camera frames).

Python 3.11's resource tracker deletes a segment when *any* process that
attached to it exits, so an attaching robot would pull its camera out from
under the testbed. ``attach_segment`` unregisters the attachment; the creator
(``create_segment``) stays registered, so a crashed testbed's segments are still
cleaned up. In one process (tests run testbed and robot side together) the
attachment must not unregister the creator's entry: segments created here are
remembered for that.
"""

from __future__ import annotations

import contextlib
from multiprocessing import resource_tracker, shared_memory

_created_here: set[str] = set()


def create_segment(name: str, size: int) -> shared_memory.SharedMemory:
    segment = shared_memory.SharedMemory(name=name, create=True, size=size)
    _created_here.add(name)
    return segment


def attach_segment(name: str) -> shared_memory.SharedMemory:
    segment = shared_memory.SharedMemory(name=name, create=False)
    if name not in _created_here:
        # KeyError or a tracker error: nothing registered, nothing to undo.
        with contextlib.suppress(Exception):
            resource_tracker.unregister(segment._name, "shared_memory")  # type: ignore[attr-defined]
    return segment


def destroy_segment(segment: shared_memory.SharedMemory) -> None:
    """Close and unlink a segment this process created."""
    name = segment.name
    segment.close()
    with contextlib.suppress(FileNotFoundError):
        segment.unlink()
    _created_here.discard(name)


def buffer_of(segment: shared_memory.SharedMemory) -> memoryview:
    """The segment's memory (typed: ``SharedMemory.buf`` is None once closed)."""
    buf = segment.buf
    if buf is None:
        raise ValueError(f"shared memory segment {segment.name} is closed")
    return buf
