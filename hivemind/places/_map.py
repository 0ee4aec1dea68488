"""The robot's topological map (seed 7.3.1), read from the same TOML world file the testbed builds.

The robot is given its map, as the seed's robots were: landmarks (intersections,
corners, dead ends, and places on a straight corridor made recognisable by an
alcove, an open office door) with their coordinates, and the corridors between
them, each leaving a landmark in one of eight directions 45 degrees apart.
The map is built from the world file as ``hivemind.worldfile`` reads and checks
it (the one reader of the format, which the testbed uses too); this module keeps
what a robot and the console need of it: names, positions, alcoves, corridors
and their widths, the exit. Landmark *index* i (the numbers in ``source_node``,
``dest_node``, the ``searched`` matrix and ``role_locations``) is the i-th
``[[landmark]]`` of the file.

Frame and headings are the seed's: metres, x westward, y southward, headings
in degrees counter-clockwise from west (0 west, 90 south, 180 east, 270 north).

What a robot arriving at landmark j heading h should see (``expected_walls``),
the ``r_ij`` of the localization's evidence vector (7.3.2):

* a wall ahead unless a corridor leaves j at h;
* a wall on its left unless something (a corridor or an alcove) leaves j at
  h+45, h+90 or h+135: a diagonal corridor opens the side wall around the
  landmark as a square one does; and the same on the right with h-45.. h-135.

A landmark whose expected walls from a direction are those of a corridor
(no wall ahead, walls on both sides) cannot be seen arriving from there: the
detectors report a corridor. ``visible`` says which arrivals can be seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..worldfile import DEFAULTS, Landmark, WorldSpec, load_world, parse_world

FloatArray = npt.NDArray[np.float64]

DEFAULT_WIDTH = DEFAULTS["corridor_width"]


def heading_between(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Heading (deg, [0, 360)) from a to b, snapped to the nearest multiple of 45."""
    deg = math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) % 360.0
    return (round(deg / 45.0) * 45.0) % 360.0


def angle_diff(a: float, b: float) -> float:
    """a - b in degrees, wrapped to (-180, 180]."""
    d = (a - b) % 360.0
    return d - 360.0 if d > 180.0 else d


@dataclass(frozen=True)
class Walls:
    """Walls expected (or seen) ahead, left and right."""

    ahead: bool
    left: bool
    right: bool

    @property
    def corridor(self) -> bool:
        return (not self.ahead) and self.left and self.right

    def as_tuple(self) -> tuple[bool, bool, bool]:
        return (self.ahead, self.left, self.right)


@dataclass(frozen=True)
class MapCorridor:
    """A corridor of the map, between landmark indices (the world file's names by number)."""

    a: int
    b: int
    width: float

    def other(self, end: int) -> int:
        return self.b if end == self.a else self.a

    @property
    def key(self) -> frozenset[int]:
        return frozenset((self.a, self.b))


