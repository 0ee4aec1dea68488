"""The colour pool (seed 7.1): initial colour models the trackers start from.

A colour is ``<NU, NV>``, each axis ``<mean, stdev, min_mean, max_mean,
min_stdev, max_stdev>`` (Table 7-1): the mean and standard deviation a tracker
starts with when it acquires (or re-acquires) its target, and the bounds its
re-estimated statistics are held within while it tracks, so a cluster can
follow the target through changing light but not drift onto another colour.

``DEFAULT_COLOURS`` were calibrated on the testbed's renderer by
``scripts/calibrate_colours.py`` (the numbers and how they were chosen are in
docs/perception.md). A robot's configuration may override them
(``[colours.NAME]``, ``hivemind.perception.config``), as the seed's robots
each had their own table.

The floor model is the other colour the robot knows: the carpet, by which the
depth system labels floor pixels (a box in Y, NU, NV).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from ..roles import Pool, PoolRegistry


@dataclass(frozen=True)
class Axis:
    """One colour axis (NU or NV) of a model: Table 7-1's six numbers."""

    mean: float
    stdev: float
    min_mean: float
    max_mean: float
    min_stdev: float
    max_stdev: float

    def __post_init__(self) -> None:
        if not self.min_mean <= self.mean <= self.max_mean:
            raise ValueError(f"mean {self.mean} outside [{self.min_mean}, {self.max_mean}]")
        if not 0 < self.min_stdev <= self.stdev <= self.max_stdev:
            raise ValueError(
                f"stdev {self.stdev} outside [{self.min_stdev}, {self.max_stdev}] (or not > 0)")

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        return (self.mean, self.stdev, self.min_mean, self.max_mean, self.min_stdev,
                self.max_stdev)

    @classmethod
    def from_sequence(cls, values: Iterable[float]) -> Axis:
        v = [float(x) for x in values]
        if len(v) != 6:
            raise ValueError("an axis is <mean, stdev, min_mean, max_mean, min_stdev, max_stdev>")
        return cls(*v)

    def clamp_mean(self, m: float) -> float:
        return min(self.max_mean, max(self.min_mean, m))

    def clamp_stdev(self, s: float) -> float:
        return min(self.max_stdev, max(self.min_stdev, s))


@dataclass(frozen=True)
class ColourModel:
    name: str
    nu: Axis
    nv: Axis


@dataclass(frozen=True)
class FloorModel:
    """Floor pixels: |Y - y| <= y_tol, |NU - nu| <= chroma_tol, |NV - nv| <= chroma_tol."""

    y: float
    nu: float
    nv: float
    y_tol: float = 30.0
    chroma_tol: float = 8.0


# Calibrated on the testbed (scripts/calibrate_colours.py; docs/perception.md).
DEFAULT_COLOURS: tuple[ColourModel, ...] = (
    ColourModel("red",
                Axis(-36.9, 15.0, -56.9, -16.9, 5.0, 20.0),
                Axis(154.3, 15.0, 134.3, 174.3, 5.0, 20.0)),
    ColourModel("green",
                Axis(-34.3, 15.0, -54.3, -14.3, 5.0, 20.0),
                Axis(-70.3, 15.0, -90.3, -50.3, 5.0, 20.0)),
    ColourModel("blue",
                Axis(123.3, 15.0, 103.3, 143.3, 5.0, 20.0),
                Axis(-52.8, 15.0, -72.8, -32.8, 5.0, 20.0)),
)
DEFAULT_FLOOR = FloorModel(y=81.6, nu=-17.9, nv=19.8)


def colour_pool(models: Iterable[ColourModel] = DEFAULT_COLOURS,
                registry: PoolRegistry | None = None) -> Pool[ColourModel]:
    """GRL's color pool: one slot per colour model (``bind-color-roles!`` binds roles)."""
    return Pool("color-pool", models, registry)


def by_name(models: Iterable[ColourModel]) -> Mapping[str, ColourModel]:
    return {m.name: m for m in models}
