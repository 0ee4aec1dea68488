"""Light along the floor: brighter by the windows, dimmer between the ceiling lights.

Theory of operation. The renderer lights every surface alike (``shadow=0``, one flat
light), which is the building's usual light: a corridor at the illuminance the lighting
standards ask of it (``docs/realism.md``, Light). A *light zone* (a world file's
``[[light]]``, ``hivemind.worldfile.LightZone``, or drawn from the run's seed for a world
without any) is a stretch of floor lit at ``level`` times that, flickering by ``flicker``
at ``flicker_hz``; its light fades to the usual over ``EDGE_M`` past its edge, and zones
that overlap add their differences. What a camera sees is lit where it lies: ``light_map``
finds the floor or wall point behind each pixel from the depth buffer (on a coarse grid,
as the light changes slowly across a view) and scales the scene there, before the camera's
exposure reacts (``hil.reality.camera``). A robot driving from a dim stretch into a
window's light so sees the far end brighten first, then its own patch of floor, and its
camera's auto-exposure catches up a few frames later.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from hil.reality.spec import LightRealism, draw
from hivemind.worldfile import LightZone, WorldSpec

FloatArray = npt.NDArray[np.float32]
EDGE_M = 1.0  # m over which a zone's light fades into the usual light
DARKEST = 0.02  # no stretch of a lit building is blacker than this (overlapping dim zones)
GRID = 8  # pixels between the points where the light of a view is found
ZONE_LENGTH_M = (1.0, 4.0)  # a drawn zone's length: a window bay to a run of dead tubes


@dataclass(frozen=True)
class LightField:
    """The light of a floor: ``level(x, y, t)`` is 1 where no zone is."""

    zones: tuple[LightZone, ...]

    @functools.cached_property
    def _segments(self) -> tuple[FloatArray, ...]:
        """Per zone, (zones, 1) float32: a, b - a, |b - a|^2 (1 for a point) and the reach
        radius + EDGE_M, each worked in float64 and cast, as numpy casts a Python float."""
        a = np.array([z.a for z in self.zones], dtype=np.float64)
        ab = np.array([(z.b[0] - z.a[0], z.b[1] - z.a[1]) for z in self.zones])
        length2 = np.array([d[0] * d[0] + d[1] * d[1] for d in ab.tolist()])
        reach = np.array([z.radius + EDGE_M for z in self.zones])
        cols = (a[:, 0], a[:, 1], ab[:, 0], ab[:, 1], np.where(length2 > 0, length2, 1.0),
                reach)
        return tuple(c.astype(np.float32)[:, None] for c in cols)

    @functools.cached_property
    def _points(self) -> npt.NDArray[np.bool_]:
        """Zones whose segment is one point."""
        return np.array([(z.b[0] - z.a[0]) ** 2 + (z.b[1] - z.a[1]) ** 2 == 0
                         for z in self.zones], dtype=bool)

    def level(self, x: FloatArray, y: FloatArray, t: float) -> FloatArray:
        """Every zone at once, (zones, points): the same float32 steps, zone by zone, as a
        loop over the zones would take (the scalars cast to float32 as numpy casts them),
        and the zones' shares added in their order, so the light is the loop's to the bit."""
        shape = np.shape(x)
        out = np.ones(shape, dtype=np.float32).ravel()
        if not self.zones:
            return np.maximum(out.reshape(shape), DARKEST)
        ax, ay, dx, dy, length2, reach = self._segments
        px = np.asarray(x, dtype=np.float32).ravel()[None, :]
        py = np.asarray(y, dtype=np.float32).ravel()[None, :]
        s = np.clip(((px - ax) * dx + (py - ay) * dy) / length2, 0.0, 1.0)
        s[self._points] = 0.0  # a zone that is one point: its distance is to the point
        d = np.hypot(px - (ax + s * dx), py - (ay + s * dy))
        weight = np.clip((reach - d) / np.float32(EDGE_M), 0.0, 1.0)
        levels = np.array([z.level * (1.0 + z.flicker * math.sin(2 * math.pi * z.flicker_hz * t))
                           - 1.0 for z in self.zones], dtype=np.float32)
        weight *= levels[:, None]
        for share in weight:  # in the zones' order: a sum's rounding depends on it
            out += share
        return np.maximum(out.reshape(shape), DARKEST)


def light_field(spec: WorldSpec, light: LightRealism, seed: int) -> LightField | None:
    """The run's light: None while the light knob is off (ideal); else the world file's
    zones, or, for a world without any, zones drawn from the seed."""
    if light == LightRealism():
        return None
    return LightField(spec.lights or drawn_zones(spec, light, seed))


def drawn_zones(spec: WorldSpec, light: LightRealism, seed: int) -> tuple[LightZone, ...]:
    """Zones for a world that names none: along each corridor, a Poisson number of them
    (``zones_per_10m``), each a stretch of 1-4 m at a log-normal level (``level_spread``),
    a share of them flickering (a failing tube)."""
    rng = draw(seed, "light.zones")
    zones = []
    for c in spec.corridors:
        a, b = spec.landmarks[c.a].xy, spec.landmarks[c.b].xy
        length = math.dist(a, b)
        for _ in range(int(rng.poisson(light.zones_per_10m * length / 10.0))):
            half = rng.uniform(*ZONE_LENGTH_M) / 2 / max(length, 1e-9)
            mid = rng.uniform(0.0, 1.0)
            f0, f1 = max(0.0, mid - half), min(1.0, mid + half)
            level = float(np.exp(rng.normal(0.0, light.level_spread)))
            flickers = rng.random() < light.flicker_share
            zones.append(LightZone(
                (a[0] + f0 * (b[0] - a[0]), a[1] + f0 * (b[1] - a[1])),
                (a[0] + f1 * (b[0] - a[0]), a[1] + f1 * (b[1] - a[1])), c.width / 2, level,
                light.flicker_depth if flickers else 0.0,
                light.flicker_hz if flickers else 0.0))
    return tuple(zones)


def light_map(field: LightField, depth: npt.NDArray[np.float32], eye: Sequence[float],
              target: Sequence[float], vfov_deg: float, near: float, far: float,
              t: float) -> FloatArray:
    """The light on what each pixel sees, (height, width) float32: the point behind a pixel
    is found from pybullet's depth buffer ``depth`` (0..1) on a grid of ``GRID`` pixels, lit
    there, and the grid is smoothed back to the frame's size."""
    h, w = depth.shape
    rows = np.arange(GRID // 2, h, GRID)
    cols = np.arange(GRID // 2, w, GRID)
    d = depth[GRID // 2::GRID, GRID // 2::GRID].astype(np.float64)  # rows x cols
    # The tiny renderer leaves NaN in its depth buffer at rare singular poses (a wall's
    # triangle edge in the eye's plane; its pixels come out black): lit as at the lens.
    np.nan_to_num(d, copy=False, nan=0.0, posinf=1.0, neginf=0.0)
    z = far * near / (far - (far - near) * d)  # distance along the view axis
    e = np.asarray(eye, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - e
    f /= np.linalg.norm(f)
    r = np.array([f[1], -f[0], 0.0])  # f x up, up = (0, 0, 1): np.cross's terms, exactly
    r /= np.linalg.norm(r)
    u = np.array([r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2],
                  r[0] * f[1] - r[1] * f[0]])  # r x f, as np.cross works it, at a tenth
    tan_v = math.tan(math.radians(vfov_deg) / 2)
    xn = (2 * (cols + 0.5) / w - 1) * tan_v * w / h
    yn = (1 - 2 * (rows + 0.5) / h) * tan_v
    ray = f + xn[None, :, None] * r + yn[:, None, None] * u  # (rows, cols, 3)
    points = e + z[:, :, None] * ray
    grid = field.level(points[:, :, 0].astype(np.float32), points[:, :, 1].astype(np.float32),
                       t)
    return np.asarray(cv2.resize(grid, (w, h), interpolation=cv2.INTER_LINEAR),
                      dtype=np.float32)
