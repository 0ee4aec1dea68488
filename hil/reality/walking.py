"""Passersby and clutter, as plans and steering: where people walk, stand and step aside,
and where the bins and chairs stand (pure geometry and numpy, no pybullet).

Theory of operation. People walk the *walkable* part of the corridor graph: corridors wide
enough for a person and a robot to pass each other (``pass_width``) and long enough to have
some corridor between their junctions (``MIN_RUN_M``). A walker follows one corridor (a
*leg*, from one landmark to the next) at its own speed, drawn once in ``SPEED_M_S``, at its
own lane: an offset to the right of the centre line, drawn between the centre and a quarter
of the width (people keep right, more or less). At each landmark it picks the next leg at
random (never back the way it came, unless it is a dead end) and may pause there, as a
person stops at an office door. A standing group is a few people against a junction's wall
for a while; then each walks off.

Stepping aside: a robot within ``YIELD_M`` ahead in its corridor makes a person go to the
wall on its right (as far as the clutter there lets it) and, if the robot still does not
fit past, stop; after ``PATIENCE_S`` of waiting it turns back. Another person, the
intruder or a ball ahead is passed on whichever side fits, the right preferred (two
people meeting both keep right and pass). Clutter narrows the room a lane may use.

Clutter stands against the walls between junctions (never in a junction's square, so never
on a landmark or across an alcove), one side at a time (no two pieces face each other), and
never where it would leave less than a robot's diameter and a margin of free corridor; never
on a ball or a robot's start.

Every random choice comes from ``hil.reality.spec.draw`` with keys naming what is drawn
(``"people"``, ``"clutter"``, a person's index), so the replicas of the render workers draw
the same plans from the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hil.reality.spec import PeopleRealism, draw
from hivemind.worldfile import COLOURS, Corridor, WorldSpec

Point = tuple[float, float]

# Anthropometry: Pheasant & Haslegrave, Bodyspace (3rd ed.), British adults 19-65: bideltoid
# shoulder breadth, 50th percentile, men 465 mm, women 395 mm; stature 1755 and 1625 mm.
SHOULDER_M = 0.45
RADIUS_M = SHOULDER_M / 2
HEIGHT_M = 1.70
DEPTH_M = 0.25  # chest depth (the body's visual front to back)
# Bohannon 1997 (Age and Ageing 26:15): mean comfortable gait speed 1.27-1.46 m/s by age and
# sex; indoor walkers stroll slower (a phone, a door to find): drawn uniformly per person.
SPEED_M_S = (0.8, 1.4)
YIELD_M = 1.0  # a robot this near ahead (gap between the bodies) makes a person step aside
CLEAR_M = 0.10  # what a person keeps from a wall or a body it passes
PATIENCE_S = 4.0  # how long a person waits for a robot that does not let it pass
LOOK_M = 1.5  # how far ahead a person looks for what it must walk round
AHEAD_M = 0.6  # the point on its lane a person walks toward, this far along
MIN_RUN_M = 1.0  # a walkable corridor has at least this between its junctions' squares
ROBOT_MARGIN_M = 0.15  # clutter leaves a robot's diameter and this each side
TURN_AT_M = 0.15  # a walker this near its leg's end takes the next leg

NEUTRAL_TOPS = ((0.08, 0.08, 0.09), (0.30, 0.30, 0.32), (0.55, 0.55, 0.56), (0.90, 0.90, 0.88),
                (0.76, 0.70, 0.58), (0.12, 0.14, 0.30), (0.35, 0.24, 0.16), (0.55, 0.50, 0.36))
TROUSERS = ((0.16, 0.22, 0.38), (0.08, 0.08, 0.09), (0.35, 0.35, 0.37), (0.60, 0.54, 0.40))
SKIN = ((0.87, 0.72, 0.60), (0.72, 0.55, 0.42), (0.50, 0.36, 0.26), (0.32, 0.22, 0.16))


@dataclass(frozen=True)
class ClutterKind:
    name: str
    along: float  # m along the wall
    depth: float  # m out from the wall
    height: float
    rgb: tuple[float, float, float]


# Office furniture of common sizes: a waste bin, a recycling bin, a stacking chair, a
# free-standing notice board (its base's footprint).
CLUTTER_KINDS = (
    ClutterKind("bin", 0.35, 0.35, 0.60, (0.20, 0.20, 0.22)),
    ClutterKind("recycling bin", 0.45, 0.45, 0.80, (0.15, 0.30, 0.55)),
    ClutterKind("chair", 0.50, 0.50, 0.85, (0.45, 0.10, 0.10)),
    ClutterKind("notice board", 0.90, 0.30, 1.50, (0.60, 0.45, 0.30)),
)


@dataclass(frozen=True)
class ClutterPiece:
    """One piece against a wall: ``corridor`` from ``a`` toward ``b``, ``s`` its centre along
    it, ``side`` +1 on the left of a->b, -1 on the right."""

    kind: ClutterKind
    corridor: Corridor
    s: float
    side: int
    xy: Point  # its centre
    yaw: float  # the corridor's heading (radians)


@dataclass
class Walker:
    """One passerby's plan and state (``steer`` moves it)."""

    index: int
    speed: float
    lane: float  # preferred offset, m, to the right of the centre line
    frm: str
    to: str
    start: Point
    top: tuple[float, float, float]
    trousers: tuple[float, float, float]
    skin: tuple[float, float, float]
    standing_until: float = 0.0  # a group member stands (or a walker pauses) till then
    waited: float = 0.0  # seconds spent waiting for a robot
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))


