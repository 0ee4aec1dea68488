"""Dead reckoning from a landmark: where the robot is between arrivals.

The landmark it last arrived at (or was re-anchored to), the odometry-driven heading
filter and displacement since, and the Markov localizer's belief over the landmarks,
which an arrival updates.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .. import events
from ..places import (
    CalibrationConfig,
    DeadReckoner,
    Localization,
    LocalizerConfig,
    MarkovLocalizer,
    OdometryCalibration,
    OdometryError,
    TopoMap,
    Walls,
    angle_diff,
)
from ..worldfile import point_segment_distance

FloatArray = npt.NDArray[np.float64]
Fix = tuple[int, float, FloatArray]  # (landmark, m dead reckoning ran ahead, along this unit)


class Position:
    """The last landmark, dead reckoning since it, and the localizer."""

    def __init__(self, tmap: TopoMap, start: int, heading_deg: float,
                 localizer: LocalizerConfig, offset: tuple[float, float],
                 calibration: CalibrationConfig | None = None) -> None:
        self.map = tmap
        self.localizer = MarkovLocalizer(tmap, localizer)
        self.current = start
        self.localizer.start_at(start)
        self.reckoner = DeadReckoner(math.radians(heading_deg))
        self.calibration = OdometryCalibration(calibration or CalibrationConfig())
        if offset != (0.0, 0.0):  # switched on down a corridor from ``start`` (a reboot)
            self.reckoner.displacement = np.array(offset, dtype=np.float64)
            self.reckoner.since_anchor = float(np.hypot(*offset))
        else:
            self.calibration.known_start()

    def away(self) -> float:
        """Metres (straight) from the last landmark."""
        return float(np.hypot(*self.reckoner.displacement))

    def here(self) -> FloatArray:
        """The dead-reckoned position on the map."""
        here: FloatArray = self.map.xy[self.current] + self.reckoner.displacement
        return here

    def goal_radians(self, heading_deg: float) -> float:
        """A turn goal for ``heading_deg``: the nearer way round from the heading now."""
        h = self.reckoner.heading
        return h + math.radians(angle_diff(heading_deg, math.degrees(h)))

    def reanchor(self, landmark: int) -> None:
        """Dead reckoning from ``landmark`` instead of the last arrival (the same point)."""
        offset = self.map.xy[landmark] - self.map.xy[self.current]
        self.reckoner.displacement = self.reckoner.displacement - offset
        self.current = landmark
        self.localizer.start_at(landmark)

    def arrive(self, heading: float, seen: Walls, may_doubt: bool = True,
               fix: Fix | None = None) -> tuple[Localization, FloatArray]:
        """Localize on arrival (``b = eta (b M') V``), commit to the likeliest landmark and
        restart dead reckoning from it; returns the localization and the displacement
        it was made at. A doubted commit (``loc.doubted``) moves nothing: dead reckoning
        goes on from the last trusted landmark. The doubt's allowance is the odometry's own
        error: the wheels' path since that landmark and the heading filter's sigma. A
        ``fix`` (the sonar measured how far along the leg the robot is, at that landmark)
        teaches the encoders' scale (``_calibration``)."""
        k = self.reckoner.displacement.copy()
        error = OdometryError(self.reckoner.since_anchor, self.reckoner.filter.sigma)
        loc = self.localizer.arrive(k, heading, seen, may_doubt, error)
        if loc.doubted:
            return loc, k
        self._calibrate(loc.landmark, k, heading, fix)
        self.current = loc.landmark
        self.reckoner.anchor()
        return loc, k

    def _calibrate(self, landmark: int, k: FloatArray, heading: float, fix: Fix | None) -> None:
        h = math.radians(heading)
        unit = np.array([math.cos(h), math.sin(h)])
        snap = self.map.xy[landmark] - self.map.xy[self.current] - k
        if fix is not None and fix[0] == landmark:
            if self.calibration.fixed(k, fix[1], fix[2], snap):
                events.emit("odometry_calibrated", at=self.map.names[landmark],
                            error_m=round(fix[1], 3),
                            over=round(self.calibration.over, 4),
                            sigma=round(math.sqrt(self.calibration.var), 4),
                            samples=self.calibration.samples)
        else:
            self.calibration.committed(k, snap, unit)
        self.reckoner.gain = self.calibration.gain

    def lost(self) -> None:
        """Where the robot is, is not known (switched on lost, or localizing globally)."""
        self.calibration.lost()

    def whereabouts(self, leave_distance: float) -> tuple[int, int]:
        """(L, L) at landmark L; off its landmark (closing in on a target, switched on down
        a corridor) the corridor nearest its dead-reckoned position, the end farther from
        where it last arrived second: a robot that ran past landmarks after a ball it saw
        down a straight corridor is placed where it is, not where it last arrived, and so
        is one that chased the intruder round a loop of an office grid (walked along the
        map from its last landmark by the displacement's bearing, that one was put in the
        corridor at right angles to the one it stood in, drove into its wall, and was lost
        for 30 s)."""
        origin = self.map.xy[self.current]
        here = origin + np.asarray(self.reckoner.displacement, dtype=np.float64)
        gaps = np.hypot(*(self.map.xy - here).T)
        nearest = int(np.argmin(gaps))
        if gaps[nearest] < leave_distance or not self.map.corridors:
            return nearest, nearest
        corridor = min(self.map.corridors, key=lambda c: (point_segment_distance(
            (float(here[0]), float(here[1])), tuple(self.map.xy[c.a]), tuple(self.map.xy[c.b])),
            c.a, c.b))
        a, b = sorted((corridor.a, corridor.b),
                      key=lambda e: float(np.hypot(*(self.map.xy[e] - origin))))
        return a, b
