"""Generated floors: families of corridor networks a user might bring, drawn from a seed.

Theory of operation. A floor is a graph on a square lattice: landmarks at lattice points
(``spacing`` metres apart, the same for the whole floor), corridors between them along the
eight compass directions. Every family grows its graph with the same two guards, so every
floor is one ``hil world check`` accepts and one whose walls stand clear of each other:

* a new corridor may not cross another, nor pass within ``CLEARANCE`` lattice units of a
  landmark it does not end at (a diagonal beside a landmark would squeeze a wall between
  them);
* landmarks sit on distinct lattice points, so they are at least ``spacing`` apart.

Families (``FAMILIES``): ``office`` (a grid), ``loop`` (a ring, and with more landmarks two
rings sharing a corridor), ``comb`` (a spine with dead-end teeth), ``L`` and ``U`` (a corridor
bent once or twice, with side stubs), and ``random`` (a tree grown by random steps in eight
directions, closed into loops here and there). Each floor also draws its corridor widths,
floor and wall colours, the exit (a dead end where there is one), a ball on a corridor and the
robots' start landmark, all from its seed. ``floor_toml`` writes it as a world file.

``office_grid_toml`` writes the classic office grid (``hil world generate office --rows R
--cols C``): landmark ``r{i}c{j}`` at (j * spacing, i * spacing), joined to its east-west and
north-south neighbours, ``r0c0`` the exit, the carpet of nu-3west.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from hivemind.worldfile import COLOURS, point_segment_distance

Node = tuple[int, int]
STEPS: tuple[Node, ...] = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))
CLEARANCE = 0.75  # lattice units between a corridor and a landmark it does not end at
FAMILIES = ("office", "loop", "comb", "L", "U", "random")
MIN_LANDMARKS, MAX_LANDMARKS = 2, 40

# Surfaces a building has: floors in muted tones (no ball colour), light walls, dark skirting.
FLOORS = ((0.42, 0.33, 0.22), (0.45, 0.45, 0.47), (0.55, 0.50, 0.40), (0.30, 0.33, 0.38),
          (0.50, 0.40, 0.36), (0.36, 0.36, 0.30))
WALLS = ((0.86, 0.85, 0.80), (0.80, 0.82, 0.86), (0.90, 0.88, 0.82), (0.78, 0.76, 0.72))
BASEBOARDS = ((0.10, 0.10, 0.12), (0.20, 0.16, 0.12), (0.25, 0.25, 0.25))


@dataclass
class Floor:
    """A lattice graph being grown, and the world it becomes."""

    family: str
    seed: int
    nodes: list[Node] = field(default_factory=list)
    edges: list[tuple[int, int]] = field(default_factory=list)

    def add_node(self, p: Node) -> int:
        if p in self.nodes:
            return self.nodes.index(p)
        self.nodes.append(p)
        return len(self.nodes) - 1

    def can_join(self, a: Node, b: Node) -> bool:
        """Whether a corridor from ``a`` to ``b`` keeps the guards (see the module comment)."""
        dx, dy = b[0] - a[0], b[1] - a[1]
        if (dx, dy) == (0, 0) or not (dx == 0 or dy == 0 or abs(dx) == abs(dy)):
            return False
        for p in self.nodes:
            if p not in (a, b) and point_segment_distance(p, a, b) < CLEARANCE:
                return False
        for i, j in self.edges:
            p, q = self.nodes[i], self.nodes[j]
            if {p, q} == {a, b}:
                return False
            if len({p, q, a, b}) == 4 and _cross(a, b, p, q):
                return False
        return True

    def join(self, a: Node, b: Node) -> bool:
        if b not in self.nodes and any(point_segment_distance(b, self.nodes[i], self.nodes[j])
                                       < CLEARANCE for i, j in self.edges):
            return False  # a new landmark on (or beside) an existing corridor
        if not self.can_join(a, b):
            return False
        self.edges.append((self.add_node(a), self.add_node(b)))
        return True

    def degree(self, i: int) -> int:
        return sum(i in e for e in self.edges)


def _cross(a: Node, b: Node, p: Node, q: Node) -> bool:
    """Whether segments ab and pq meet (touching counts: collinear overlaps too)."""
    def orient(u: Node, v: Node, w: Node) -> int:
        value = (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
        return (value > 0) - (value < 0)

    def on(u: Node, v: Node, w: Node) -> bool:
        return min(u[0], v[0]) <= w[0] <= max(u[0], v[0]) and \
            min(u[1], v[1]) <= w[1] <= max(u[1], v[1])

    o1, o2, o3, o4 = orient(a, b, p), orient(a, b, q), orient(p, q, a), orient(p, q, b)
    if o1 != o2 and o3 != o4:
        return True
    return any(o == 0 and on(u, v, w) for o, u, v, w in
               ((o1, a, b, p), (o2, a, b, q), (o3, p, q, a), (o4, p, q, b)))


# -- the families ------------------------------------------------------------------------------
def _office(f: Floor, n: int, rng: random.Random) -> None:
    cols = max(2, round(math.sqrt(n * 1.4)))
    rows = max(1, math.ceil(n / cols))
    for r in range(rows):
        for c in range(cols):
            if r * cols + c >= n:
                return
            if c > 0:
                f.join((c - 1, r), (c, r))
            if r > 0:
                f.join((c, r - 1), (c, r))
            if rows == 1 and cols == 1:
                f.add_node((c, r))


def _loop(f: Floor, n: int, rng: random.Random) -> None:
    if n < 4:
        return _line(f, n, rng)
    two = n >= 8 and rng.random() < 0.6  # two rings sharing a corridor
    ring = n if not two else n - (n // 3)
    w = max(1, ring // 4 + rng.randint(0, 1))
    h = max(1, ring // 2 - w)
    perimeter = [(x, 0) for x in range(w)] + [(w, y) for y in range(h)] + \
        [(x, h) for x in range(w, 0, -1)] + [(0, y) for y in range(h, 0, -1)]
    for a, b in zip(perimeter, perimeter[1:] + perimeter[:1], strict=True):
        f.join(a, b)
    if two:
        extra = n - len(f.nodes)
        depth = max(1, extra // 2)
        chain = [(w, 0)] + [(w + k, 0) for k in range(1, depth + 1)] + \
            [(w + depth, y) for y in range(1, h + 1)] + \
            [(w + k, h) for k in range(depth - 1, -1, -1)]
        for a, b in zip(chain, chain[1:], strict=False):
            f.join(a, b)
    _trim(f, n)


def _comb(f: Floor, n: int, rng: random.Random) -> None:
    spine = max(2, (n + 1) // 2)
    for x in range(spine - 1):
        f.join((2 * x, 0), (2 * x + 2, 0))
    x = 0
    while len(f.nodes) < n and x < spine:
        length = 2 if rng.random() < 0.3 else 1
        side = rng.choice((-1, 1))
        f.join((2 * x, 0), (2 * x, side * length))
        x += 1
    _trim(f, n)


def _bent(f: Floor, n: int, rng: random.Random, bends: int) -> None:
    arm = max(1, n // (bends + 2))
    path: list[Node] = [(0, 0)]
    heading = [(1, 0), (0, 1), (-1, 0)]
    for leg in range(bends + 1):
        dx, dy = heading[leg]
        for _ in range(arm + (1 if leg == 0 else 0)):
            x, y = path[-1]
            path.append((x + dx * 2, y + dy * 2))
    for a, b in zip(path, path[1:], strict=False):
        f.join(a, b)
    stubs = [p for p in path[1:-1]]
    rng.shuffle(stubs)
    for p in stubs:
        if len(f.nodes) >= n:
            break
        for dx, dy in rng.sample(STEPS, len(STEPS)):
            if f.join(p, (p[0] + dx, p[1] + dy)):
                break
    _trim(f, n)


def _line(f: Floor, n: int, rng: random.Random) -> None:
    for x in range(n - 1):
        f.join((x, 0), (x + 1, 0))


def _random(f: Floor, n: int, rng: random.Random) -> None:
    f.add_node((0, 0))
    tries = 0
    while len(f.nodes) < n and tries < 4000:
        tries += 1
        a = rng.choice(f.nodes)
        dx, dy = rng.choice(STEPS)
        if dx and dy and rng.random() < 0.6:
            continue  # diagonals now and then, as buildings have them
        k = 2 if (not (dx and dy) and rng.random() < 0.35) else 1
        f.join(a, (a[0] + k * dx, a[1] + k * dy))
    # Close a few loops: corridors between landmarks one step apart not yet joined.
    pairs = [(p, q) for p in f.nodes for q in f.nodes if p < q
             and max(abs(p[0] - q[0]), abs(p[1] - q[1])) == 1]
    rng.shuffle(pairs)
    for p, q in pairs[: max(1, n // 6)]:
        if rng.random() < 0.5:
            f.join(p, q)


def _trim(f: Floor, n: int) -> None:
    """Drop dead ends until the floor has ``n`` landmarks (never disconnecting it)."""
    while len(f.nodes) > n:
        leaves = [i for i in range(len(f.nodes)) if f.degree(i) <= 1]
        if not leaves:
            return
        drop = leaves[-1]
        f.edges = [(a - (a > drop), b - (b > drop)) for a, b in f.edges if drop not in (a, b)]
        del f.nodes[drop]


def _l_floor(f: Floor, n: int, rng: random.Random) -> None:
    _bent(f, n, rng, 1)


def _u_floor(f: Floor, n: int, rng: random.Random) -> None:
    _bent(f, n, rng, 2)


_GROW: dict[str, Callable[[Floor, int, random.Random], None]] = {
    "office": _office, "loop": _loop, "comb": _comb, "L": _l_floor, "U": _u_floor,
    "random": _random}


def grow(family: str, landmarks: int, seed: int) -> Floor:
    """The corridor graph of a ``family`` floor with about ``landmarks`` landmarks."""
    if family not in _GROW:
        raise ValueError(f"unknown floor family {family!r} (known: {', '.join(FAMILIES)})")
    if not MIN_LANDMARKS <= landmarks <= MAX_LANDMARKS:
        raise ValueError(f"landmarks must be {MIN_LANDMARKS} to {MAX_LANDMARKS}, "
                         f"got {landmarks}")
    floor = Floor(family, seed)
    _GROW[family](floor, landmarks, random.Random(f"{family}-{landmarks}-{seed}"))
    if len(floor.nodes) < MIN_LANDMARKS:
        _line(floor, MIN_LANDMARKS, random.Random(seed))
    return floor


# -- the world file -------------------------------------------------------------------------
def floor_toml(floor: Floor, *, robots: int = 2, ball: str | None = None) -> str:
    """``floor`` as a world file: surfaces, exit, a ball and robot starts from its seed."""
    rng = random.Random(f"dress-{floor.family}-{floor.seed}-{len(floor.nodes)}")
    spacing = round(rng.uniform(5.0, 7.0), 1)
    width = round(rng.uniform(1.6, 2.2), 2)
    names = [f"{floor.family.lower()}{i}" for i in range(len(floor.nodes))]
    name = f"{floor.family}-{len(floor.nodes)}-s{floor.seed}"
    dead_ends = [i for i in range(len(floor.nodes)) if floor.degree(i) == 1]
    exit_index = rng.choice(dead_ends) if dead_ends else rng.randrange(len(floor.nodes))
    start = rng.choice([i for i in range(len(floor.nodes)) if i != exit_index] or [0])
    lines = [
        f"# {name}: generated by 'hil world generate {floor.family} --landmarks "
        f"{len(floor.nodes)} --seed {floor.seed}'.",
        "# Frame and headings as in every world file: x westward, y southward, 0 deg = west.",
        "", "[world]", f'name = "{name}"',
        f'description = "generated {floor.family} floor, {len(floor.nodes)} landmarks"',
        f'exit = "{names[exit_index]}"', f"corridor_width = {width:g}", "wall_height = 2.0", "",
        "[materials]", f"floor_rgb = {_rgb(rng.choice(FLOORS))}",
        f"wall_rgb = {_rgb(rng.choice(WALLS))}", f"baseboard_rgb = {_rgb(rng.choice(BASEBOARDS))}",
        "",
    ]
    for label, (x, y) in zip(names, floor.nodes, strict=True):
        lines += ["[[landmark]]", f'name = "{label}"', f"x = {x * spacing:g}",
                  f"y = {y * spacing:g}", ""]
    for a, b in floor.edges:
        lines += ["[[corridor]]", f'from = "{names[a]}"', f'to = "{names[b]}"']
        if rng.random() < 0.25:
            lines.append(f"width = {round(width + rng.uniform(-0.2, 0.3), 2):g}")
        lines.append("")
    a, b = floor.edges[rng.randrange(len(floor.edges))]
    lines += ["[[object]]", f'colour = "{ball or rng.choice(sorted(COLOURS))}"',
              f'corridor = ["{names[a]}", "{names[b]}"]',
              f"fraction = {round(rng.uniform(0.25, 0.75), 2):g}", ""]
    heading = _open_heading(floor, start)
    for r in range(robots):
        lines += ["[[robot]]", f"id = {r + 1}", f'at = "{names[start]}"',
                  f"heading = {heading:g}", f"offset = {_offset(r, heading)}", ""]
    return "\n".join(lines)


def _rgb(c: tuple[float, float, float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in c) + "]"


def _open_heading(floor: Floor, i: int) -> float:
    """A heading down one of the corridors leaving landmark ``i`` (robots start facing one)."""
    x0, y0 = floor.nodes[i]
    for a, b in floor.edges:
        if i in (a, b):
            x1, y1 = floor.nodes[b if a == i else a]
            return round(math.degrees(math.atan2(y1 - y0, x1 - x0)) % 360.0, 1)
    return 0.0


def _offset(r: int, heading: float) -> str:
    """Robots two abreast, 0.5 m apart across the heading they face, rows 0.6 m behind."""
    side, back = 0.5 * (r % 2), -0.6 * (r // 2)
    across, along = math.radians(heading + 90.0), math.radians(heading)
    dx = side * math.cos(across) + back * math.cos(along)
    dy = side * math.sin(across) + back * math.sin(along)
    return f"[{round(dx, 3) + 0.0:g}, {round(dy, 3) + 0.0:g}]"


@dataclass(frozen=True)
class Generated:
    """One generated world: how to make it again, and its text."""

    family: str
    landmarks: int
    seed: int
    text: str

    @property
    def name(self) -> str:
        return self.text.split('name = "', 1)[1].split('"', 1)[0]

    @property
    def command(self) -> str:
        return (f"hil world generate {self.family} --landmarks {self.landmarks} "
                f"--seed {self.seed}")


def generated(count: int, seed: int = 0, families: tuple[str, ...] = FAMILIES,
              landmarks: tuple[int, int] = (4, 24)) -> Iterator[Generated]:
    """``count`` generated worlds: the families in turn, sizes and seeds drawn from ``seed``."""
    rng = random.Random(seed)
    for k in range(count):
        family = families[k % len(families)]
        n = rng.randint(*landmarks)
        world_seed = seed * 100_003 + k
        yield Generated(family, n, world_seed, floor_toml(grow(family, n, world_seed)))


def office_grid_toml(rows: int = 3, cols: int = 4, spacing: float = 5.0,
                     width: float = 1.8, robots: int = 2, seed_ball: str = "green") -> str:
    if rows < 1 or cols < 1 or rows * cols < 2:
        raise ValueError("an office grid needs at least two landmarks (rows, cols >= 1)")
    if spacing <= width:
        raise ValueError(f"spacing {spacing} m must exceed the corridor width {width} m")
    lines = [
        f"# office-{rows}x{cols}: generated by 'hil world generate office --rows {rows} "
        f"--cols {cols} --spacing {spacing:g}'.",
        "# Frame and headings as in every world file: x westward, y southward, 0 deg = west.",
        "",
        "[world]",
        f'name = "office-{rows}x{cols}"',
        f'description = "generated office grid, {rows} x {cols} landmarks, {spacing:g} m apart"',
        'exit = "r0c0"',
        f"corridor_width = {width:g}",
        "wall_height = 2.0",
        "",
    ]
    for i in range(rows):
        for j in range(cols):
            lines += ["[[landmark]]", f'name = "r{i}c{j}"', f"x = {j * spacing:g}",
                      f"y = {i * spacing:g}", ""]
    for i in range(rows):
        for j in range(cols):
            if j + 1 < cols:
                lines += ["[[corridor]]", f'from = "r{i}c{j}"', f'to = "r{i}c{j + 1}"', ""]
            if i + 1 < rows:
                lines += ["[[corridor]]", f'from = "r{i}c{j}"', f'to = "r{i + 1}c{j}"', ""]
    far = f"r{rows - 1}c{cols - 1}"
    near = f"r{rows - 1}c{cols - 2}" if cols > 1 else f"r{rows - 2}c{cols - 1}"
    lines += ["[[object]]", f'colour = "{seed_ball}"', f'corridor = ["{near}", "{far}"]',
              "fraction = 0.5", ""]
    for r in range(robots):
        lines += ["[[robot]]", f"id = {r + 1}", 'at = "r0c0"',
                  f"offset = [{0.5 * r:g}, 0.0]", ""]
    return "\n".join(lines)