def pass_width(robot_diameter: float) -> float:
    """The narrowest corridor a person and a robot pass each other in."""
    return SHOULDER_M + robot_diameter + 3 * CLEAR_M


def walkable(spec: WorldSpec, robot_diameter: float) -> list[Corridor]:
    """The corridors people walk: wide enough to pass a robot, long enough to walk."""
    return [c for c in spec.corridors if c.width >= pass_width(robot_diameter)
            and spec.corridor_length(c) - c.width >= MIN_RUN_M]


def people_problem(spec: WorldSpec, people: PeopleRealism, robot_diameter: float) -> str | None:
    """Why ``people`` cannot be put in ``spec`` (None: they can)."""
    if people.passersby_per_100m <= 0 and people.groups_per_100m <= 0:
        return None
    if walkable(spec, robot_diameter):
        return None
    return (f"{spec.source} has nowhere to walk: no corridor is {pass_width(robot_diameter):.2f}"
            f" m wide (a person and a robot passing) with {MIN_RUN_M:g} m between its junctions")


# -- geometry of a leg ---------------------------------------------------------------------

def _frame(spec: WorldSpec, frm: str, to: str) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         float]:
    a = np.array(spec.landmarks[frm].xy)
    b = np.array(spec.landmarks[to].xy)
    length = float(np.hypot(*(b - a)))
    u = (b - a) / length
    return a, u, np.array([-u[1], u[0]]), length


def _corridor(spec: WorldSpec, x: str, y: str) -> Corridor:
    return next(c for c in spec.corridors if c.key == frozenset((x, y)))


def _graph(corridors: Sequence[Corridor]) -> dict[str, list[str]]:
    graph: dict[str, list[str]] = {}
    for c in corridors:
        graph.setdefault(c.a, []).append(c.b)
        graph.setdefault(c.b, []).append(c.a)
    return {k: sorted(v) for k, v in graph.items()}


# -- clutter ---------------------------------------------------------------------------------

def place_clutter(spec: WorldSpec, seed: int, per_10m: float, robot_diameter: float,
                  avoid: Sequence[tuple[Point, float]]) -> list[ClutterPiece]:
    """Clutter along the walls, ``per_10m`` pieces a 10 m of corridor; ``avoid``: (point,
    radius) a piece must stay clear of (balls, robots' starts)."""
    if per_10m <= 0 or not spec.corridors:
        return []
    rng = draw(seed, "clutter")
    want = max(1, round(per_10m * spec.total_length / 10))
    lengths = np.array([spec.corridor_length(c) for c in spec.corridors])
    pieces: list[ClutterPiece] = []
    for _ in range(want * 20):
        if len(pieces) == want:
            break
        c = spec.corridors[int(rng.choice(len(lengths), p=lengths / lengths.sum()))]
        kind = CLUTTER_KINDS[int(rng.integers(len(CLUTTER_KINDS)))]
        s_frac, side = float(rng.random()), (1 if rng.random() < 0.5 else -1)
        piece = _clutter_at(spec, c, kind, s_frac, side, robot_diameter)
        if piece is not None and _clutter_fits(piece, pieces, avoid):
            pieces.append(piece)
    return pieces


def _clutter_at(spec: WorldSpec, c: Corridor, kind: ClutterKind, s_frac: float, side: int,
                robot_diameter: float) -> ClutterPiece | None:
    if c.width - kind.depth < robot_diameter + 2 * ROBOT_MARGIN_M:
        return None  # it would leave no room for a robot
    a, u, n, length = _frame(spec, c.a, c.b)
    lo = _junction_reach(spec, c.a, c.b, c.width) + kind.along / 2
    hi = length - _junction_reach(spec, c.b, c.a, c.width) - kind.along / 2
    if hi <= lo:
        return None  # no corridor between the junctions' squares
    s = lo + s_frac * (hi - lo)
    off = side * (c.width / 2 - kind.depth / 2 - 0.01)
    xy = a + s * u + off * n
    return ClutterPiece(kind, c, s, side, (float(xy[0]), float(xy[1])),
                        math.atan2(u[1], u[0]))


