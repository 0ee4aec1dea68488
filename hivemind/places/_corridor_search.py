"""Searching the map corridor by corridor (seed 7.3.5).

A target is far more likely to be in a corridor than at a landmark, so the
search records unsearched *corridors*. Its three steps:

1. choose a landmark (``next_location``): none if every corridor is searched;
   the other end of an unsearched corridor at the current landmark if there
   is one; otherwise a breadth-first walk outwards from the current landmark
   (each landmark examined once, so loops in the map cannot trap it) to the
   first landmark that anchors an unsearched corridor;
2. travel towards it with the navigation system; this step ends at *any*
   landmark the robot reaches;
3. record (``record(start, now)``): the corridor between the landmark the
   trip started at and the one reached is searched; failing that, if some
   landmark joins them by two corridors, the localization is taken to have
   missed it and both are searched; otherwise nothing is recorded.
"""

from __future__ import annotations

from collections import deque

from ._map import TopoMap


class CorridorSearch:
    def __init__(self, tmap: TopoMap) -> None:
        self.map = tmap
        self.unsearched: set[frozenset[int]] = {c.key for c in tmap.corridors}
        self.log: list[tuple[int, int]] = []  # corridors as they are marked searched

    @property
    def done(self) -> bool:
        return not self.unsearched

    def _unsearched_at(self, node: int) -> int | None:
        for nb in self.map.neighbours(node):
            if frozenset((node, nb)) in self.unsearched:
                return nb
        return None

    def next_location(self, current: int) -> int | None:
        """Step 1: the landmark to travel towards next, or None when all is searched."""
        if not self.unsearched:
            return None
        other = self._unsearched_at(current)
        if other is not None:
            return other
        examined = {current}
        queue: deque[int] = deque()
        node = current
        while True:
            for nb in self.map.neighbours(node):
                if nb not in examined:
                    examined.add(nb)
                    queue.append(nb)
            if not queue:
                return None  # unsearched corridors unreachable from here
            node = queue.popleft()
            if self._unsearched_at(node) is not None:
                return node

    def record(self, start: int, now: int) -> list[tuple[int, int]]:
        """Step 3: mark what the trip from ``start`` to ``now`` searched; returns it."""
        marked: list[tuple[int, int]] = []
        if start == now:
            pairs: list[tuple[int, int]] = []
        elif self.map.corridor(start, now) is not None:
            pairs = [(start, now)]
        else:
            pairs = []
            for mid in self.map.neighbours(start):
                if self.map.corridor(mid, now) is not None:
                    pairs = [(start, mid), (mid, now)]
                    break
        for a, b in pairs:
            key = frozenset((a, b))
            if key in self.unsearched:
                self.unsearched.discard(key)
                marked.append((a, b))
        self.log += marked
        return marked
