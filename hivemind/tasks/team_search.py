"""The team's search of the map, divided without negotiating (seed 7.3.5, 5.2.1, 5.5).

Every robot keeps its own record of the corridors it has searched (a corridor
counts when the robot drove it from end to end, ``CorridorSearch.record``, between
commits its localizer believed: a doubted commit is no arrival) and shares it in the
``searched`` matrix; what the team has searched is the union of each robot's *claim*
(its own matrix, as last heard: ``TeamView.searched_by``). A robot re-broadcasts what a
teammate claimed when that teammate died (its last claim is kept: the team keeps a dead
robot's work), but not a live teammate's claim: so a claim taken back is gone from the
team. A robot takes a claim back (``retract``) when it learns the landmark it committed
to was wrong (the next leg from it never fitted the map: ``Arrival.contradicts``); its
teammates, hearing its claim without the corridor (a contradicting report), re-open it,
and the town crier's visited landmark likewise (the diagonal); a teammate in a new life
(``TeamView.lives``: rebooted, its memory lost) took nothing back. ``reopen=False`` switches
this off: every bit heard is kept and re-broadcast for ever (the tests' baseline).

Which robot searches which corridor is an optimal assignment (``Allocator``:
the Hungarian method, lowest id wins ties, hysteresis) of the corridors left
to the live robots, computed alike by every robot from shared beliefs: where
each robot is (the landmark it left and the one it heads for) and what is
searched. A corridor a teammate is driving now is its, not up for assignment
(the seed's second robot "knows that the right corridor is already being
searched by its counterpart"). The reward of a corridor for a robot is minus
the distance it has to drive to search it: to its nearer end, then along it.

The town crier (``assign_landmark``) gives each of two robots its share of one
tour of the landmarks left (``crier_route``), and falls back on the same
assignment over landmarks instead of corridors.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.sparse.csgraph import shortest_path

from hivemind.places import CorridorSearch, TopoMap
from hivemind.tasks.allocation import Allocator
from hivemind.tasks.crier_route import split_tour
from hivemind.tasks.view import TeamView, matrix_bit

Key = frozenset[int]


def distances(tmap: TopoMap) -> np.ndarray:
    """All-pairs shortest driving distances (m) along the corridors."""
    n = len(tmap)
    graph = np.zeros((n, n))
    for c in tmap.corridors:
        graph[c.a, c.b] = graph[c.b, c.a] = tmap.distance(c.a, c.b)
    return np.asarray(shortest_path(graph, directed=False))


def matrix_rows(n: int, corridors: Iterable[Key], landmarks: Iterable[int] = ()) -> list[int]:
    rows = [0] * n
    for key in corridors:
        a, b = tuple(key)
        rows[a] |= 1 << b
        rows[b] |= 1 << a
    for i in landmarks:
        rows[i] |= 1 << i
    return rows


class TeamSearch:
    def __init__(self, tmap: TopoMap, robot_id: int, margin: float = 1.0,
                 crier_split: bool = True, reopen: bool = True) -> None:
        self.map = tmap
        self.robot_id = robot_id
        self.dist = distances(tmap)
        self.own = CorridorSearch(tmap)  # what this robot searched itself
        self.team_searched: set[Key] = set()  # what the team has, as last heard
        self.visited: set[int] = set()  # landmarks this robot announced (town crier)
        self.team_visited: set[int] = set()
        self.corridors = Allocator(margin=margin)
        self.landmarks = Allocator(margin=margin)
        self.crier_split = crier_split  # the town crier's shares (crier_route); else nearest
        self.shares: dict[int, list[int]] = {}
        self._shared_by: frozenset[int] = frozenset()
        self.reopen = reopen  # a claim taken back re-opens (else all heard is kept)
        self.claims: dict[int, tuple[set[Key], set[int]]] = {}  # live teammates' claims
        self.kept: tuple[set[Key], set[int]] = (set(), set())  # dead teammates' last claims
        self._lives: dict[int, int] = {}  # teammate -> the incarnation its claim is from
        self._marked_at: dict[int, list[Key]] = {}  # landmark -> corridors its arrival marked

    # -- beliefs --------------------------------------------------------------------------
    def _decode(self, rows: tuple[int, ...]) -> tuple[set[Key], set[int]]:
        return ({c.key for c in self.map.corridors if matrix_bit(rows, c.a, c.b)},
                {i for i in range(len(self.map)) if matrix_bit(rows, i, i)})

    def _keep(self, claim: tuple[set[Key], set[int]]) -> None:
        """Keep a claim its robot can no longer take back (it died, or rebooted)."""
        self.kept[0].update(claim[0])
        self.kept[1].update(claim[1])

    def hear(self, view: TeamView) -> None:
        """What the team has searched and visited: the joint matrix (``reopen=False`` or
        no claims known), else the live teammates' claims and the dead ones' kept."""
        if not self.reopen or not (view.searched_by or self.claims or self.kept[0]
                                   or self.kept[1]):
            self.team_searched, self.team_visited = self._decode(view.searched)
            return
        alive = view.alive - {self.robot_id}
        for robot in [r for r in self.claims if r not in alive]:  # died: its work is kept
            self._keep(self.claims.pop(robot))
        for robot, rows in view.searched_by.items():
            if robot in alive:
                self._claim(robot, self._decode(rows), view.lives.get(robot))
        self.team_searched = set(self.kept[0]).union(*(c for c, _ in self.claims.values()))
        self.team_visited = set(self.kept[1]).union(*(v for _, v in self.claims.values()))

    def _claim(self, robot: int, claim: tuple[set[Key], set[int]], life: int | None) -> None:
        """A live teammate's claim now. One in a new life (rebooted, its memory lost) took
        nothing back: what it had claimed is kept, as a dead robot's work is."""
        old = self.claims.get(robot)
        if old is not None and life != self._lives.get(robot):
            self._keep(old)
        self.claims[robot] = claim
        if life is not None:
            self._lives[robot] = life

    def record(self, start: int, now: int) -> list[tuple[int, int]]:
        marked = self.own.record(start, now)
        self._marked_at[now] = [frozenset(p) for p in marked]
        return marked

    def retract(self, landmark: int) -> list[Key]:
        """The commit to ``landmark`` was wrong: the corridors its arrival marked are
        unsearched again, and the landmark unannounced (the town crier goes back)."""
        if not self.reopen:
            return []
        keys = self._marked_at.pop(landmark, [])
        self.own.unsearched.update(keys)
        self.visited.discard(landmark)
        return keys

    def own_searched(self) -> set[Key]:
        """The corridors this robot's own record has searched."""
        return {c.key for c in self.map.corridors} - self.own.unsearched

    def searched(self) -> set[Key]:
        return self.own_searched() | self.team_searched

    def unsearched(self) -> list[Key]:
        done = self.searched()
        return [c.key for c in self.map.corridors if c.key not in done]

    def is_visited(self, landmark: int) -> bool:
        return landmark in self.visited or landmark in self.team_visited

    def shared_matrix(self, slots: int | None = None) -> tuple[int, ...]:
        """This robot's ``searched`` value: its own record and what dead teammates claimed
        (``reopen=False``: all it heard), a row per landmark (``slots`` rows when the
        team's tables are larger than the map)."""
        mine = self.own_searched()
        if self.reopen and self.claims:
            corridors, landmarks = mine | self.kept[0], self.visited | self.kept[1]
        else:
            corridors, landmarks = mine | self.team_searched, self.visited | self.team_visited
        return tuple(matrix_rows(max(slots or 0, len(self.map)), corridors, landmarks))

    # -- where the robots are ---------------------------------------------------------------
    @staticmethod
    def position(place: tuple[int | None, int | None]) -> int | None:
        src, dst = place
        return dst if dst is not None else src

    def _positions(self, view: TeamView, here: int) -> dict[int, int]:
        out = {self.robot_id: here}
        for robot, place in view.places.items():
            pos = self.position(place)
            if robot != self.robot_id and pos is not None and 0 <= pos < len(self.map):
                out[robot] = pos
        return out

    def _claimed(self, view: TeamView) -> set[Key]:
        """Corridors teammates are driving now."""
        out: set[Key] = set()
        for robot, (src, dst) in view.places.items():
            if robot != self.robot_id and src is not None and dst is not None and src != dst \
                    and self.map.corridor(src, dst) is not None:
                out.add(frozenset((src, dst)))
        return out

    # -- assignments ---------------------------------------------------------------------------
    def next_location(self, view: TeamView, here: int,
                      watched: frozenset[Key] = frozenset()) -> int | None:
        """The landmark this robot should head for to search its share, or None when the
        whole map is searched (but for the ``watched`` corridors: a teammate sees down them)."""
        left = [k for k in self.unsearched() if k not in watched]
        if not left:
            return None
        claimed = self._claimed(view)
        free = [k for k in left if k not in claimed] or left
        positions = self._positions(view, here)
        rewards = {r: [-self._search_cost(pos, k) for k in free] for r, pos in positions.items()}
        assigned = self.corridors.update(free, rewards).get(self.robot_id)
        mine = assigned if isinstance(assigned, frozenset) else min(
            free, key=lambda k: self._search_cost(here, k))  # more robots than corridors
        return self._entry(here, mine)

    def _search_cost(self, pos: int, key: Key) -> float:
        a, b = tuple(key)
        return float(min(self.dist[pos, a], self.dist[pos, b]) + self.dist[a, b])

    def _entry(self, here: int, key: Key) -> int:
        a, b = tuple(key)
        if here == a:
            return b
        if here == b:
            return a
        return a if self.dist[here, a] <= self.dist[here, b] else b

    def assign_landmark(self, view: TeamView, here: int) -> int:
        """Town crier: the unvisited landmark for this robot (``here`` when all are visited):
        the next of its share of the split tour (``crier_route``), and once that is done,
        or with no split, the team's assignment of the nearest."""
        n = len(self.map)
        left = [i for i in range(n) if not self.is_visited(i)]
        if not left:
            return here
        share = self._share(view, here, left) if self.crier_split else None
        if share is not None:
            return share
        positions = self._positions(view, here)
        rewards = {r: [-float(self.dist[pos, g]) for g in left] for r, pos in positions.items()}
        mine = self.landmarks.update(left, rewards).get(self.robot_id)
        if isinstance(mine, int):
            return mine
        return min(left, key=lambda g: float(self.dist[here, g]))  # more robots than landmarks

    def _share(self, view: TeamView, here: int, left: list[int]) -> int | None:
        """The next landmark of this robot's share of the split tour; None when its share
        is done or there is no split (nearest-first then)."""
        team = frozenset(view.alive) | {self.robot_id}
        if team != self._shared_by:
            # Where each robot set out from (the landmark it left), not where it heads: the
            # first to decide is on its way before the other does, and both must cut alike.
            starts = {r: src for r, (src, _) in view.places.items()
                      if src is not None and 0 <= src < len(self.map)}
            starts[self.robot_id] = here
            if not team <= set(starts):
                return None  # a teammate's place is not known yet: no split to agree on
            self.shares = split_tour(self.dist, [self.map.neighbours(i)
                                                 for i in range(len(self.map))],
                                     {r: starts[r] for r in team}, set(left))
            self._shared_by = team
        return next((g for g in self.shares.get(self.robot_id, []) if g in left), None)