def _junction_reach(spec: WorldSpec, at: str, toward: str, width: float) -> float:
    """How far along the corridor from ``at`` to ``toward`` the junction at ``at`` reaches:
    its walls' inner corners (far out where another corridor leaves at 45 degrees), and a
    margin: clutter stands beyond it."""
    lm, far = spec.landmarks[at], spec.landmarks[toward]
    mine = math.atan2(far.y - lm.y, far.x - lm.x)
    leaving = [math.atan2(spec.landmarks[n].y - lm.y, spec.landmarks[n].x - lm.x)
               for n in spec.neighbours(at) if n != toward]
    leaving += [math.radians(h) for h in lm.alcoves]
    gaps = [abs(math.remainder(d - mine, 2 * math.pi)) for d in leaving]
    reach = max([width / 2 / math.tan(g / 2) for g in gaps if 1e-6 < g < math.pi / 2 + 1e-6],
                default=0.0)
    return max(width / 2, reach) + 0.3


def _clutter_fits(piece: ClutterPiece, placed: Sequence[ClutterPiece],
                  avoid: Sequence[tuple[Point, float]]) -> bool:
    reach = math.hypot(piece.kind.along, piece.kind.depth) / 2
    if any(math.dist(piece.xy, p) < r + reach + 0.3 for p, r in avoid):
        return False
    for other in placed:  # no overlap, and no two pieces abreast: one side narrows at a time
        if other.corridor == piece.corridor and \
                abs(other.s - piece.s) < (other.kind.along + piece.kind.along) / 2 + 0.5:
            return False
        if math.dist(other.xy, piece.xy) < reach + 0.8:
            return False
    return True


def free_width(spec: WorldSpec, pieces: Sequence[ClutterPiece], c: Corridor, s: float) -> float:
    """The corridor's free width at ``s`` m along it from ``c.a``, clutter taken off."""
    taken = [p.kind.depth for p in pieces if p.corridor == c
             and abs(p.s - s) <= p.kind.along / 2]
    return c.width - sum(taken)


# -- people ---------------------------------------------------------------------------------

def place_people(spec: WorldSpec, seed: int, people: PeopleRealism, robot_diameter: float,
                 avoid: Sequence[tuple[Point, float]]) -> list[Walker]:
    """The run's passersby (walkers first, then the standing groups' members), placed clear
    of ``avoid`` (balls, robots' starts, clutter) and of each other."""
    corridors = walkable(spec, robot_diameter)
    if not corridors:
        return []
    total = sum(spec.corridor_length(c) for c in corridors)
    walkers: list[Walker] = []
    taken = list(avoid)
    if people.passersby_per_100m > 0:
        for i in range(max(1, round(people.passersby_per_100m * total / 100))):
            w = _walker(spec, seed, i, corridors, people, taken)
            if w is not None:
                walkers.append(w)
                taken.append((w.start, RADIUS_M))
    if people.groups_per_100m > 0:
        graph = _graph(corridors)
        for g in range(max(1, round(people.groups_per_100m * total / 100))):
            walkers += _group(spec, seed, g, len(walkers), graph, people, taken)
    return walkers


def _looks(rng: np.random.Generator, task_share: float
           ) -> tuple[tuple[float, float, float], ...]:
    """Top, trousers and skin: a task colour's top (red, green or blue, a little off) for
    ``task_share`` of people, else a neutral one."""
    if rng.random() < task_share:
        base = list(COLOURS.values())[int(rng.integers(len(COLOURS)))]
        top = tuple(float(np.clip(v + rng.uniform(-0.06, 0.06), 0, 1)) for v in base)
    else:
        top = NEUTRAL_TOPS[int(rng.integers(len(NEUTRAL_TOPS)))]
    return (top, TROUSERS[int(rng.integers(len(TROUSERS)))],  # type: ignore[return-value]
            SKIN[int(rng.integers(len(SKIN)))])


