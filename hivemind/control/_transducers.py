"""Transducers: signals with state, updated once per cycle (seed 6.3.1).

A transducer maps the time history of its inputs to an output. Each has
``update(now, *inputs) -> output`` (``now`` from the cycle's clock, so tests
drive them with a ``ManualClock`` or plain numbers) and ``reset()``.
Times are seconds.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Generic, Protocol, TypeVar

T = TypeVar("T")
T_co = TypeVar("T_co", covariant=True)


class Transducer(Protocol[T_co]):
    def update(self, now: float, *inputs: Any) -> T_co: ...

    def reset(self) -> None: ...


class TrueTime:
    """How long (s) the input has been continuously true; 0 while false.

    GRL's ``true-time``: ``doorway = true_time(wide_open) > 0.5`` ignores
    sonar glitches shorter than half a second.
    """

    def __init__(self) -> None:
        self._since: float | None = None

    def update(self, now: float, x: object) -> float:
        if not x:
            self._since = None
            return 0.0
        if self._since is None:
            self._since = now
        return now - self._since

    def reset(self) -> None:
        self._since = None


class TrueFor:
    """True once the input has been true for at least ``seconds``."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self._tt = TrueTime()

    def update(self, now: float, x: object) -> bool:
        held = self._tt.update(now, x)  # always: a false input must reset it
        return bool(x) and held >= self.seconds

    def reset(self) -> None:
        self._tt.reset()


class Delayed(Generic[T]):
    """The input as it was ``seconds`` ago (``initial`` until then)."""

    def __init__(self, seconds: float, initial: T) -> None:
        if seconds < 0:
            raise ValueError("a delay is not negative")
        self.seconds = seconds
        self.initial = initial
        self._history: deque[tuple[float, T]] = deque()
        self._out = initial

    def update(self, now: float, x: T) -> T:
        self._history.append((now, x))
        return self.release(now)

    def release(self, now: float) -> T:
        """The output at ``now`` without a new input (nothing was measured)."""
        cutoff = now - self.seconds
        while self._history and self._history[0][0] <= cutoff:
            self._out = self._history.popleft()[1]
        return self._out

    def reset(self) -> None:
        self._history.clear()
        self._out = self.initial


class UnitDelay(Generic[T]):
    """The input of the previous update (``initial`` at the first)."""

    def __init__(self, initial: T) -> None:
        self.initial = initial
        self._prev = initial

    def update(self, now: float, x: T) -> T:
        out, self._prev = self._prev, x
        return out

    def reset(self) -> None:
        self._prev = self.initial


class RisingEdge:
    """True for the one update on which the input turns from false to true."""

    def __init__(self, initial: bool = False) -> None:
        self.initial = initial
        self._prev = initial

    def update(self, now: float, x: object) -> bool:
        rose = bool(x) and not self._prev
        self._prev = bool(x)
        return rose

    def reset(self) -> None:
        self._prev = self.initial


class FallingEdge:
    """True for the one update on which the input turns from true to false."""

    def __init__(self, initial: bool = False) -> None:
        self.initial = initial
        self._prev = initial

    def update(self, now: float, x: object) -> bool:
        fell = self._prev and not x
        self._prev = bool(x)
        return fell

    def reset(self) -> None:
        self._prev = self.initial


class Changed:
    """True on an update whose input differs from the previous one's."""

    def __init__(self) -> None:
        self._prev: object = _UNSET

    def update(self, now: float, x: object) -> bool:
        changed = self._prev is not _UNSET and x != self._prev
        self._prev = x
        return changed

    def reset(self) -> None:
        self._prev = _UNSET


_UNSET = object()


class Hysteresis:
    """A Schmitt trigger: turns on at ``x >= high``, off at ``x <= low``."""

    def __init__(self, low: float, high: float, initial: bool = False) -> None:
        if low > high:
            raise ValueError("hysteresis needs low <= high")
        self.low, self.high, self.initial = low, high, initial
        self._on = initial

    def update(self, now: float, x: float) -> bool:
        if x >= self.high:
            self._on = True
        elif x <= self.low:
            self._on = False
        return self._on

    def reset(self) -> None:
        self._on = self.initial


class Latch:
    """A set/reset latch; with both inputs true, ``reset_wins`` decides."""

    def __init__(self, initial: bool = False, *, reset_wins: bool = True) -> None:
        self.initial = initial
        self.reset_wins = reset_wins
        self._on = initial

    def update(self, now: float, set_: object, reset: object = False) -> bool:
        if set_ and reset:
            self._on = not self.reset_wins
        elif set_:
            self._on = True
        elif reset:
            self._on = False
        return self._on

    def reset(self) -> None:
        self._on = self.initial