class TopoMap:
    """Landmarks (indices 0..n-1 in file order) and corridors."""

    def __init__(self, name: str, landmarks: list[Landmark],
                 corridors: list[tuple[str, str, float]], exit: str | None = None,
                 source: str = "") -> None:
        self.name = name
        self.exit = exit
        self.source = source
        self.landmarks: tuple[Landmark, ...] = tuple(landmarks)
        self.names: tuple[str, ...] = tuple(lm.name for lm in landmarks)
        self.index: dict[str, int] = {n: i for i, n in enumerate(self.names)}
        self.xy: FloatArray = np.array([[lm.x, lm.y] for lm in landmarks],
                                       dtype=np.float64).reshape(-1, 2)
        self.alcoves: tuple[tuple[float, ...], ...] = tuple(lm.alcoves for lm in landmarks)
        self.corridors: tuple[MapCorridor, ...] = tuple(
            MapCorridor(self.index[a], self.index[b], w) for a, b, w in corridors)
        n = len(self.names)
        self._adjacent: list[list[int]] = [[] for _ in range(n)]
        self._by_pair: dict[frozenset[int], MapCorridor] = {}
        for c in self.corridors:
            self._adjacent[c.a].append(c.b)
            self._adjacent[c.b].append(c.a)
            self._by_pair[c.key] = c

    # -- loading ------------------------------------------------------------------------------
    @classmethod
    def from_world(cls, spec: WorldSpec) -> TopoMap:
        return cls(spec.name, list(spec.landmarks.values()),
                   [(c.a, c.b, c.width) for c in spec.corridors], spec.exit, spec.source)

    @classmethod
    def from_file(cls, path: str | Path) -> TopoMap:
        """The map of a world file (``WorldError`` names the file, line and field)."""
        return cls.from_world(load_world(path))

    @classmethod
    def from_text(cls, text: str, source: str = "<map>") -> TopoMap:
        return cls.from_world(parse_world(text, source))

    # -- structure ----------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.names)

    def landmark(self, index: int | None) -> Landmark | None:
        """Landmark ``index``, or None for an index the map does not have."""
        if index is None or not 0 <= index < len(self.landmarks):
            return None
        return self.landmarks[index]

    def name_of(self, index: int | None) -> str:
        """A landmark's name, ``L<i>`` for an index the map does not have, ``?`` for none."""
        lm = self.landmark(index)
        if lm is not None:
            return lm.name
        return "?" if index is None else f"L{index}"

    def has_corridor(self, a: int, b: int) -> bool:
        return frozenset((a, b)) in self._by_pair

    def as_json(self) -> dict[str, Any]:
        """What the console's page draws: names, positions, corridors (index pairs)."""
        return {
            "name": self.name,
            "exit": self.exit,
            "landmarks": [{"i": i, "name": lm.name, "x": lm.x, "y": lm.y}
                          for i, lm in enumerate(self.landmarks)],
            "corridors": sorted([min(c.a, c.b), max(c.a, c.b)] for c in self.corridors),
        }

    def neighbours(self, i: int) -> list[int]:
        """Landmarks one corridor away, in file order."""
        return list(self._adjacent[i])

    def corridor(self, i: int, j: int) -> MapCorridor | None:
        return self._by_pair.get(frozenset((i, j)))

    def heading(self, i: int, j: int) -> float:
        """Heading (deg) of the straight line from landmark i to landmark j (snapped to 45)."""
        return heading_between((self.xy[i, 0], self.xy[i, 1]), (self.xy[j, 0], self.xy[j, 1]))

    def distance(self, i: int, j: int) -> float:
        return float(np.hypot(*(self.xy[j] - self.xy[i])))

    def neighbour_towards(self, i: int, heading: float) -> int | None:
        """The landmark a corridor leaving i at ``heading`` leads to, if any."""
        for j in self._adjacent[i]:
            if abs(angle_diff(self.heading(i, j), heading)) < 22.5:
                return j
        return None

    def outlets(self, i: int) -> list[float]:
        """Headings (deg) of everything leaving landmark i: corridors, then alcoves."""
        return [self.heading(i, j) for j in self._adjacent[i]] + list(self.alcoves[i])

    def width_at(self, i: int) -> float:
        """The widest corridor meeting at landmark i."""
        widths = [c.width for c in self.corridors if i in (c.a, c.b)]
        return max(widths, default=DEFAULT_WIDTH)

    # -- what the detectors should report ---------------------------------------------------
    def expected_walls(self, j: int, heading: float) -> Walls:
        out = self.outlets(j)

        def opening(offsets: tuple[float, ...]) -> bool:
            return any(abs(angle_diff(o, heading + k)) < 22.5 for o in out for k in offsets)

        return Walls(ahead=not opening((0.0,)), left=not opening((45.0, 90.0, 135.0)),
                     right=not opening((-45.0, -90.0, -135.0)))

    def visible(self, j: int, heading: float) -> bool:
        """Whether arriving at j heading ``heading`` looks any different from a corridor."""
        return not self.expected_walls(j, heading).corridor


EMPTY_MAP = TopoMap("(no map)", [], [])
