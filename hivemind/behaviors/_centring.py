"""Centring: from an arrival's start to the landmark's centre, where the robot localizes.

The detectors fire a little before the landmark's centre (a diagonal corridor opens the
wall 2 m early); the robot drives on to where the motion model puts the centre (or, with
a wall ahead, to where the front sonar puts it, or where the side sonars found the
landmark's side opening). It brakes for that point at a steady ``CENTRING_DECEL`` (for a
wall or a teammate ahead too, to follow-corridor's stopping distance), not at a speed in
proportion to the way left, which crept the last half metre.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from .. import events
from ..control import Behavior, behavior
from ..perception import Depth
from ..places import TopoMap
from ._follow import FollowCorridor, front_distance
from ._leg import Leg
from ._position import Fix
from ._sensed import Sensed
from ._sides import SideSonars, side_openings

FloatArray = npt.NDArray[np.float64]

CENTRING_DECEL = 0.5  # m/s^2 the robot brakes at for a landmark's centre (the base: 1.0)
RECENTRE_M = 0.6  # the side sonars move a landmark's centre only when they disagree more
EXTEND_M = 0.3  # no side opening yet where one should be: centre on this much further ...
MAX_EXTEND_M = 2.6  # ... up to this far past the dead-reckoned centre
BLIND_AHEAD_M = 1.0  # lost: a landmark's centre lies about this far past where landmark? rose
BLIND_HALF_WIDTH_M = 0.9  # ... and half the usual corridor past a side opening's edge


class Centring:
    """The landmark an arrival is centring on, and where its centre is (dead-reckoned)."""

    def __init__(self, tmap: TopoMap, speed: float, max_centring: float) -> None:
        self.map = tmap
        self.speed = speed  # m/s at most
        self.max_centring = max_centring  # m an arrival may still have to go to the centre
        self.target: FloatArray = np.zeros(2)
        self.candidate: int | None = None
        self.cause = ""  # what started the arrival: "landmark?", "dead-reckoned", "wall"
        self.deadline = math.inf
        self._extended = 0.0  # m the centre has been moved on for want of a side opening
        self._reckoned = 0.0  # m along the leg to the centre, by dead reckoning
        self._fixed: float | None = None  # m along the leg to the centre, by the sonar
        self.sides = SideSonars()

    def watch_sides(self, s: Sensed, leg: Leg, k: FloatArray, heading: float,
                    centring: bool) -> None:
        """The side sonars down ``leg`` at dead-reckoned ``k`` and ``heading`` (rad); while
        ``centring``, each opening they find may move the centre (``recentre``)."""
        on_opening = (lambda: self.recentre(leg)) if centring else (lambda: None)
        yaw_off = math.remainder(heading - math.radians(leg.heading), 2 * math.pi)
        self.sides.watch(s, leg.along(k), leg.half_width(), yaw_off, on_opening)

    def begin(self, leg: Leg, candidate: int, k: FloatArray, sonar: Sequence[float],
              t: float, cause: str) -> None:
        """Centre on ``candidate`` from dead-reckoned ``k``: where its centre is from the
        leg's start; with a wall square ahead the front sonar says how far along it is."""
        target = self.map.xy[candidate] - self.map.xy[leg.start]
        u = leg.unit()
        remaining = float((target - k) @ u)
        self._fixed = None
        if leg.square_to(candidate) and self.map.expected_walls(candidate, leg.heading).ahead:
            front = front_distance(sonar)
            if front < 3.0:
                by_sonar = front - self.map.width_at(candidate) / 2
                if abs(by_sonar - remaining) < 0.8:
                    target = target + (by_sonar - remaining) * u
                    remaining = by_sonar
                    self._fixed = float(target @ u)
        if remaining > self.max_centring:
            target = target - (remaining - self.max_centring) * u
            self._fixed = None
        self.target = target
        self.candidate, self._extended = candidate, 0.0
        self._reckoned = float(target @ u)
        self.deadline = t + 3.0 + max(0.0, remaining) / 0.15
        self.cause = cause

    def begin_blind(self, leg: Leg, k: FloatArray, sonar: Sequence[float], t: float,
                    cause: str) -> None:
        """Centre on no landmark in particular (the robot is lost): half a corridor short of
        a wall ahead, else ``BLIND_AHEAD_M`` on from an opening (a side opening the side
        sonars find moves it: ``recentre``), where a wall stopped it otherwise."""
        ahead = BLIND_AHEAD_M if cause == "landmark?" else 0.0
        front = front_distance(sonar)
        if cause == "landmark?" and front < 3.0:
            ahead = max(0.0, front - BLIND_HALF_WIDTH_M)
        self.target = k + ahead * leg.unit()
        self.candidate, self._extended, self._fixed = None, 0.0, None
        self._reckoned = float(self.target @ leg.unit())
        self.deadline = t + 3.0 + ahead / 0.15
        self.cause = cause

    def to_go(self, leg: Leg, k: FloatArray) -> float:
        """Metres along the leg from dead-reckoned ``k`` to the centre."""
        return leg.along(self.target - k)

    def due(self, leg: Leg, k: FloatArray, t: float,
            stopped: Callable[[], bool]) -> bool:
        """Time to localize: at the centre, past the deadline, or ``stopped`` (at a wall).
        At the dead-reckoned centre with a side opening still to come, the centre moves
        on instead (``extend_for_opening``)."""
        along = self.to_go(leg, k)
        late = t > self.deadline
        if along <= 0.02 and not late and self.extend_for_opening(leg):
            return False
        return along <= 0.02 or late or stopped()

    def _sonar_centre(self, leg: Leg) -> float | None:
        """Metres along the leg to the centre, by the latest opening on a side where the
        landmark opens (half that corridor's width past its edge), if one is near enough
        to dead reckoning's to be this landmark's; else None."""
        if self.candidate is None:  # lost: the corridor's width is not known, the usual one
            return next((at + BLIND_HALF_WIDTH_M for _, at in reversed(self.sides.openings)
                         if abs(at + BLIND_HALF_WIDTH_M - self._reckoned) <= MAX_EXTEND_M),
                        None)
        widths = dict(side_openings(self.map, self.candidate, leg.heading))
        for side, at in reversed(self.sides.openings):
            if side in widths and abs(at + widths[side] / 2 - self._reckoned) <= MAX_EXTEND_M:
                return at + widths[side] / 2
        return None

    def recentre(self, leg: Leg) -> None:
        """Move the target to the side sonars' centre when that is more than ``RECENTRE_M``
        from where it is."""
        centre = self._sonar_centre(leg)
        if centre is None:
            return
        u = leg.unit()
        shift = centre - float(self.target @ u)
        self._fixed = centre  # measured, if not followed: the odometry's calibration uses it
        if abs(shift) > RECENTRE_M:
            self.target = self.target + shift * u
            events.emit("recentred", at=self.map.name_of(self.candidate), by_m=round(shift, 2))

    def fix(self, leg: Leg) -> Fix | None:
        """The candidate, with how far dead reckoning ran ahead of where the sonar put its
        centre (m along the leg), when the sonar placed the centre (a wall square ahead,
        the side opening's edge); None otherwise (the centre is dead reckoning's)."""
        if self.candidate is None or self._fixed is None:
            return None
        return self.candidate, self._fixed - leg.length_to(self.candidate), leg.unit()

    def extend_for_opening(self, leg: Leg) -> bool:
        """At the dead-reckoned centre with no side opening seen where the landmark has one:
        the centre is further on (up to ``MAX_EXTEND_M``)."""
        if self.candidate is None or self._extended >= MAX_EXTEND_M \
                or not side_openings(self.map, self.candidate, leg.heading) \
                or self._sonar_centre(leg) is not None:
            return False
        self.target = self.target + EXTEND_M * leg.unit()
        self._extended += EXTEND_M
        self.deadline += 2.0
        return True

    def drive(self, leg: Leg, k: FloatArray, heading: float, limit: float) -> Behavior:
        """Drive to the centre from ``k``, no faster than ``limit`` (follow-corridor's)."""
        to_go = self.target - k
        along = leg.along(to_go)
        legr = math.radians(leg.heading)
        # Steer for the point, but never more than 25 degrees off the leg's heading: the
        # point is dead-reckoned, the corridor is real.
        bearing = math.remainder(math.atan2(to_go[1], to_go[0]) - legr, 2 * math.pi)
        if along < 0.3:
            bearing = 0.0
        bearing = max(-math.radians(25), min(math.radians(25), bearing))
        err = math.remainder(legr + bearing - heading, 2 * math.pi)
        w = max(-1.0, min(1.0, 2.5 * err))
        # Braking at a steady CENTRING_DECEL: a speed in proportion to the distance left
        # crept the last 0.3 m for 2-3 s at every landmark.
        v = min(self.speed, math.sqrt(2 * CENTRING_DECEL * max(along, 0.0)) + 0.03, limit)
        if abs(err) > math.radians(40):
            v = 0.0
        return behavior(True, w, v)


def braking_speed(follow: FollowCorridor, depth: Depth | None, sonar: Sequence[float],
                  max_speed: float) -> float:
    """Follow-corridor's stop for what is ahead (``room``), braked for at a steady
    ``CENTRING_DECEL`` rather than its ``alpha_t`` per metre: the landmark at a dead end
    or a T lies just short of that stop, and the proportional law crept the last half
    metre for 3 s."""
    room = follow.room(depth, sonar)
    return min(max_speed, math.sqrt(2 * CENTRING_DECEL * room))
