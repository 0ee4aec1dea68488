"""The leg: the corridor the robot drives down, from the landmark it left on a heading.

Its geometry along that heading (how far the robot is down it, how long it is to a
landmark, how wide it is), and the check that the corridor taken is the one planned.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import numpy.typing as npt

from .. import events
from ..places import TopoMap, angle_diff

FloatArray = npt.NDArray[np.float64]

CORRIDOR_CHECK_M = 3.0  # m driven on a leg when its track is compared with its heading:
CORRIDOR_OFF_DEG = 25.0  # ... this far off it ...
CORRIDOR_MATCH_DEG = 20.0  # ... and this close to another corridor's: that is the one taken

log = logging.getLogger(__name__)


class Leg:
    """From landmark ``start`` on ``heading`` (deg), begun at dead-reckoned ``origin``."""

    def __init__(self, tmap: TopoMap, start: int, heading: float, origin: FloatArray) -> None:
        self.map = tmap
        self.start = start
        self.heading = heading
        self.origin = origin
        self._checked = False  # whether the track has been compared with the heading

    def far_end(self) -> int | None:
        """The landmark the leg leads to, if the map has one that way."""
        return self.map.neighbour_towards(self.start, self.heading)

    def unit(self) -> FloatArray:
        """The leg's direction, a unit vector in dead-reckoned coordinates."""
        h = math.radians(self.heading)
        return np.array([math.cos(h), math.sin(h)])

    def along(self, k: FloatArray) -> float:
        """Metres along the leg of dead-reckoned vector ``k``."""
        h = math.radians(self.heading)
        return float(k[0] * math.cos(h) + k[1] * math.sin(h))

    def across(self, k: FloatArray) -> float:
        """Metres of dead-reckoned vector ``k`` across the leg (left positive)."""
        h = math.radians(self.heading)
        return float(-k[0] * math.sin(h) + k[1] * math.cos(h))

    def half_width(self) -> float:
        nxt = self.far_end()
        corridor = self.map.corridor(self.start, nxt) if nxt is not None else None
        return (corridor.width if corridor is not None else 1.8) / 2

    def length_to(self, j: int) -> float:
        h = math.radians(self.heading)
        d = self.map.xy[j] - self.map.xy[self.start]
        return float(d[0] * math.cos(h) + d[1] * math.sin(h))

    def square_to(self, j: int) -> bool:
        """Whether every outlet of j is at a multiple of 90 degrees from the leg's heading
        (then a wall ahead is square to it, half the width beyond the centre)."""
        return all(abs(angle_diff(o, self.heading)) % 90.0 < 1.0 for o in self.map.outlets(j))

    def reckoned_to_end(self, k: FloatArray) -> bool:
        """Dead reckoning has covered the leg, and its far end cannot be seen from this
        direction (it looks like a corridor: the map says so)."""
        nxt = self.far_end()
        if nxt is None or self.map.visible(nxt, self.heading):
            return False
        return self.along(k) >= self.length_to(nxt) - 0.3

    def follow_taken_corridor(self, k: FloatArray) -> bool:
        """Leaving a landmark the robot may have gone down a corridor next to the one it
        meant (started off the centre line beside a 45-degree opening, the corridors
        steered it): its track, not its plan, says which. Once it has driven
        ``CORRIDOR_CHECK_M`` the wrong way for the leg and right for another corridor of the
        same landmark, that corridor is the leg (True); the route is planned again at its
        end."""
        track = k - self.origin
        if self._checked or float(np.hypot(*track)) < CORRIDOR_CHECK_M:
            return False
        self._checked = True  # once a leg: the track is settled by then
        bearing = math.degrees(math.atan2(track[1], track[0]))
        if abs(angle_diff(bearing, self.heading)) <= CORRIDOR_OFF_DEG:
            return False
        taken = min(self.map.outlets(self.start),
                    key=lambda o: abs(angle_diff(o, bearing)), default=None)
        if taken is None or abs(angle_diff(taken, bearing)) > CORRIDOR_MATCH_DEG \
                or self.map.neighbour_towards(self.start, taken) is None:
            return False
        log.info("leaving %s the robot took the corridor at %.0f deg, not %.0f: following it",
                 self.map.names[self.start], taken, self.heading)
        events.emit("corridor_taken", at=self.map.names[self.start], heading=taken,
                    planned=self.heading)
        self.heading = taken
        return True
