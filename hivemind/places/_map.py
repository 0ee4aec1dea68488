"""The robot's topological map (seed 7.3.1), read from the same TOML world file the testbed builds.

The robot is given its map, as the seed's robots were: landmarks (intersections,
corners, dead ends, and places on a straight corridor made recognisable by an
alcove, an open office door) with their coordinates, and the corridors between
them, each leaving a landmark in one of eight directions 45 degrees apart.
This module reads only the ``[world]``, ``[[landmark]]`` and ``[[corridor]]``
tables (with ``tomllib``; the testbed's validating loader is not robot code)
and trusts the file to be valid (``hil world check`` is where errors are found).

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
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

COMPASS = {"west": 0.0, "southwest": 45.0, "south": 90.0, "southeast": 135.0, "east": 180.0,
           "northeast": 225.0, "north": 270.0, "northwest": 315.0}
DEFAULT_WIDTH = 1.8


def heading_between(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Heading (deg, [0, 360)) from a to b, snapped to the nearest multiple of 45."""
    deg = math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) % 360.0
    return (round(deg / 45.0) * 45.0) % 360.0


def angle_diff(a: float, b: float) -> float:
    """a - b in degrees, wrapped to (-180, 180]."""
    d = (a - b) % 360.0
    return d - 360.0 if d > 180.0 else d


def _heading(value: Any) -> float:
    if isinstance(value, str):
        return COMPASS[value.lower()]
    return float(value) % 360.0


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
class Corridor:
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

    def __init__(self, name: str, landmarks: list[tuple[str, float, float, tuple[float, ...]]],
                 corridors: list[tuple[str, str, float]]) -> None:
        self.name = name
        self.names: tuple[str, ...] = tuple(lm[0] for lm in landmarks)
        self.index: dict[str, int] = {n: i for i, n in enumerate(self.names)}
        self.xy: FloatArray = np.array([[lm[1], lm[2]] for lm in landmarks], dtype=np.float64)
        self.alcoves: tuple[tuple[float, ...], ...] = tuple(lm[3] for lm in landmarks)
        self.corridors: tuple[Corridor, ...] = tuple(
            Corridor(self.index[a], self.index[b], w) for a, b, w in corridors)
        n = len(self.names)
        self._adjacent: list[list[int]] = [[] for _ in range(n)]
        self._by_pair: dict[frozenset[int], Corridor] = {}
        for c in self.corridors:
            self._adjacent[c.a].append(c.b)
            self._adjacent[c.b].append(c.a)
            self._by_pair[c.key] = c

    # -- loading ------------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> TopoMap:
        return cls.from_text(Path(path).read_text(), Path(path).stem)

    @classmethod
    def from_text(cls, text: str, default_name: str = "map") -> TopoMap:
        data = tomllib.loads(text)
        world = data.get("world", {})
        width = float(world.get("corridor_width", DEFAULT_WIDTH))
        landmarks = [(str(e["name"]), float(e["x"]), float(e["y"]),
                      tuple(_heading(a) for a in e.get("alcoves", [])))
                     for e in data.get("landmark", [])]
        corridors = [(str(e["from"]), str(e["to"]), float(e.get("width", width)))
                     for e in data.get("corridor", [])]
        return cls(str(world.get("name", default_name)), landmarks, corridors)

    # -- structure ----------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.names)

    def neighbours(self, i: int) -> list[int]:
        """Landmarks one corridor away, in file order."""
        return list(self._adjacent[i])

    def corridor(self, i: int, j: int) -> Corridor | None:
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
