"""Landmark feature detectors (seed 7.3.1): delayed see-wall-ahead, see-left-wall, see-right-wall.

Theory of operation
===================

The camera looks ahead: with the testbed's mast camera the floor is visible
from about 0.9 m in front of the base, and a side wall 0.9 m away only from
1.6 m ahead. So a feature is *seen* well before the robot is where it is,
and when the robot gets there it can no longer be seen. The seed delays each
detector's signal by a constant (1-2 s) so that it fires when the robot is at
the place. Here the delay is measured in metres of travel (the odometer)
rather than seconds: the same thing at constant speed, and still right when
follow-corridor slows down approaching a wall or a turn interrupts the drive.

To make "what was seen D metres back" describe the robot's position, each
detector looks at a fixed stretch of floor ahead, the *window* ``[near, far]``
metres in front of the base's centre, and the delay is the window's middle:

* ``see-left-wall``: the boundary points of the depth map (in the corridor's
  frame, turned by the robot's heading relative to the corridor) that lie in
  the window and within ``band`` of the corridor's left wall line cover at
  least ``min_cover`` of the window's length, and the seed's rule holds for
  them: a line fit of their image rows against columns has an RMS error
  below ``max_error`` and a slope steeper than ``min_slope``. An opening (a
  side corridor, an alcove) takes the points away; a wall across the
  corridor is level in the image. ``see-right-wall`` mirrors it.
* ``see-wall-ahead``: the median forward distance of the centre columns is
  under ``window middle + ahead_range``, so that after the delay there is a
  wall within ``ahead_range`` in front of the robot (a T's crossbar, a corner,
  a dead end). The median ignores a ball in the way.

When the window is mostly outside the field of view (the robot is turned
towards a wall) a side detector reports nothing (None) rather than an
opening. After a turn the delay lines are cleared: what was seen facing
another way says nothing about the new corridor, and until the robot has
driven the delay the detectors report nothing.

The front sonars are the backup for the wall ahead: they range the wall the
camera can no longer see (inside its blind zone), with no delay needed.
Unknown readings count as a corridor's. Then, as the seed defines them::

    corridor? = not delayed-see-wall-ahead? and delayed-see-left-wall? and delayed-see-right-wall?
    landmark? = true-time(not corridor?) > min-landmark-seen-time

built here as a ``hivemind.control`` signal network, with its ``TrueTime``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from ..control import Delayed, Network, TrueTime
from ._camera import CameraGeometry
from ._depth import Depth
from ._obstacle import narrow_run

T = TypeVar("T")

SONAR_RING_RADIUS = 0.2  # m, the Magellan's sonar ring
SIDE_BAND_M = 0.15  # a boundary point this near a side wall's line is that wall's
FRONT_SONARS = (10, 11, 12)  # -22.5, 0, +22.5 degrees (index k points at 247.5 - 22.5 k)


def sonar_bearing(k: int) -> float:
    return math.radians(247.5 - 22.5 * k)


@dataclass(frozen=True)
class FeatureConfig:
    near: float = 2.0  # m ahead of the base's centre: the detectors' window
    far: float = 3.0
    band: float = 0.45  # m either side of the expected wall line
    min_cover: float = 0.55  # fraction of the window a side wall's points must cover
    point_spacing: float = 0.2  # m of window one boundary point covers
    max_error_px: float = 1.5  # line fit RMS error (at 160 px wide)
    min_slope: float = 0.2
    min_visible: float = 0.5  # fraction of the window in view, else the detector is unknown
    ahead_range: float = 1.35  # m: a wall this close ahead of the robot is "ahead"
    centre_bearing_deg: float = 10.0  # the centre columns of see-wall-ahead
    obstacle_width: float = 0.8  # m: a run narrower than this in them is an obstacle
    min_landmark_seen_time: float = 0.25  # s of not-corridor? before landmark?

    @property
    def delay(self) -> float:
        """Metres of travel between seeing the window and standing at its middle."""
        return (self.near + self.far) / 2


@dataclass(frozen=True)
class Seen:
    """One detector reading each: True a wall, False an opening, None unknown."""

    ahead: bool | None
    left: bool | None
    right: bool | None


UNKNOWN = Seen(None, None, None)


class DistanceDelay(Delayed[T]):
    """A signal as it was ``distance`` metres of travel ago (``initial`` before that): the
    control runtime's delay line, run on the odometer instead of the clock."""

    def __init__(self, distance: float, initial: T) -> None:
        super().__init__(distance, initial)

    @property
    def distance(self) -> float:
        return self.seconds


