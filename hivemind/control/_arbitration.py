"""Arbitration: many behaviors in, one motor vector out (seed 6.3.3, 7.5).

* ``priority``: the first active behavior of a list ordered highest priority
  first wins outright (HIVEMind's choice, Figure 7.14).
* ``weighted_sum``: motor schemas; each motor vector scaled by its activation.
* ``weighted_average``: the weighted sum divided by the total activation of the
  active behaviors.

Each returns an ``Arbitration`` that is itself usable as a behavior, so
arbiters nest (a priority arbiter over a weighted average, say).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ._behaviors import RT, STOP, Behavior


@dataclass(frozen=True)
class Arbitration:
    motor: RT
    activation: float
    winner: int | None = None  # priority: index of the behavior in control

    @property
    def behavior(self) -> Behavior:
        return Behavior(self.activation, self.motor)


def priority(behaviors: Sequence[Behavior]) -> Arbitration:
    """The highest-priority active behavior (list order) controls the motors."""
    for i, b in enumerate(behaviors):
        if b.active:
            return Arbitration(b.motor, b.activation, i)
    return Arbitration(STOP, 0.0, None)


def weighted_sum(behaviors: Sequence[Behavior]) -> Arbitration:
    """Sum of activation-weighted motor vectors of the active behaviors."""
    total = STOP
    weight = 0.0
    for b in behaviors:
        if b.active:
            total = total + b.weighted
            weight += b.activation
    return Arbitration(total, weight)


def weighted_average(behaviors: Sequence[Behavior]) -> Arbitration:
    """The weighted sum over the total activation; stopped when nothing is active."""
    active = [b for b in behaviors if b.active]
    weight = sum(b.activation for b in active)
    if weight <= 0:
        return Arbitration(STOP, 0.0)
    # Normalise the weights before weighting: summing activation x motor first can round a
    # tiny (subnormal) activation's product away from the motor's own value.
    motor = STOP
    for b in active:
        motor = motor + b.motor * (b.activation / weight)
    return Arbitration(motor, max(b.activation for b in behaviors))


class PriorityArbiter:
    """Named behaviors in priority order; remembers who won, for status and logs."""

    def __init__(self, names: Sequence[str]) -> None:
        if len(set(names)) != len(names):
            raise ValueError("behavior names must be distinct")
        self.names = tuple(names)
        self.winner: str | None = None

    def __call__(self, *behaviors: Behavior) -> Arbitration:
        if len(behaviors) != len(self.names):
            raise ValueError(f"expected {len(self.names)} behaviors, got {len(behaviors)}")
        result = priority(behaviors)
        self.winner = None if result.winner is None else self.names[result.winner]
        return result
