"""Polly-style depth from one camera frame (seed 7.5.4, after Horswill 1994).

Theory of operation
===================

The floor is the one surface the robot knows the colour of (the carpet, a
``FloorModel``). Every pixel is labelled floor or not through a lookup table
on 6-bit RGB. Scanning each column up from the bottom of the image, the first
non-floor pixel (Polly's "lowest non-floor pixel") is where the floor ends in
that direction: a wall's baseboard, a ball, another robot's base. A pixel
counts as non-floor only when the ``solid_rows - 1`` above it are too, so a
mislabelled colour sample does not make a phantom obstacle. The camera's colour
is coarser than its pixels (the composite chroma's narrow band, the
framegrabber's compression keeping one colour sample per 2 x 2 pixels, then
smoothing it back up), so one noisy colour sample mislabels two rows at once,
and on a dark floor in a dim stretch (NU, NV divide by Y) a few columns in
each frame held such a pair a metre ahead: the centre's closest distance read
0.9-1 m and follow-corridor crept at 0.1 m/s down a clear corridor. A run of
three outlasts a sample; whatever ends the floor in fact (a baseboard, a ball,
a foot) stands many rows tall, and its lowest row is where it was.

The floor model's chroma tolerance was measured with a clean camera; a noisy one
(a dim stretch, the AGC turned up, a dark carpet: NU, NV divide by Y) spreads
the floor's chroma further. So each frame measures its own chroma noise on the
floor just ahead (``floor_noise``: neighbour differences, as ``_noise`` does)
and widens the tolerance by ``noise_z`` s.d. of it, in quadrature, never so far
that a grey pixel of the floor's brightness (trousers, a bin) comes within
``noise_z`` s.d. of the box (``floor_tolerance``). A clean camera measures no
noise and is labelled by the lookup table as before.

Because the floor is flat and the camera's height and tilt are known, the
image row of that boundary is a distance: the boundary point of column ``c``
is the floor point just below its lowest non-floor pixel ``r``
(``CameraGeometry.floor_point(r + 0.5, c)``), in the robot frame (x forward,
y left). A column whose floor reaches the horizon sees free space to the end
of the corridor (infinite range); one whose bottom pixel is already non-floor
has something closer than the camera can see (``blocked``).

From the per-column profile the behaviors take:

* the closest distance in the left, centre and right thirds of the image
  (a low order statistic rather than the minimum, so one bad column does not
  stop the robot);
* a wall in the left and in the right third, by a least-squares line fit of
  boundary row against column: ``wall? = error < min_error and slope > min_slope``
  (the seed's rule). A wall along the corridor is a steep line through the
  vanishing point; a wall across the corridor is nearly level and is not a
  side wall; an opening or a corner leaves a large fit error;
* the vanishing point: the column where the two wall lines cross, or where
  the one wall line found meets the horizon. Its offset from the image centre
  is the robot's heading relative to the corridor, ``atan((vp - cx) / f)``.

Thresholds in pixels are given for a 160-pixel-wide image and scaled with the
width, so the same configuration serves 80x60 and 160x120 cameras.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._camera import CameraGeometry
from ._colours import DEFAULT_FLOOR, FloorModel
from ._nuv import Float32Array, NuvTables, U8Array, rgb_index, tables

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]


@dataclass(frozen=True)
class DepthConfig:
    wall_max_error_px: float = 1.6  # RMS residual of the wall line fit (at 160 px wide)
    wall_min_slope: float = 0.25  # |d row / d column| of a side wall
    wall_min_columns: float = 0.3  # fraction of a region's columns the fit needs
    region_order: float = 0.06  # closest distance = this quantile of a region's columns
    max_range: float = 30.0  # m, what "free to the horizon" reads as
    solid_rows: int = 3  # non-floor rows in a run before the floor ends (a colour sample: 2)
    noise_z: float = 3.0  # s.d. of the frame's chroma noise a floor pixel may swing (0: off)


@dataclass(frozen=True)
class LineFit:
    slope: float  # d row / d column
    intercept: float  # row at column 0
    error: float  # RMS residual, pixels
    columns: int
    wall: bool

    def row_at(self, col: float) -> float:
        return self.slope * col + self.intercept

    def col_at(self, row: float) -> float:
        return (row - self.intercept) / self.slope if self.slope else math.nan


NO_FIT = LineFit(0.0, 0.0, math.inf, 0, False)


@dataclass(frozen=True)
class Depth:
    """One frame's depth map and what the behaviors read from it."""

    rows: IntArray  # lowest non-floor row per column (-1: floor to the top)
    x: FloatArray  # boundary point per column, robot frame (m); NaN: free to the horizon
    y: FloatArray
    range: FloatArray  # m from the base's centre; max_range when free
    blocked: BoolArray  # the column's bottom pixel is already not floor
    left: float  # closest distance in the left, centre and right thirds (m)
    centre: float
    right: float
    left_wall: LineFit
    right_wall: LineFit
    vanishing_point: float | None  # column, or None without a wall

    def heading_offset(self, geometry: CameraGeometry) -> float | None:
        """Robot heading minus corridor heading (rad, CCW) from the vanishing point."""
        if self.vanishing_point is None:
            return None
        return math.atan((self.vanishing_point - geometry.cx) / geometry.f)