class WallDetectors:
    """The three undelayed detectors on one depth map."""

    def __init__(self, geometry: CameraGeometry, config: FeatureConfig | None = None) -> None:
        self.geometry = geometry
        self.config = config or FeatureConfig()
        g = geometry
        half_fov = math.atan(g.cx / g.f)
        self._half_fov = half_fov
        bearings = np.array([g.bearing_of_column(c) for c in range(g.width)])
        self._centre = np.abs(bearings) <= math.radians(self.config.centre_bearing_deg)
        self._cols = np.arange(g.width, dtype=np.float64)
        self._scale = g.width / 160.0
        self.obstacles = True  # leave a narrow obstacle out of see-wall-ahead (tests: off)

    def measure(self, depth: Depth, half_width: float, yaw_offset: float = 0.0,
                sonar: Sequence[float] | None = None) -> Seen:
        """Detectors on one frame; ``yaw_offset`` is robot heading minus corridor heading (rad)."""
        cos_d, sin_d = math.cos(yaw_offset), math.sin(yaw_offset)
        x, y = depth.x, depth.y
        xc = x * cos_d - y * sin_d  # corridor frame
        yc = x * sin_d + y * cos_d
        valid = np.isfinite(xc) & ~depth.blocked
        left = self._side(depth, xc, yc, valid, half_width, yaw_offset, +1)
        right = self._side(depth, xc, yc, valid, half_width, yaw_offset, -1)
        ahead = self._ahead(depth, xc, yc, half_width)
        if not ahead and sonar is not None:
            ahead = self._sonar_ahead(sonar)
        return Seen(ahead, left, right)

    def _side(self, depth: Depth, xc: np.ndarray, yc: np.ndarray, valid: np.ndarray,
              half_width: float, yaw_offset: float, side: int) -> bool | None:
        cfg = self.config
        if self._visible_fraction(half_width, yaw_offset, side) < cfg.min_visible:
            return None
        sel = (valid & (xc >= cfg.near - 0.1) & (xc <= cfg.far + 0.1)
               & (np.abs(side * yc - half_width) <= cfg.band))
        n = int(sel.sum())
        if n < 3:
            return False
        xs = np.sort(xc[sel])
        half = cfg.point_spacing / 2
        lo = np.maximum(xs - half, cfg.near)
        hi = np.minimum(xs + half, cfg.far)
        # Union length of the intervals [lo, hi] (sorted by start).
        covered = 0.0
        end = cfg.near
        for a, b in zip(lo, hi, strict=True):
            if b > end:
                covered += b - max(a, end)
                end = b
        if covered < cfg.min_cover * (cfg.far - cfg.near):
            return False
        cols = self._cols[sel]
        rows = depth.rows[sel].astype(np.float64)
        cm, rm = cols.mean(), rows.mean()
        var = float(((cols - cm) ** 2).sum())
        if var <= 0:
            return False
        slope = float(((cols - cm) * (rows - rm)).sum() / var)
        err = float(np.sqrt(np.mean((rows - rm - slope * (cols - cm)) ** 2)))
        # A left wall's row grows to the left (slope < 0); a right wall's to the right.
        return err < cfg.max_error_px * self._scale and -side * slope > cfg.min_slope

    def _visible_fraction(self, half_width: float, yaw_offset: float, side: int) -> float:
        """How much of the window's stretch of the wall line is inside the field of view."""
        cfg = self.config
        ts = np.linspace(cfg.near, cfg.far, 9)
        # Wall line points in the corridor frame, turned into the robot frame.
        bx = ts * math.cos(yaw_offset) + side * half_width * math.sin(yaw_offset)
        by = -ts * math.sin(yaw_offset) + side * half_width * math.cos(yaw_offset)
        bearing = np.arctan2(by, bx)
        return float(np.mean((bx > 0) & (np.abs(bearing) < self._half_fov - 0.02)))

    def _ahead(self, depth: Depth, xc: np.ndarray, yc: np.ndarray, half_width: float) -> bool:
        cfg = self.config
        ahead = np.where(np.isfinite(xc), xc, np.inf)
        centre = self._centre.copy()
        if self.obstacles:  # a narrow corridor's side walls in the centre columns are not ahead
            inside = centre & ~(np.abs(yc) >= half_width - SIDE_BAND_M)
            centre = inside if inside.any() else centre
        run = self._obstacle(depth, xc, yc)
        if run is not None:  # what is beside it says whether the corridor ends there
            a, b = run
            centre[a:b + 1] = False
            if not centre.any():
                centre[[a - 1, b + 1]] = True
        return bool(np.median(ahead[centre]) < cfg.delay + cfg.ahead_range)

    def _obstacle(self, depth: Depth, xc: np.ndarray, yc: np.ndarray) -> tuple[int, int] | None:
        """The columns of the narrow obstacle nearest in the centre columns; None if the
        nearest thing there is wide (a wall across the corridor) or there is none."""
        if not self.obstacles:
            return None
        near = np.where(self._centre & np.isfinite(xc) & ~depth.blocked, xc, np.inf)
        j0 = int(np.argmin(near))
        if not np.isfinite(near[j0]):
            return None
        return narrow_run(xc, yc, depth.blocked, j0, self.config.obstacle_width)

    def _sonar_ahead(self, sonar: Sequence[float]) -> bool:
        forward = [(sonar[k] + SONAR_RING_RADIUS) * math.cos(sonar_bearing(k))
                   for k in FRONT_SONARS if k < len(sonar) and not math.isnan(sonar[k])]
        return len(forward) >= 2 and float(np.median(forward)) < self.config.ahead_range


