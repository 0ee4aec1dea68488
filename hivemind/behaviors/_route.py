"""The route: the trip's destination, the next landmark to head for, and the next leg.

The lookup table's route, or, round teammates' landmarks (7.3.4) and corridors found
blocked, a lookup vector from the robot's landmark, replanned from wherever the robot
finds itself off it; with no way round, the ordinary route.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .. import events
from ..places import LookupTable, TopoMap, lookup_vector
from ._leg import Leg
from ._position import Position

FloatArray = npt.NDArray[np.float64]

TURN_BACK_M = 3.0  # a new destination this much nearer back the way it came: turn round now,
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
        arrived, not on a leg); None when it is at the destination or has no way on.

        Off its landmark (it closed in on a target), even one it is sent back to, the leg
        starts from the corridor it stands in (``_rejoin``): a guard that had closed in 4 m
        down a corridor took itself for at its post again, and the intruder walked out
        past it."""
        dest = self.destination
        assert dest is not None
        if standing:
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
        landmark (it is re-anchored there if that is not the one it last arrived at)."""
        if position.away() < leave_distance:
            return None
        node, ahead = position.whereabouts(leave_distance)
        if node == ahead:
            if node != position.current:
                position.reanchor(node)
            return None
        here = position.here()
        end = min((node, ahead), key=lambda e: (self.way(here, e, dest), e))
        start = ahead if end == node else node
        position.reanchor(start)
        events.emit("rejoined", corridor=[self.map.names[start], self.map.names[end]])
        return self.map.heading(start, end)

    def back_is_shorter(self, position: Position, leg: Leg, dest: int) -> bool:
        """``TURN_BACK_FROM_M`` down a leg, the way to ``dest`` back through the leg's start
        is ``TURN_BACK_M`` shorter than on through its far end."""
        ahead = leg.far_end()
        if ahead is None or dest == ahead or position.away() < TURN_BACK_FROM_M:
            return False
        here = position.here()
        return self.way(here, leg.start, dest) + TURN_BACK_M < self.way(here, ahead, dest)
