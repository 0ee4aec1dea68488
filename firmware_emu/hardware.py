"""What the base controller drives and senses: the ``Hardware`` interface.

The controller is the rFLEX board; ``Hardware`` is everything wired to it (the
motors and encoders, the sonar ring, the bumper switches, the battery), in SI
units. The controller converts to and from rFLEX units itself.

Two implementations: ``IdealHardware`` here (a plant with no physics: the
encoders count exactly what the motors were told, sonar ranges and bumpers are
set by hand), used by the protocol tests and when no world is attached; and the
testbed's ``hil.devices.rflex_base.WorldHardware``, which drives a body in the pybullet world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

SONAR_COUNT = 16
BUMPER_COUNT = 16


class Hardware(Protocol):
    def run(self, v_mps: float, w_radps: float, dt: float) -> None:
        """The motor setpoints for the ``dt`` seconds just elapsed (the
        controller calls this at every tick, braked or not)."""
        ...

    def odometry(self) -> tuple[float, float]:
        """Cumulative encoder distance (m, forward +) and rotation (rad, CCW +)."""
        ...

    def velocity(self) -> tuple[float, float]:
        """(v m/s, w rad/s) as the encoders see it."""
        ...

    def sonar(self, indices: Sequence[int]) -> Sequence[float]:
        """Ranges (m) of the given client sonar indices (0..15); NaN = no echo."""
        ...

    def bumpers(self) -> Sequence[bool]:
        """The 16 bumper switches, index k at sonar k's bearing."""
        ...

    def battery_voltage(self) -> float:
        ...


class IdealHardware:
    """A plant without physics: the encoders integrate the setpoints exactly."""

    def __init__(self, voltage: float = 24.0) -> None:
        self.trans = 0.0
        self.rot = 0.0
        self.v = 0.0
        self.w = 0.0
        self.ranges: list[float] = [math.nan] * SONAR_COUNT
        self.pressed: list[bool] = [False] * BUMPER_COUNT
        self.voltage = voltage

    def run(self, v_mps: float, w_radps: float, dt: float) -> None:
        self.v, self.w = v_mps, w_radps
        self.trans += v_mps * dt
        self.rot += w_radps * dt

    def odometry(self) -> tuple[float, float]:
        return (self.trans, self.rot)

    def velocity(self) -> tuple[float, float]:
        return (self.v, self.w)

    def sonar(self, indices: Sequence[int]) -> Sequence[float]:
        return [self.ranges[i] for i in indices]

    def bumpers(self) -> Sequence[bool]:
        return self.pressed

    def battery_voltage(self) -> float:
        return self.voltage
