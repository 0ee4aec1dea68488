"""Where the robot is between landmarks: a heading filter and dead reckoning.

The topological robot knows where it is only at landmarks. Between them it
needs two things: its absolute heading (to turn to the lookup table's
directions and to know which way is "left") and its displacement since the
last landmark (the k of the localization's transition matrix).

Heading is a one-state Kalman filter (filterpy): each cycle the wheel
odometry's rotation is the control input and its variance grows with what the
wheels did; when the robot is in a corridor whose direction the map gives
and the vanishing point is found, ``heading = corridor heading + atan((vp -
cx) / f)`` is a measurement (innovations over ``gate`` are ignored: the
vanishing point of something that is not the corridor). So heading error does
not grow over a long tour the way raw odometry's does.

Displacement integrates the odometer's distance along the filtered heading
(midpoint rule) from the last landmark's position; ``anchor`` restarts it
when the robot commits to a landmark. Both take the odometry times ``gain``, the
encoders' scale as ``_calibration`` has learnt it.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from filterpy.kalman import KalmanFilter

FloatArray = npt.NDArray[np.float64]


class HeadingFilter:
    def __init__(self, heading: float, *, rot_var_per_rad: float = 1e-4,
                 rot_var_per_m: float = 1e-4, measurement_sigma: float = math.radians(1.5),
                 gate: float = math.radians(12.0)) -> None:
        kf = KalmanFilter(dim_x=1, dim_z=1)
        kf.x = np.array([[heading]])
        kf.P = np.array([[math.radians(2.0) ** 2]])
        kf.F = np.array([[1.0]])
        kf.B = np.array([[1.0]])
        kf.H = np.array([[1.0]])
        kf.R = np.array([[measurement_sigma ** 2]])
        self.kf = kf
        self.rot_var_per_rad = rot_var_per_rad
        self.rot_var_per_m = rot_var_per_m
        self.gate = gate
        self.corrections = 0

    @property
    def heading(self) -> float:
        """Radians, counter-clockwise from west, not wrapped."""
        return float(self.kf.x[0, 0])

    @property
    def sigma(self) -> float:
        return math.sqrt(float(self.kf.P[0, 0]))

    def predict(self, dtheta: float, ds: float) -> None:
        q = self.rot_var_per_rad * abs(dtheta) + self.rot_var_per_m * abs(ds) + 1e-9
        self.kf.predict(u=np.array([[dtheta]]), Q=np.array([[q]]))

    def correct(self, measured: float, gate: float | None = None,
                sigma_scale: float = 1.0) -> bool:
        """A heading measurement (rad, any winding), its error ``sigma_scale`` times the
        filter's ``measurement_sigma``; False when gated out (by ``gate`` if given, else the
        filter's)."""
        h = self.heading
        z = h + math.remainder(measured - h, 2 * math.pi)
        if abs(z - h) > (self.gate if gate is None else gate):
            return False
        self.kf.update(np.array([[z]]), R=self.kf.R * sigma_scale ** 2)
        self.corrections += 1
        return True


class DeadReckoner:
    """Odometry increments in; heading filter and displacement since the last anchor out."""

    def __init__(self, heading: float, **filter_args: float) -> None:
        self.filter = HeadingFilter(heading, **filter_args)
        self.displacement: FloatArray = np.zeros(2)
        self.odometer = 0.0  # total |distance| travelled
        self.since_anchor = 0.0
        self.gain = 1.0  # each increment's scale: the encoders' over-count, calibrated out
        self._last: tuple[float, float, float] | None = None

    @property
    def heading(self) -> float:
        return self.filter.heading

    def update(self, odometry_pose: tuple[float, float, float]) -> tuple[float, float]:
        """Take the base's odometry pose (its own frame); returns this step's (ds, dtheta)."""
        if self._last is None:
            self._last = odometry_pose
            return (0.0, 0.0)
        x0, y0, t0 = self._last
        x1, y1, t1 = odometry_pose
        self._last = odometry_pose
        dtheta = t1 - t0
        mid = t0 + dtheta / 2
        ds = ((x1 - x0) * math.cos(mid) + (y1 - y0) * math.sin(mid)) * self.gain
        dtheta *= self.gain
        h0 = self.filter.heading
        self.filter.predict(dtheta, ds)
        hm = (h0 + self.filter.heading) / 2
        self.displacement = self.displacement + ds * np.array([math.cos(hm), math.sin(hm)])
        self.odometer += abs(ds)
        self.since_anchor += abs(ds)
        return (ds, dtheta)

    def anchor(self) -> None:
        """The robot is at a landmark's centre: displacement restarts from zero."""
        self.displacement = np.zeros(2)
        self.since_anchor = 0.0
