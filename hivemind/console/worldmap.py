"""The topological map the console draws, read from a world file.

The robots' map is a set of landmarks (nodes) joined by corridors (edges).
The console reads it from the same TOML world file the testbed builds its
world from (``[[landmark]]`` with ``name``, ``x``, ``y`` in metres; ``[[corridor]]``
with ``from`` and ``to``; ``[world] name`` and ``exit``), ignoring everything
physical. Robot-side code may not import the testbed, so this is a small
reader of its own. Landmark *index* i (the numbers in ``source_node``,
``dest_node``, the ``searched`` matrix and ``role_locations``) is the i-th
``[[landmark]]`` of the file.

Frame: x grows westward, y southward (the seed's, see docs/worlds.md).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class MapError(ValueError):
    """The map file cannot be used (with the file and the reason)."""


@dataclass(frozen=True)
class Landmark:
    index: int
    name: str
    x: float
    y: float


@dataclass(frozen=True)
class TopoMap:
    name: str
    landmarks: tuple[Landmark, ...]
    corridors: tuple[tuple[int, int], ...]  # (a, b) with a < b
    exit: str | None = None
    source: str = ""

    def landmark(self, index: int | None) -> Landmark | None:
        if index is None or not 0 <= index < len(self.landmarks):
            return None
        return self.landmarks[index]

    def name_of(self, index: int | None) -> str:
        """A landmark's name, or ``L<i>`` for an index the map does not have."""
        lm = self.landmark(index)
        if lm is not None:
            return lm.name
        return "?" if index is None else f"L{index}"

    def has_corridor(self, a: int, b: int) -> bool:
        return (min(a, b), max(a, b)) in self.corridors

    def distance(self, a: Landmark, b: Landmark) -> float:
        return math.hypot(b.x - a.x, b.y - a.y)

    def as_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "exit": self.exit,
            "landmarks": [{"i": lm.index, "name": lm.name, "x": lm.x, "y": lm.y}
                          for lm in self.landmarks],
            "corridors": [list(c) for c in self.corridors],
        }


EMPTY_MAP = TopoMap(name="(no map)", landmarks=(), corridors=())


def _number(entry: dict[str, Any], key: str, where: str) -> float:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MapError(f"{where}: '{key}' must be a number, got {value!r}")
    return float(value)


def parse_map(data: dict[str, Any], source: str = "<map>") -> TopoMap:
    world = data.get("world", {})
    landmarks: list[Landmark] = []
    index: dict[str, int] = {}
    for i, entry in enumerate(data.get("landmark", [])):
        where = f"{source}: landmark[{i}]"
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise MapError(f"{where}: a landmark needs a name")
        if name in index:
            raise MapError(f"{where}: landmark {name!r} appears twice")
        index[name] = i
        landmarks.append(Landmark(i, name, _number(entry, "x", where), _number(entry, "y", where)))
    corridors: set[tuple[int, int]] = set()
    for i, entry in enumerate(data.get("corridor", [])):
        ends = []
        for key in ("from", "to"):
            name = entry.get(key)
            if name not in index:
                raise MapError(f"{source}: corridor[{i}]: unknown landmark {name!r} in '{key}'")
            ends.append(index[name])
        a, b = ends
        if a == b:
            raise MapError(f"{source}: corridor[{i}] joins {landmarks[a].name} to itself")
        corridors.add((min(a, b), max(a, b)))
    exit_name = world.get("exit")
    return TopoMap(
        name=str(world.get("name", Path(source).stem)),
        landmarks=tuple(landmarks),
        corridors=tuple(sorted(corridors)),
        exit=exit_name if isinstance(exit_name, str) else None,
        source=source,
    )


def load_map(path: str | Path) -> TopoMap:
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise MapError(f"{path}: cannot read the map: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise MapError(f"{path}: not TOML: {exc}") from exc
    return parse_map(data, str(path))