def solid_runs(nonfloor: BoolArray, rows: int) -> BoolArray:
    """Non-floor pixels with the ``rows - 1`` pixels above them non-floor too (the top rows:
    as many as there are)."""
    solid = nonfloor.copy()
    for k in range(1, rows):
        solid[k:] &= nonfloor[:-k]
    return solid


QUANTUM = 0.5  # NU/NV: a widening smaller than this changes nothing the 6-bit tables tell
NOISE_MIN_PAIRS = 24  # neighbour pairs of floor before a frame's noise is measured
_MAD = 1.4826 / math.sqrt(2.0)  # median |a - b| of two N(0, s) draws -> s


def floor_noise(yy: Float32Array, uu: Float32Array, vv: Float32Array, floor: FloorModel
                ) -> float:
    """The chroma noise (s.d.) of the floor in these rows (the bottom fifth of a frame: the
    floor just ahead): the robust spread of the NU and NV differences of horizontally
    adjacent pixels that are both floor-like (the floor's Y tolerance, twice its chroma
    tolerance); 0 with too few pairs. One surface's chroma differs from pixel to pixel by
    the noise alone (``_noise``)."""
    like = ((np.abs(yy - floor.y) <= floor.y_tol) & (np.abs(uu - floor.nu) <= 2 * floor.chroma_tol)
            & (np.abs(vv - floor.nv) <= 2 * floor.chroma_tol))
    pair = like[:, 1:] & like[:, :-1]
    if int(pair.sum()) < NOISE_MIN_PAIRS:
        return 0.0
    d = np.concatenate([np.abs(np.diff(uu, axis=1))[pair], np.abs(np.diff(vv, axis=1))[pair]])
    return float(np.median(d)) * _MAD


def floor_tolerance(floor: FloorModel, sigma: float, z: float) -> float:
    """The floor's chroma tolerance in a frame with chroma noise ``sigma``: the configured
    tolerance (the floor's own spread, measured with a clean camera) and ``z`` s.d. of noise
    added in quadrature, but never so wide that a grey pixel of the floor's brightness (a
    passer-by's trousers, a bin, a robot) comes within ``z`` s.d. of the box: a grey pixel
    is outside while one axis is, so the bound is the floor's larger chroma distance from
    grey less ``z`` s.d."""
    wide = math.hypot(floor.chroma_tol, z * sigma)
    cap = max(abs(floor.nu), abs(floor.nv)) - z * sigma
    return max(floor.chroma_tol, min(wide, cap))