@dataclass(frozen=True)
class Features:
    """One cycle's landmark signals."""

    seen: Seen  # undelayed
    delayed: Seen  # delayed by the window's middle (the robot's own position)
    sonar_ahead: bool
    corridor: bool
    landmark: bool


class LandmarkSignals:
    """Delayed detectors, ``corridor?`` and ``landmark?`` as a signal network."""

    def __init__(self, geometry: CameraGeometry, config: FeatureConfig | None = None) -> None:
        self.config = config or FeatureConfig()
        self.detectors = WallDetectors(geometry, self.config)
        self._seen: Seen = UNKNOWN
        self._odometer = 0.0
        self._sonar: Sequence[float] = ()
        delay = self.config.delay
        self._delays = [DistanceDelay[bool | None](delay, None) for _ in range(3)]
        net = Network()
        self.network = net
        seen = net.source("seen", lambda: self._seen, initial=UNKNOWN)
        odo = net.source("odometer", lambda: self._odometer, initial=0.0)
        sonar = net.source("sonar", lambda: self._sonar, initial=())
        d_ahead = net.fn("delayed-see-wall-ahead?", _delayed(self._delays[0]), odo,
                         net.fn("see-wall-ahead?", _field(0), seen))
        d_left = net.fn("delayed-see-left-wall?", _delayed(self._delays[1]), odo,
                        net.fn("see-left-wall?", _field(1), seen))
        d_right = net.fn("delayed-see-right-wall?", _delayed(self._delays[2]), odo,
                         net.fn("see-right-wall?", _field(2), seen))
        s_ahead = net.fn("sonar-wall-ahead?", self.detectors._sonar_ahead, sonar, initial=False)
        corridor = net.fn("corridor?", _corridor, d_ahead, d_left, d_right, s_ahead,
                          initial=True)
        not_corridor_time = net.transduce("true-time(not corridor?)", TrueTime(),
                                          net.fn("not corridor?", _not, corridor), initial=0.0)
        min_seen = self.config.min_landmark_seen_time
        self.landmark = net.fn("landmark?", lambda t: t > min_seen, not_corridor_time,
                               initial=False)
        self.corridor = corridor
        self._d = (d_ahead, d_left, d_right)
        self._s_ahead = s_ahead

    def reset(self) -> None:
        """Forget what was seen (after a turn): the delay lines restart empty."""
        for d in self._delays:
            d.reset()

    def update(self, now: float, odometer: float, depth: Depth | None, half_width: float,
               yaw_offset: float, sonar: Sequence[float]) -> Features:
        self._odometer = odometer
        self._sonar = sonar
        self._seen = (UNKNOWN if depth is None
                      else self.detectors.measure(depth, half_width, yaw_offset))
        self.network.step(now)
        delayed = Seen(*(d.value for d in self._d))
        return Features(self._seen, delayed, bool(self._s_ahead.value),
                        bool(self.corridor.value), bool(self.landmark.value))


def _field(i: int) -> Callable[[Seen], bool | None]:
    def get(seen: Seen) -> bool | None:
        return (seen.ahead, seen.left, seen.right)[i]

    return get


def _delayed(line: DistanceDelay[bool | None]) -> Callable[[float, bool | None], bool | None]:
    """A delay line fed only with readings: an unknown one (no frame, turning) adds nothing."""

    def step(odometer: float, x: bool | None) -> bool | None:
        return line.release(odometer) if x is None else line.update(odometer, x)

    return step


def _not(x: object) -> bool:
    return not x


def _corridor(ahead: bool | None, left: bool | None, right: bool | None,
              sonar_ahead: bool) -> bool:
    return not (ahead or sonar_ahead) and left is not False and right is not False
