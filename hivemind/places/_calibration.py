"""The encoders' distance scale, learnt on the way (online odometry self-calibration).

Theory of operation
===================

A Magellan's encoders count what its wheels rolled. On carpet the tyres sink into the pile
and roll on a smaller radius, so the count runs a steady couple of per cent over the ground
covered (UMBmark, Borenstein & Feng 1996: such *systematic* errors are a property of the
robot and its floor, and are calibrated out; Roy & Thrun 1999 learn them online from what
the robot's other sensors say). Dead reckoning restarts at each landmark a robot commits
to, but a commit made where dead reckoning says the centre is carries its error on: down a
long straight corridor of landmarks with nothing beside them to measure, a seed robot's
commits fell 0.2-0.3 m further short at every 11.6 m leg, 1.5 m short after five, and all
of those were false (L-21-s1190035733).

Some arrivals do measure where the robot is along its leg: the front sonar with a wall
square ahead, the side sonars at a side corridor's edge (``hivemind.behaviors._centring``).
Such a *fix* says how far dead reckoning had run ahead of the truth, ``e`` (m along the
leg). Since the fix before, the odometry covered ``p`` metres along the same line (the
displacements of every leg since then, summed, projected on this leg; the commits in
between moved the reckoning along their legs by what the localizer said, ``snapped``,
which is no slip; so did the fix's own commit, when the robot committed off the centre the
sonar gave, as it does when the two agree within ``RECENTRE_M``). The over-count is then
``c = e' / (p - e')`` with ``e' = e - snapped``. A one-state
Kalman filter averages the samples (each as uncertain as a fix over its baseline), with a
little process noise per metre for a floor that changes; a sample far outside any floor's
slip is a false fix and is ignored. ``gain`` (``1 / (1 + c)``) scales each odometry
increment, distance and rotation alike (both wheels roll on the same smaller radius).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass
class CalibrationConfig:
    enabled: bool = True  # (tests: off, the encoders taken at their word)
    prior_sigma: float = 0.03  # the over-count before any fix: a few per cent (UMBmark)
    # A fix's own error and the previous one's: an opening's edge lies between two side
    # readings of the 2 Hz sweep, 0.35 m apart at the braking speed (s.d. 0.1 m each)
    fix_sigma_m: float = 0.25
    min_baseline_m: float = 4.0  # a fix this close to the last says little of the scale
    gate: float = 0.08  # an over-count past 8 % is no floor's: a false fix
    drift_per_m: float = 1e-7  # variance the over-count gains a metre driven (floors change)


@dataclass
class OdometryCalibration:
    """The over-count's estimate, and the odometry since the last fix."""

    config: CalibrationConfig = field(default_factory=CalibrationConfig)
    over: float = 0.0  # the encoders' over-count, a fraction
    var: float = field(init=False)
    samples: int = 0
    _travel: FloatArray | None = field(default=None, init=False)  # m, map frame; None: unknown
    _snapped: FloatArray = field(default_factory=lambda: np.zeros(2), init=False)

    def __post_init__(self) -> None:
        self.var = self.config.prior_sigma ** 2

    @property
    def gain(self) -> float:
        """What each odometry increment is multiplied by."""
        return 1.0 / (1.0 + self.over) if self.config.enabled else 1.0

    def known_start(self) -> None:
        """The robot stands where it was told (a landmark's centre): a fix, no sample."""
        self._travel = np.zeros(2)
        self._snapped = np.zeros(2)

    def lost(self) -> None:
        """Where the robot started from is not known: no sample until the next fix."""
        self._travel = None

    def committed(self, k: FloatArray, snap: FloatArray, unit: FloatArray) -> None:
        """A commit with no fix, on a leg along ``unit``: the leg's odometry ``k`` and the
        localizer's move ``snap`` of the reckoning (the landmark's centre minus where dead
        reckoning had it; only its part along the leg counts: across it, the commit puts
        right what the heading's drift did, which is no slip either)."""
        if self._travel is not None:
            self._travel = self._travel + k
            self._snapped = self._snapped + float(snap @ unit) * unit
        self.var += self.config.drift_per_m * float(np.hypot(*k))

    def fixed(self, k: FloatArray, error_m: float, unit: FloatArray, snap: FloatArray) -> bool:
        """A commit at a fix: dead reckoning had run ``error_m`` ahead along ``unit`` after
        this leg's odometry ``k``; the commit moved it by ``snap``. Learns from it (True)
        when the baseline is long enough and the sample believable; either way the next
        baseline starts here, with what the commit left of the error (``snap`` along the
        leg plus ``error_m``: nothing, committed at the sonar's centre)."""
        self.var += self.config.drift_per_m * float(np.hypot(*k))
        travel, snapped = self._travel, self._snapped
        self.known_start()
        self._snapped = (float(snap @ unit) + error_m) * unit
        if travel is None:
            return False
        p = float((travel + k) @ unit)
        slip_error = error_m - float(snapped @ unit)
        if p < self.config.min_baseline_m:
            return False
        sample = slip_error / (p - slip_error)
        if not math.isfinite(sample) or abs(sample) > self.config.gate:
            return False
        r = (self.config.fix_sigma_m / p) ** 2
        # The sample measures what is left of the over-count after today's gain.
        z = (1.0 + self.over) * (1.0 + sample) - 1.0
        k_gain = self.var / (self.var + r)
        self.over += k_gain * (z - self.over)
        self.var *= 1.0 - k_gain
        self.samples += 1
        return True
