"""The town crier's shares: one tour of the landmarks left, cut in two (seed 7.4.1, 5.2.1).

Nearest-first (the team's assignment of the closest unvisited landmarks) is myopic: two
robots starting together in a comb's spine clear the near teeth and the near side, and one
of them then drives the length of the floor for what the other left. Instead the landmarks
are put in one tour -- depth first over the shortest-path tree from where the lowest-id robot
stands, a landmark's shallower subtrees first, so the tour ends down the deepest -- and the
tour is cut where the two robots' shares take as long, each robot driving to the nearer end
of its share and along it: the tour splitting of Frederickson, Hecht and Kim (1978), k = 2.

The split is made once, when every robot's place is known, by each robot from the same
beliefs (the map, where each robot is), so both make the same one; a robot then takes its
share in order, skipping what the team has visited. It is made again only when a teammate
comes or goes. Other team sizes are left to nearest-first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def split_tour(dist: np.ndarray, neighbours: Sequence[Sequence[int]],
               places: Mapping[int, int], left: set[int]) -> dict[int, list[int]]:
    """Robot id -> its share of ``left`` in the order to visit it, for two robots at
    ``places`` (robot id -> landmark); {} for any other number of robots."""
    if len(places) != 2 or not left:
        return {}
    first, second = sorted(places)
    tour = depth_first_tour(dist, neighbours, places[first], left)
    best: tuple[float, float, int, int] | None = None
    shares: dict[int, list[int]] = {}
    for cut in range(len(tour) + 1):
        for swap, (a, b) in enumerate(((first, second), (second, first))):
            cost_a, share_a = _driven(dist, places[a], tour[:cut])
            cost_b, share_b = _driven(dist, places[b], tour[cut:])
            score = (round(max(cost_a, cost_b), 6), round(cost_a + cost_b, 6), cut, swap)
            if best is None or score < best:
                best, shares = score, {a: share_a, b: share_b}
    return shares


def _driven(dist: np.ndarray, start: int, share: list[int]) -> tuple[float, list[int]]:
    """Metres to drive ``share`` from ``start``, entered at its nearer end; the share in
    that order."""
    if not share:
        return 0.0, []
    way = share if dist[start, share[0]] <= dist[start, share[-1]] else share[::-1]
    along = sum(float(dist[a, b]) for a, b in zip(way, way[1:], strict=False))
    return float(dist[start, way[0]]) + along, way


def depth_first_tour(dist: np.ndarray, neighbours: Sequence[Sequence[int]], root: int,
                     left: set[int]) -> list[int]:
    """``left`` in depth-first order from ``root`` over the shortest-path tree, the
    subtree whose deepest unvisited landmark is nearer first."""
    n = len(dist)
    children: dict[int, list[int]] = {i: [] for i in range(n)}
    reach = sorted((i for i in range(n) if i != root and np.isfinite(dist[root, i])),
                   key=lambda i: (float(dist[root, i]), i))
    for node in reach:
        via = min((nb for nb in neighbours[node]
                   if abs(dist[root, nb] + dist[nb, node] - dist[root, node]) < 1e-6),
                  default=None)
        if via is not None:
            children[via].append(node)
    depth = _deepest_below(dist, root, children, left)
    tour: list[int] = []
    stack = [root]
    while stack:
        node = stack.pop()
        if node in left:
            tour.append(node)
        kids = [c for c in children[node] if depth[c] >= 0]
        stack.extend(sorted(kids, key=lambda c: (depth[c] + float(dist[node, c]), c),
                            reverse=True))
    return tour


def _deepest_below(dist: np.ndarray, root: int, children: Mapping[int, list[int]],
                   left: set[int]) -> dict[int, float]:
    """Per landmark: metres down to the deepest unvisited landmark in its subtree (-1:
    none there)."""
    order, stack = [], [root]
    while stack:
        node = stack.pop()
        order.append(node)
        stack.extend(children[node])
    depth: dict[int, float] = {}
    for node in reversed(order):
        below = [depth[c] + float(dist[node, c]) for c in children[node] if depth[c] >= 0]
        depth[node] = max(below) if below else (0.0 if node in left else -1.0)
    return depth