class DepthSensor:
    """Frames in, ``Depth`` out; tables built once per camera geometry."""

    def __init__(self, geometry: CameraGeometry, floor: FloorModel = DEFAULT_FLOOR,
                 config: DepthConfig | None = None, nuv_tables: NuvTables | None = None
                 ) -> None:
        self.geometry = geometry
        self.floor = floor
        self.config = config or DepthConfig()
        self.tables = t = nuv_tables or tables()  # the camera's calibration (``_calibrate``)
        self._floor_lut: BoolArray = ((np.abs(t.y - floor.y) <= floor.y_tol)
                                      & (np.abs(t.nu - floor.nu) <= floor.chroma_tol)
                                      & (np.abs(t.nv - floor.nv) <= floor.chroma_tol))
        w = geometry.width
        self._cols = np.arange(w)
        self._thirds = (slice(0, w // 3), slice(w // 3, w - w // 3), slice(w - w // 3, w))
        g = geometry
        bx, by = g.floor_x, g.floor_y
        self._bx = np.vstack([bx, np.full((1, w), np.nan)])  # row -1 (index H) -> NaN
        self._by = np.vstack([by, np.full((1, w), np.nan)])
        self._bottom_range = float(np.hypot(bx[-1, w // 2], by[-1, w // 2]))
        self._min_row = int(math.floor(g.horizon_row)) + 1  # boundary rows above are free space
        self._scale = w / 160.0

    def floor_mask(self, image: U8Array) -> BoolArray:
        """Floor pixels: the floor model's box, its chroma tolerance widened by this frame's
        chroma noise (``floor_tolerance``; the lookup table where that widens it by less than
        the tables' quantisation, as with a clean camera)."""
        idx = rgb_index(image)
        f, t, z = self.floor, self.tables, self.config.noise_z
        if z <= 0.0:
            return self._floor_lut[idx]
        ahead = idx[idx.shape[0] - max(1, idx.shape[0] // 5):]
        sigma = floor_noise(t.y[ahead], t.nu[ahead], t.nv[ahead], f)
        tol = floor_tolerance(f, sigma, z)
        if tol - f.chroma_tol < QUANTUM:
            return self._floor_lut[idx]
        y, nu, nv = t.y[idx], t.nu[idx], t.nv[idx]
        mask: BoolArray = ((np.abs(y - f.y) <= f.y_tol) & (np.abs(nu - f.nu) <= tol)
                           & (np.abs(nv - f.nv) <= tol))
        return mask

    def measure(self, image: U8Array) -> Depth:
        g, cfg = self.geometry, self.config
        h, w = g.height, g.width
        if image.shape[:2] != (h, w):
            raise ValueError(f"frame is {image.shape[1]}x{image.shape[0]}, camera is {w}x{h}")
        solid = solid_runs(~self.floor_mask(image), cfg.solid_rows)
        from_bottom = np.argmax(solid[::-1], axis=0)
        found = solid[h - 1 - from_bottom, self._cols]
        rows: IntArray = np.where(found, h - 1 - from_bottom, -1).astype(np.intp)
        use = np.where(rows >= self._min_row, rows, h)  # index h: the NaN row
        x = self._bx[use, self._cols]
        y = self._by[use, self._cols]
        blocked = rows == h - 1
        rng = np.hypot(x, y)
        rng = np.where(np.isnan(rng), cfg.max_range, rng)
        rng = np.where(blocked, np.minimum(rng, self._bottom_range), rng)
        left, centre, right = (self._closest(rng[s]) for s in self._thirds)
        lfit = self._fit(rows, self._thirds[0], -1)
        rfit = self._fit(rows, self._thirds[2], +1)
        return Depth(rows, x, y, rng, blocked, left, centre, right, lfit, rfit,
                     self._vanishing_point(lfit, rfit))

    def _closest(self, values: FloatArray) -> float:
        k = int(self.config.region_order * len(values))
        return float(np.partition(values, k)[k])

    def _fit(self, rows: IntArray, region: slice, sign: int) -> LineFit:
        cfg = self.config
        cols = self._cols[region]
        r = rows[region]
        ok = (r >= self._min_row + 1) & (r < self.geometry.height - 1)
        n = int(ok.sum())
        if n < max(4, cfg.wall_min_columns * len(cols)):
            return NO_FIT
        c = cols[ok].astype(np.float64)
        rr = r[ok].astype(np.float64)
        cm, rm = c.mean(), rr.mean()
        var = float(((c - cm) ** 2).sum())
        slope = float(((c - cm) * (rr - rm)).sum() / var)
        intercept = float(rm - slope * cm)
        error = float(np.sqrt(np.mean((rr - (slope * c + intercept)) ** 2)))
        wall = (error < cfg.wall_max_error_px * self._scale and slope * sign > cfg.wall_min_slope)
        return LineFit(slope, intercept, error, n, wall)

    def _vanishing_point(self, left: LineFit, right: LineFit) -> float | None:
        if left.wall and right.wall and left.slope != right.slope:
            return (right.intercept - left.intercept) / (left.slope - right.slope)
        horizon = self.geometry.horizon_row
        if left.wall:
            return left.col_at(horizon)
        if right.wall:
            return right.col_at(horizon)
        return None
