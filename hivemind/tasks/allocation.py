"""Who does what: multi-robot task allocation from shared beliefs (seed 5.2.1, 5.5).

Every robot computes the same reward matrix s[i][j] = f(beliefs of robot i about
goal j) from the team's joint beliefs, so every robot reaches the same
assignment without negotiating. The assignment maximises the total reward,
one goal per robot, by the Hungarian method (``scipy.optimize
.linear_sum_assignment``, which takes rectangular matrices: missing robots or
goals are the "virtual" ones of the seed).

Ties go to the lowest robot id, and between equal goals to the first goal: a
tie-break far smaller than any real reward difference is folded into the
matrix, so every robot breaks ties the same way.

Hysteresis (5.5): recomputed every cycle, a noisy reward would make robots
trade goals back and forth ("thrashing"). ``Allocator`` keeps its current
assignment unless the best one beats it by more than ``margin``, or a robot of
the current assignment is gone.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

TIE_BREAK = 1e-9


def best_assignment(rewards: Mapping[int, Sequence[float]]) -> dict[int, int]:
    """Robot id -> goal index maximising the total reward (robots left over get none)."""
    robots = sorted(rewards)
    if not robots:
        return {}
    matrix = np.array([list(rewards[r]) for r in robots], dtype=float)
    if matrix.ndim != 2 or matrix.shape[1] == 0:
        return {}
    if not np.isfinite(matrix).all():
        raise ValueError("rewards must be finite numbers")
    n, m = matrix.shape
    scale = max(1.0, float(np.abs(matrix).max()))
    rank = np.arange(n)[:, None]
    goal = np.arange(m)[None, :]
    # Lower ids lose less (so robots left over are the highest ids), and a lower id cares
    # more for earlier goals, so among equals robot 1 takes the first goal.
    biased = matrix - TIE_BREAK * scale * (rank * (m * n + 1) + goal * (n - rank))
    rows, cols = linear_sum_assignment(biased, maximize=True)
    return {robots[int(i)]: int(j) for i, j in zip(rows, cols, strict=True)}


def total(rewards: Mapping[int, Sequence[float]], assignment: Mapping[int, int]) -> float:
    return float(sum(rewards[r][g] for r, g in assignment.items()))


@dataclass
class Allocator:
    """Stable assignments of ``goals`` to robots across cycles."""

    margin: float = 0.0
    current: dict[int, int] = field(default_factory=dict)
    goals: tuple[Hashable, ...] = ()
    switches: int = 0

    def update(self, goals: Sequence[Hashable], rewards: Mapping[int, Sequence[float]]
               ) -> dict[int, Hashable]:
        """Robot id -> goal, given this cycle's rewards (one row per live robot)."""
        best = best_assignment(rewards)
        goals_t = tuple(goals)
        keep = (goals_t == self.goals and self.current
                and set(self.current) <= set(rewards)
                and len(self.current) == len(best)
                and total(rewards, best) <= total(rewards, self.current) + self.margin)
        if not keep:
            if self.current and best != self.current:
                self.switches += 1
            self.current, self.goals = best, goals_t
        return {r: goals_t[g] for r, g in self.current.items()}
