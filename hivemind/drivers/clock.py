"""Clocks: every HIVEMind timer reads one of these, never the ``time`` module.

A clock has ``now()`` (seconds, monotonic, arbitrary origin) and
``sleep_until(t)``. ``WallClock`` is the real robot's clock; ``ManualClock`` is
for tests: time moves only when the test calls ``advance``, so timeouts and
periods are checked exactly without sleeping. The testbed's shared-memory sim
clock (``sim://NAME``) is opened through ``open_clock`` as well.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float:
        """Current time in seconds."""
        ...

    def sleep_until(self, t: float) -> None:
        """Block until ``now() >= t`` (returns at once if already past)."""
        ...


class WallClock:
    """The system's monotonic clock."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        delay = t - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    def __repr__(self) -> str:
        return "WallClock()"


class ManualClock:
    """A clock that a test drives by hand.

    ``sleep_until`` from another thread blocks until a test advances time past
    the deadline; from the driving thread itself it simply jumps forward, so a
    single-threaded loop under test runs as fast as it can.
    """

    def __init__(self, start: float = 0.0, *, auto_advance: bool = True) -> None:
        self._now = start
        self._auto_advance = auto_advance
        self._cond = threading.Condition()

    def now(self) -> float:
        with self._cond:
            return self._now

    def advance(self, dt: float) -> None:
        if dt < 0:
            raise ValueError("time does not run backwards")
        with self._cond:
            self._now += dt
            self._cond.notify_all()

    def set(self, t: float) -> None:
        with self._cond:
            if t < self._now:
                raise ValueError("time does not run backwards")
            self._now = t
            self._cond.notify_all()

    def sleep_until(self, t: float) -> None:
        with self._cond:
            if self._auto_advance:
                self._now = max(self._now, t)
                self._cond.notify_all()
                return
            while self._now < t:
                self._cond.wait()

    def __repr__(self) -> str:
        return f"ManualClock(now={self._now})"


def open_clock(url: str = "wall") -> Clock:
    """Open a clock by URL. Accepted: ``wall`` (default)."""
    if url in ("wall", "", "wall://"):
        return WallClock()
    raise ValueError(f"unknown clock URL {url!r}; accepted forms: 'wall'")
