"""Motor vectors and behaviors (seed 6.3.3).

A behavior is what it wants to do (a motor vector of rotational and
translational velocity, GRL's ``rt-vector``) and how badly it wants to do it
(an activation level: a boolean switch or a scalar, usually in [0, 1]). A
behavior is active when its activation is above zero.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RT:
    """A motor vector: rotation (rad/s, counter-clockwise) and translation (m/s)."""

    rotation: float = 0.0
    translation: float = 0.0

    def __add__(self, other: RT) -> RT:
        return RT(self.rotation + other.rotation, self.translation + other.translation)

    def __mul__(self, k: float) -> RT:
        return RT(self.rotation * k, self.translation * k)

    __rmul__ = __mul__

    def __truediv__(self, k: float) -> RT:
        return RT(self.rotation / k, self.translation / k)


STOP = RT()


@dataclass(frozen=True)
class Behavior:
    activation: float
    motor: RT = STOP

    @property
    def active(self) -> bool:
        return self.activation > 0

    @property
    def weighted(self) -> RT:
        """The motor vector scaled by the activation (GRL's weighted-motor-vector)."""
        return self.motor * self.activation


INACTIVE = Behavior(0.0)


def behavior(activation: bool | float, rotation: float = 0.0, translation: float = 0.0) -> Behavior:
    """``behavior(near_wall, rotation=0.5)``: a boolean activation counts as 0 or 1."""
    return Behavior(float(activation), RT(rotation, translation))