def _walker(spec: WorldSpec, seed: int, i: int, corridors: Sequence[Corridor],
            people: PeopleRealism, taken: list[tuple[Point, float]]) -> Walker | None:
    rng = draw(seed, "people", "walker", i)
    top, trousers, skin = _looks(rng, people.task_colour_share)
    speed = float(rng.uniform(*SPEED_M_S))
    lengths = np.array([spec.corridor_length(c) for c in corridors])
    for _ in range(30):
        c = corridors[int(rng.choice(len(corridors), p=lengths / lengths.sum()))]
        frm, to = (c.a, c.b) if rng.random() < 0.5 else (c.b, c.a)
        lane = float(rng.uniform(0.0, c.width / 4))
        a, u, n, length = _frame(spec, frm, to)
        s = float(rng.uniform(c.width / 2, length - c.width / 2))
        xy = a + s * u - lane * n
        start = (float(xy[0]), float(xy[1]))
        if all(math.dist(start, p) >= r + RADIUS_M + 0.3 for p, r in taken):
            return Walker(i, speed, lane, frm, to, start, top, trousers, skin,
                          rng=draw(seed, "people", "walk", i))
    return None


def _group(spec: WorldSpec, seed: int, g: int, first: int, graph: dict[str, list[str]],
           people: PeopleRealism, taken: list[tuple[Point, float]]) -> list[Walker]:
    """Two or three people standing against a junction's wall (where no corridor leaves)."""
    rng = draw(seed, "people", "group", g)
    junctions = [n for n in sorted(graph) if len(spec.neighbours(n)) >= 2] or sorted(graph)
    spots = [(name, d) for name in junctions for d in _wall_sides(spec, name)]
    if not spots:
        return []
    name, heading = spots[int(rng.integers(len(spots)))]
    size = int(rng.integers(2, 4))
    until = float(rng.exponential(people.group_s)) if people.group_s > 0 else math.inf
    width = min(_corridor(spec, name, n).width for n in graph[name])
    out_m = width / 2 - RADIUS_M - CLEAR_M
    d = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-d[1], d[0]])
    centre = np.array(spec.landmarks[name].xy) + out_m * d
    members: list[Walker] = []
    for k in range(size):
        xy = centre + (k - (size - 1) / 2) * (SHOULDER_M + 0.05) * across
        start = (float(xy[0]), float(xy[1]))
        if not all(math.dist(start, p) >= r + RADIUS_M + 0.1 for p, r in taken):
            continue
        top, trousers, skin = _looks(rng, people.task_colour_share)
        to = graph[name][int(rng.integers(len(graph[name])))]
        members.append(Walker(first + len(members), float(rng.uniform(*SPEED_M_S)),
                              float(rng.uniform(0.0, width / 4)), name, to, start, top,
                              trousers, skin, standing_until=until,
                              rng=draw(seed, "people", "walk", "group", g, k)))
        taken.append((start, RADIUS_M))
    return members


def _wall_sides(spec: WorldSpec, name: str) -> list[float]:
    """Headings (radians) from a landmark to a flat wall of its junction: no corridor or
    alcove leaves within 90 degrees of them."""
    lm = spec.landmarks[name]
    leaving = [math.atan2(spec.landmarks[n].y - lm.y, spec.landmarks[n].x - lm.x)
               for n in spec.neighbours(name)] + [math.radians(h) for h in lm.alcoves]
    sides = []
    for k in range(4):
        h = k * math.pi / 2
        if all(abs(math.remainder(h - d, 2 * math.pi)) >= math.pi / 2 - 1e-6 for d in leaving):
            sides.append(h)
    return sides


# -- steering -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Walkways:
    """What steering needs of the world: the walkable graph, the clutter, the robots' size
    and how often people pause."""

    spec: WorldSpec
    graph: dict[str, list[str]]
    clutter: tuple[ClutterPiece, ...]
    robot_radius: float
    pause_chance: float
    pause_s: float
    _legs: dict[tuple[str, str], tuple[tuple[np.ndarray, np.ndarray, np.ndarray, float],
                                       Corridor]] = field(
        default_factory=dict, compare=False, repr=False)  # a leg's frame, found once

    def leg(self, frm: str, to: str) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, float],
                                              Corridor]:
        """The leg frm->to's frame (``_frame``: its arrays are only read) and corridor,
        worked out once a leg rather than once a step for every person."""
        known = self._legs.get((frm, to))
        if known is None:
            known = self._legs[(frm, to)] = (_frame(self.spec, frm, to),
                                             _corridor(self.spec, frm, to))
        return known

    @classmethod
    def of(cls, spec: WorldSpec, people: PeopleRealism, clutter: Sequence[ClutterPiece],
           robot_diameter: float) -> Walkways:
        return cls(spec, _graph(walkable(spec, robot_diameter)), tuple(clutter),
                   robot_diameter / 2, people.pause_chance, people.pause_s)


