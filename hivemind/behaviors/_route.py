"""The route: the trip's destination, the next landmark to head for, and the next leg.

The lookup table's route, or, round teammates' landmarks (7.3.4) and corridors found
blocked, a lookup vector from the robot's landmark, replanned from wherever the robot
finds itself off it; with no way round, the ordinary route.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .. import events
from ..places import LookupTable, TopoMap, angle_diff, lookup_vector
from ._leg import Leg
from ._position import Position

FloatArray = npt.NDArray[np.float64]

TURN_BACK_M = 3.0  # a new destination this much nearer back the way it came: turn round now,
UNSURE_AFTER_M = 25.0  # dead-reckoned this far since its last landmark, a robot near one by
# its reckoning is not known to be at it (the doubt's 4 % a metre: a metre either way)
CAME_DOWN_DEG = 45.0  # ... and drives into it down the corridor it faces along, this near
TURN_BACK_FROM_M = 2.0  # once this far down the leg (nearer, it turned on the spot in the
# mouth of a diagonal corridor, took itself for at the landmark, and drove into the wall)


class Route:
    """Where the trip goes, what it goes round, and which way from each landmark."""

    def __init__(self, tmap: TopoMap) -> None:
        self.map = tmap
        self.table = LookupTable.build(tmap)
        self.destination: int | None = None
        self.avoid: frozenset[int] = frozenset()
        self._vector: tuple[int, ...] | None = None  # the 7.3.4 lookup vector, when avoiding
        self._keep_clear: frozenset[int] = frozenset()  # see ``keep_clear``
        self._blocked: dict[frozenset[int], float] = {}  # corridor -> until when it is blocked
        self.unsure_after_m = UNSURE_AFTER_M  # math.inf: near a landmark is at it, however far

    def set(self, destination: int | None, avoid: frozenset[int]) -> bool:
        """Make for ``destination`` round ``avoid``; False if that was the trip already."""
        if destination == self.destination and avoid == self.avoid:
            return False
        self.destination = destination
        self.avoid = avoid
        self._vector = None
        return True

    def keep_clear(self, landmarks: frozenset[int]) -> None:
        if landmarks != self._keep_clear:
            self._keep_clear = landmarks
            self._vector = None

    def block(self, corridor: frozenset[int], until: float) -> None:
        """Go round ``corridor`` (where there is a way round) until then."""
        self._blocked[corridor] = until
        self._vector = None

    def next_hop(self, current: int, dest: int, now: float) -> int:
        """The landmark to head for next: the table's route, or the lookup vector's."""
        cut = frozenset(k for k, until in self._blocked.items() if until > now)
        avoid = (self.avoid | self._keep_clear) - {dest, current}
        if not avoid and not cut:
            return dest
        if self._vector is None or self._vector[current] == current:
            self._vector = lookup_vector(self.map, current, dest, avoid, cut)
        nxt = self._vector[current]
        return dest if nxt == current else nxt  # no way around: the ordinary route

    def heading(self, current: int, dest: int, now: float) -> float | None:
        """The heading (deg) out of ``current`` for ``dest``; None if there is none."""
        return self.table.direction(current, self.next_hop(current, dest, now))

    def way(self, here: FloatArray, end: int, dest: int) -> float:
        """Metres from ``here`` to ``dest`` by landmark ``end``: straight to it (a corridor
        end), then the table's route."""
        route = self.table.path(end, dest)
        return float(np.hypot(*(self.map.xy[end] - here))) + sum(
            self.map.distance(a, b) for a, b in zip(route, route[1:], strict=False))

    def next_leg(self, position: Position, standing: bool, now: float,
                 leave_distance: float) -> float | None:
        """The heading (deg) of the next leg from where the robot is (``standing``: idle or
        arrived; else turning on the spot); None when it is at the destination or has no
        way on.

        Off its landmark (it closed in on a target), even one it is sent back to, the leg
        starts from the corridor it stands in (``_rejoin``): a guard that had closed in 4 m
        down a corridor took itself for at its post again, and the intruder walked out
        past it. So does one sent, in mid-turn, to the landmark it is anchored at: a sentry
        rejoined its corridor 3.6 m from the end it was then anchored at, was sent to that
        end while it turned, took itself for there, and stood 3.4 m from the intruder for
        280 s (office-13-s1130033954 at seed). Other re-plans in mid-turn keep the anchor:
        re-anchored each time, a find robot's next corridor (chosen from its landmark)
        flipped between two every cycle, and the robot turned on the spot."""
        dest = self.destination
        assert dest is not None
        if standing or dest == position.current:
            rejoined = self._rejoin(position, dest, leave_distance)
            if rejoined is not None:
                return rejoined
        if dest == position.current:
            return None
        return self.heading(position.current, dest, now)

    def _rejoin(self, position: Position, dest: int, leave_distance: float) -> float | None:
        """Off its landmark (it closed in on a target, or stopped halfway down a leg), the
        robot starts from the corridor it stands in: to whichever end serves the trip
        better, as a leg from the other end (its heading). None when it stands at a
        landmark (it is re-anchored there if that is not the one it last arrived at); near
        one only by a long reckoning, it is in the corridor it faces the landmark down
        (``_came_down``)."""
        if position.away() < leave_distance:
            return None
        node, ahead = position.whereabouts(leave_distance)
        if node == ahead:
            came_by = self._came_down(position, node)
            if came_by is None:
                if node != position.current:
                    position.reanchor(node)
                return None
            node, ahead = came_by, node
        here = position.here()
        end = min((node, ahead), key=lambda e: (self.way(here, e, dest), e))
        start = ahead if end == node else node
        position.reanchor(start)
        events.emit("rejoined", corridor=[self.map.names[start], self.map.names[end]])
        return self.map.heading(start, end)

    def _came_down(self, position: Position, node: int) -> int | None:
        """Near ``node`` only by a long reckoning (``unsure_after_m``), the far end of the
        corridor it faces ``node`` down: it is in that corridor, and a leg into ``node``
        finds the centre (the side sonars' openings) where reckoning cannot. A sentry that
        followed the intruder 88 m without a landmark took itself for at the corner 2 m
        short of it, turned for the side corridor there, and drove into the corner's wall
        for 80 s (L-21-s1100033003 at seed). None where it is sure enough, or faces no
        corridor into ``node``."""
        if position.reckoner.since_anchor < self.unsure_after_m:
            return None
        heading = math.degrees(position.reckoner.heading)
        ways = [(abs(angle_diff(self.map.heading(n, node), heading)), n)
                for n in self.map.neighbours(node)]
        off, came_by = min(ways, default=(math.inf, None))
        return came_by if off <= CAME_DOWN_DEG else None

    def back_is_shorter(self, position: Position, leg: Leg, dest: int) -> bool:
        """``TURN_BACK_FROM_M`` down a leg, the way to ``dest`` back through the leg's start
        is ``TURN_BACK_M`` shorter than on through its far end."""
        ahead = leg.far_end()
        if ahead is None or dest == ahead or position.away() < TURN_BACK_FROM_M:
            return False
        here = position.here()
        return self.way(here, leg.start, dest) + TURN_BACK_M < self.way(here, ahead, dest)
