"""The Magellan's wheels on a real floor, and its battery (the settings: ``BaseRealism``;
the sources: docs/realism.md). Pure functions the body and the world call each step.

- *slip*: the wheel encoders count what the wheels rolled, which is more than the body moved
  when the tyres slip or sink into carpet pile. The count is the true motion times
  ``1 + s``, with ``s`` the floor's mean slip plus a deviation drawn per robot per second
  (``slip_at``): the floor under the wheels changes as the robot goes, but not every 4 ms.
- *thresholds*: a strip across a corridor's mouth where it meets a landmark (a doorway's
  threshold, ``thresholds``). A robot crossing one (``crossing``) takes a heading jolt drawn
  per robot per crossing (``jolt``): one wheel climbs it before the other. The encoders do
  not see it (the jolt is a skid, not a roll).
- *battery*: each robot starts with a charge drawn between ``battery_start_min`` and full
  (``start_charge``), its voltage between the pack's empty and full (the open-circuit voltage
  of lead-acid cells falls near-linearly with the charge drawn); with ``battery_sag`` the
  motors' top speed is the full-charge top speed times voltage / full voltage (a DC motor's
  speed at a given load follows its supply voltage: ``top_speed``). The voltage the base
  reports is the same number, so what the robot reads and how fast it can go agree.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hil.reality.spec import BaseRealism, draw

Point = tuple[float, float]


def floor_slip(base: BaseRealism, floor: str) -> float:
    """The mean slip of the world's floor kind (``hivemind.worldfile.FLOORS``)."""
    return float(getattr(base, f"slip_{floor}"))


def slip_at(seed: int, robot: int, second: int, mean: float, spread: float) -> float:
    """The slip of one robot during one whole second of the run."""
    if not spread:
        return mean
    return mean + spread * float(draw(seed, "base.slip", robot, second).standard_normal())


def thresholds(mouths: Sequence[tuple[Point, Point, float]], share: float, seed: int
               ) -> np.ndarray:
    """Threshold strips (T, 2, 2): of each corridor mouth (the landmark's centre, the point
    the corridor leaves towards, the corridor's width), the chosen ones, a strip across the
    corridor half a width out from the landmark. Chosen by a draw per mouth."""
    strips = []
    for i, ((ax, ay), (bx, by), width) in enumerate(mouths):
        if share <= 0 or draw(seed, "base.thresholds", i).random() >= share:
            continue
        length = math.hypot(bx - ax, by - ay)
        if length <= width:
            continue
        ux, uy = (bx - ax) / length, (by - ay) / length
        cx, cy = ax + ux * width / 2, ay + uy * width / 2
        h = width / 2
        strips.append(((cx - uy * h, cy + ux * h), (cx + uy * h, cy - ux * h)))
    return np.asarray(strips, dtype=float).reshape(-1, 2, 2)


def strip_boxes(strips: np.ndarray) -> np.ndarray:
    """Each strip's bounding box, (T, 4): x min, y min, x max, y max."""
    return np.concatenate([strips.min(axis=1), strips.max(axis=1)], axis=1)


def crossings(p0: np.ndarray, p1: np.ndarray, strips: np.ndarray,
              boxes: np.ndarray | None = None) -> np.ndarray:
    """Per robot (rows of ``p0``/``p1``, (R, 2)): whether its step crosses any strip.
    ``boxes``: the strips' ``strip_boxes``, if the caller keeps them."""
    if not strips.size:
        return np.zeros(len(p0), dtype=bool)
    # Two segments that cross have overlapping boxes: a step (a few cm) far from every
    # strip, nearly every step, is settled by the boxes alone (the same answer, cheaper).
    box = strip_boxes(strips) if boxes is None else boxes
    lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)  # (R, 2)
    if not ((lo[:, None, :] <= box[None, :, 2:]) & (hi[:, None, :] >= box[None, :, :2])).all(
            axis=2).any():
        return np.zeros(len(p0), dtype=bool)
    a, b = strips[None, :, 0], strips[None, :, 1]  # (1, T, 2)
    p, q = p0[:, None], p1[:, None]  # (R, 1, 2)

    def side(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.asarray(np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
                                  - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])))

    straddles = side(a, b, p) * side(a, b, q) < 0
    spans = side(p, q, a) * side(p, q, b) < 0
    return np.asarray((straddles & spans).any(axis=1))


def jolt(seed: int, robot: int, step: int, sd_deg: float) -> float:
    """The heading change (rad) of one robot crossing a threshold at one step."""
    return math.radians(sd_deg) * float(draw(seed, "base.threshold", robot, step)
                                        .standard_normal())


def start_charge(seed: int, robot: int, minimum: float) -> float:
    """One robot's charge at the start of the run (1: full)."""
    if minimum >= 1.0:
        return 1.0
    return float(draw(seed, "base.battery", robot).uniform(minimum, 1.0))


def charge_voltage(charge: float, empty: float, full: float) -> float:
    return empty + charge * (full - empty)


def top_speed(top: float, volts: float, full: float) -> float:
    """The motors' top speed at this battery voltage."""
    return top * min(1.0, volts / full)
