"""The route: the trip's destination and the next landmark to head for on the way.

The lookup table's route, or, round teammates' landmarks (7.3.4) and corridors found
blocked, a lookup vector from the robot's landmark, replanned from wherever the robot
finds itself off it; with no way round, the ordinary route.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..places import LookupTable, TopoMap, lookup_vector

FloatArray = npt.NDArray[np.float64]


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