def steer(w: Walker, here: Point, t: float, dt: float, ways: Walkways,
          robots: Sequence[Point], others: Sequence[tuple[Point, float]]) -> Point:
    """The velocity (m/s, world frame) walker ``w`` at ``here`` wants for the next ``dt``;
    ``robots``: where the robots are; ``others``: other bodies (people, the intruder,
    balls) with their radii."""
    if t < w.standing_until:
        return (0.0, 0.0)
    (a, u, n, length), c = ways.leg(w.frm, w.to)
    rel = np.array(here) - a
    s, lat = float(rel @ u), float(rel @ n)
    if s >= length - TURN_AT_M:
        _next_leg(w, t, ways)
        return (0.0, 0.0) if t < w.standing_until else steer(w, here, t, dt, ways, robots,
                                                             others)
    right, left = _room(ways, c, w.frm, s, length)
    lane = min(max(-w.lane, -right), left)  # np.clip's answer for a number, at a tenth
    yielding, blocked = _robot_ahead(ways, s, lat, a, u, n, robots, -right)
    if yielding:
        lane = -right  # to the wall on its right, out of the robot's way
    lane, stuck = _round_others(s, lane, a, u, n, others, -right, left)
    if blocked or stuck:
        w.waited += dt
        if w.waited > PATIENCE_S:
            w.waited = 0.0
            w.frm, w.to = w.to, w.frm  # it gives up and turns back
        return (0.0, 0.0)
    w.waited = 0.0
    goal = a + min(s + AHEAD_M, length) * u + lane * n
    d = goal - np.array(here)
    dist = float(np.hypot(*d))
    if dist < 1e-6:
        return (0.0, 0.0)
    return (float(w.speed * d[0] / dist), float(w.speed * d[1] / dist))


def _next_leg(w: Walker, t: float, ways: Walkways) -> None:
    options = [n for n in ways.graph.get(w.to, []) if n != w.frm] or [w.frm]
    w.frm, w.to = w.to, options[int(w.rng.integers(len(options)))]
    if ways.pause_chance > 0 and w.rng.random() < ways.pause_chance:
        w.standing_until = t + float(w.rng.exponential(ways.pause_s))


def _room(ways: Walkways, c: Corridor, frm: str, s: float, length: float) -> tuple[float,
                                                                                    float]:
    """How far right and left of the centre line a person's centre may go at ``s`` (along
    frm->to), clutter within reach taken off."""
    flip = c.a != frm
    base = c.width / 2 - RADIUS_M - CLEAR_M
    right, left = base, base
    for p in ways.clutter:
        if p.corridor != c:
            continue
        ps, side = (length - p.s, -p.side) if flip else (p.s, p.side)
        if abs(ps - s) <= p.kind.along / 2 + RADIUS_M + AHEAD_M:
            if side < 0:
                right = min(right, base - p.kind.depth)
            else:
                left = min(left, base - p.kind.depth)
    if right + left < 0:  # too narrow to keep a clearance: the middle of what is free
        mid = (left - right) / 2
        return (-mid, mid)
    return (right, left)


def _robot_ahead(ways: Walkways, s: float, lat: float, a: np.ndarray, u: np.ndarray,
                 n: np.ndarray, robots: Sequence[Point], wall_lane: float
                 ) -> tuple[bool, bool]:
    """(a robot is within YIELD_M ahead: step aside; it is in the way even at the wall)."""
    yielding = blocked = False
    reach = RADIUS_M + ways.robot_radius
    for r in robots:
        rel = np.array(r) - a
        rs, rl = float(rel @ u), float(rel @ n)
        gap = rs - s - reach
        if rs <= s or gap > YIELD_M or abs(rl - lat) > reach + 0.6:
            continue
        yielding = True
        if gap < 2 * CLEAR_M and abs(rl - wall_lane) < reach + CLEAR_M / 2:
            blocked = True
    return yielding, blocked


def _round_others(s: float, lane: float, a: np.ndarray, u: np.ndarray, n: np.ndarray,
                  others: Sequence[tuple[Point, float]], lo: float, hi: float
                  ) -> tuple[float, bool]:
    """The lane that passes the bodies ahead (the right side preferred), and whether none
    does and one is about to be touched."""
    stuck = False
    for xy, radius in others:
        rel = np.array(xy) - a
        os_, ol = float(rel @ u), float(rel @ n)
        need = radius + RADIUS_M + CLEAR_M
        if not 0.0 < os_ - s < LOOK_M or abs(ol - lane) >= need:
            continue
        for option in (ol - need, ol + need):
            if lo - 1e-9 <= option <= hi + 1e-9:
                lane = option
                break
        else:
            stuck = stuck or os_ - s < need + CLEAR_M
    return lane, stuck
