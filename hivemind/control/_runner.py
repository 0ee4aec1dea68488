"""The cycle runner: one step per period on hivemind's clock, overruns counted.

Cycle ``k`` is due at ``t0 + k * period`` (computed from ``k``, so rounding
does not drift). After a step, the next cycle is the first slot not yet
started; if the step ran past the next slot it is an *overrun*, and the slots
it ran over are *skipped* rather than run back to back to catch up. With a
``ManualClock`` a test makes a step "take" time by advancing the clock in it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..drivers.clock import Clock


@dataclass
class CycleStats:
    cycles: int = 0
    overruns: int = 0
    skipped: int = 0  # slots not run because a step overran them
    busy_total: float = 0.0  # seconds spent in steps
    busy_max: float = 0.0
    late_max: float = 0.0  # worst start after the due time

    @property
    def busy_mean(self) -> float:
        return self.busy_total / self.cycles if self.cycles else 0.0

    def load(self, period: float) -> float:
        """Fraction of the period spent working, on average."""
        return self.busy_mean / period if period > 0 else 0.0


class CycleRunner:
    def __init__(self, clock: Clock, rate_hz: float, step: Callable[[float], object]) -> None:
        if rate_hz <= 0:
            raise ValueError("the rate must be positive")
        self.clock = clock
        self.period = 1.0 / rate_hz
        self.step = step
        self.stats = CycleStats()
        self._stopping = False

    def stop(self) -> None:
        """Finish the cycle in progress, then return from ``run``."""
        self._stopping = True

    def run(self, cycles: int | None = None, until: float | None = None) -> CycleStats:
        """Run ``cycles`` cycles, or until a cycle would start at or after ``until``."""
        self._stopping = False
        t0 = self.clock.now()
        slot = 0
        done = 0
        stats = self.stats
        while not self._stopping and (cycles is None or done < cycles):
            due = t0 + slot * self.period
            if until is not None and due >= until:
                break
            self.clock.sleep_until(due)
            start = self.clock.now()
            stats.late_max = max(stats.late_max, start - due)
            self.step(start)
            end = self.clock.now()
            busy = end - start
            stats.cycles += 1
            stats.busy_total += busy
            stats.busy_max = max(stats.busy_max, busy)
            done += 1
            nxt = slot + 1
            if end > t0 + nxt * self.period:
                stats.overruns += 1
                first_free = math.floor((end - t0) / self.period) + 1
                stats.skipped += first_free - nxt
                nxt = first_free
            slot = nxt
        return stats
