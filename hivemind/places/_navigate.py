"""Landmark-to-landmark navigation tables (seed 7.3.3 and 7.3.4).

The lookup table: each landmark in turn is the root of a breadth-first walk
over the map (cycles ignored: a landmark already reached is not entered
again). When the walk first reaches a landmark, if its parent is the root the
direction from the root to it is recorded; otherwise the parent's entry is
copied. ``table[root][dest]`` is then the absolute heading (degrees) to face
at ``root`` to get to ``dest``, a Theta(1) lookup; the table takes O(N^2) space
and O(N^2 + N E) time to build, once. Neighbours are walked in the map file's
order, so ties between equally short routes are broken the same way on every
robot.

Around a blocked landmark (a teammate standing there, 7.3.4): a breadth-first
walk from the robot's landmark with the blocked one and its links removed
gives a *lookup vector*: for each landmark on the path to the destination the
next landmark to go to (the direction then comes from the ordinary table),
and every other landmark points to itself, meaning "replan from here".
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from ._map import TopoMap


def _bfs_parents(tmap: TopoMap, root: int, blocked: frozenset[int] = frozenset(),
                 cut: frozenset[frozenset[int]] = frozenset()) -> dict[int, int]:
    parent = {root: root}
    queue = deque([root])
    while queue:
        node = queue.popleft()
        for nb in tmap.neighbours(node):
            if nb not in parent and nb not in blocked and frozenset((node, nb)) not in cut:
                parent[nb] = node
                queue.append(nb)
    return parent


@dataclass(frozen=True)
class LookupTable:
    """``heading[root][dest]`` (degrees, None for dest == root) and ``next_hop[root][dest]``."""

    heading: tuple[tuple[float | None, ...], ...]
    next_hop: tuple[tuple[int, ...], ...]

    @classmethod
    def build(cls, tmap: TopoMap) -> LookupTable:
        n = len(tmap)
        headings: list[tuple[float | None, ...]] = []
        hops: list[tuple[int, ...]] = []
        for root in range(n):
            head: list[float | None] = [None] * n
            hop = list(range(n))
            parent = {root: root}
            queue = deque([root])
            while queue:
                node = queue.popleft()
                for nb in tmap.neighbours(node):
                    if nb in parent:
                        continue  # a cycle
                    parent[nb] = node
                    if node == root:
                        head[nb] = tmap.heading(root, nb)
                        hop[nb] = nb
                    else:
                        head[nb] = head[node]
                        hop[nb] = hop[node]
                    queue.append(nb)
            headings.append(tuple(head))
            hops.append(tuple(hop))
        return cls(tuple(headings), tuple(hops))

    def direction(self, root: int, dest: int) -> float | None:
        return self.heading[root][dest]

    def path(self, root: int, dest: int) -> list[int]:
        """The landmarks visited from root to dest, both included."""
        out = [root]
        while out[-1] != dest:
            nxt = self.next_hop[out[-1]][dest]
            if nxt == out[-1]:
                raise ValueError(f"no route from landmark {root} to {dest}")
            out.append(nxt)
        return out


def lookup_vector(tmap: TopoMap, root: int, dest: int, blocked: frozenset[int],
                  cut: frozenset[frozenset[int]] = frozenset()) -> tuple[int, ...]:
    """The 7.3.4 lookup vector to ``dest`` avoiding ``blocked`` (and the corridors in
    ``cut``, each a pair of landmarks: one found blocked): next landmark, or itself."""
    vector = list(range(len(tmap)))
    parent = _bfs_parents(tmap, root, blocked - {root}, cut)
    if dest not in parent:
        return tuple(vector)
    node = dest
    while node != root:
        vector[parent[node]] = node
        node = parent[node]
    return tuple(vector)


def trapping_path(tmap: TopoMap, root: int, dest: int, blocked: frozenset[int]) -> list[int]:
    """The landmarks from root to dest avoiding ``blocked`` (empty when there is no way)."""
    vector = lookup_vector(tmap, root, dest, blocked)
    path = [root]
    while path[-1] != dest:
        nxt = vector[path[-1]]
        if nxt == path[-1]:
            return []
        path.append(nxt)
    return path
