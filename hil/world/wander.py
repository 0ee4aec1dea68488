"""A testbed-side wanderer: drives bodies directly from their sonar, with no robot software.

Used by the benchmarks, ``hil view`` and ``hil demo`` to give the world motion
before robot processes exist in a run. Forward at a cruise speed; when the
nearest front sonar is close, turn away from the nearer side.
"""

from __future__ import annotations

import math

import numpy as np

from hil.world.magellan import MagellanBody
from hil.world.sensors import SONAR_COUNT

PING_SLOT_S = 0.03125  # one transducer per slot: echo 30000 us + ping 1250 us (Player's config)
FRONT = [9, 10, 11, 12, 13]
LEFT = [8, 9, 10]
RIGHT = [12, 13, 14]


def _nearest(ranges: np.ndarray, idx: list[int]) -> float:
    values = ranges[idx]
    return float(np.nanmin(values)) if np.isfinite(values).any() else math.inf


def wander_command(ranges: np.ndarray, cruise: float = 0.5, avoid: float = 0.8
                   ) -> tuple[float, float]:
    """(v, w) from the latest 16 sonar ranges (NaN = no echo)."""
    if _nearest(ranges, FRONT) < avoid:
        turn = 1.2 if _nearest(ranges, RIGHT) < _nearest(ranges, LEFT) else -1.2
        return (0.05, turn)
    return (cruise, 0.0)


class SonarSweeper:
    """Fires each robot's ring at the Magellan's rate and keeps the latest ranges."""

    def __init__(self, robot_ids: list[int]) -> None:
        n = len(robot_ids)
        self.robot_ids = robot_ids
        self.next_ping = np.arange(n) * (PING_SLOT_S / max(n, 1))  # stagger the rings
        self.index = np.zeros(n, dtype=int)
        self.ranges = np.full((n, SONAR_COUNT), np.nan)
        self.pings = 0

    def due(self, now: float) -> list[tuple[int, list[int]]]:
        """(row, sonar indices) whose ping slot came up by ``now``."""
        requests = []
        for i in range(len(self.robot_ids)):
            fired = []
            while self.next_ping[i] <= now:
                fired.append(int(self.index[i]))
                self.index[i] = (self.index[i] + 1) % SONAR_COUNT
                self.next_ping[i] += PING_SLOT_S
            if fired:
                requests.append((i, fired))
        return requests

    def sweep(self, world: object, now: float) -> None:
        requests = self.due(now)
        if not requests:
            return
        results = world.sonar_batch(  # type: ignore[attr-defined]
            [(self.robot_ids[i], fired) for i, fired in requests])
        for (i, fired), ranges in zip(requests, results, strict=True):
            self.ranges[i, fired] = ranges
            self.pings += len(fired)


def wander_all(robots: list[MagellanBody], sweeper: SonarSweeper) -> None:
    for i, robot in enumerate(robots):
        robot.set_velocity_targets(*wander_command(sweeper.ranges[i]))
