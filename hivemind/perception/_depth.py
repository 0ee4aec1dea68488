"""Polly-style depth from one camera frame (seed 7.5.4, after Horswill 1994).

Theory of operation
===================

The floor is the one surface the robot knows the colour of (the carpet, a
``FloorModel``). Every pixel is labelled floor or not through lookup tables
on 6-bit RGB: its chroma (NU, NV) within the model's tolerance, and its
brightness Y within ``y_tol`` of the floor's brightness *in this frame*. The
building's light is not even (a dim stretch of corridor, an open office door:
docs/realism.md's light zones), and the camera's auto-exposure meters the whole
frame, walls and all, and lags: on the floor of a dim stretch at seed the
configured Y of 77 read 41-53, outside its +-30, the whole floor ahead was "not
floor", the depth map read 0.94 m (the bottom row) in every column, and the robot
crept along at 0.1 m/s for as long as the stretch lasted (a sentry chasing an
intruder covered 14 m in 100 s). So the floor's Y is measured each frame from
the floor-chroma pixels of the patch right ahead at the bottom of the image (the
floor the robot is about to drive on), when most of that patch has the floor's
chroma, and held within what the light can do to it (``FLOOR_LIGHT_Y``); the
chroma divides the brightness out, but not a camera's black offsets, which give
a dim floor more chroma than a bright one: the chroma box is centred on the
floor's chroma in that patch too, at most half the tolerance from the model's and
never nearer grey (``DepthSensor.chroma_centre``). A real camera's noise and its
JPEG blocks also scatter floor pixels out of the chroma box (the floor's chroma
lies only 11-13 NU/NV from grey, the tolerance is 8); two such pixels stacked in
a column end the floor there, a metre ahead. So on a noisy frame the chroma is
averaged over a window before it is tested, widened until the averaged chroma of
the same patch spreads no more than the tolerance allows (``DepthSensor.smoothed``;
the noise is coarser than a pixel, so it is measured through the window, not
predicted; none on an ideal camera). Brightness, which tells the floor from the
dark baseboard and the pale walls, is not averaged: those edges stay sharp.

Scanning each column up from the bottom of the image, the first non-floor
pixel (Polly's "lowest non-floor pixel") is where the floor ends in that
direction: a wall's baseboard, a ball, another robot's base. A pixel counts
as non-floor only when the ``solid_rows - 1`` above it are too, so a
mislabelled colour sample does not make a phantom obstacle. The camera's colour
is coarser than its pixels (the composite chroma's narrow band, the
framegrabber's compression keeping one colour sample per 2 x 2 pixels, then
smoothing it back up), so one noisy colour sample mislabels two rows at once: a
few columns in each frame held such a pair a metre ahead, and follow-corridor
crept at 0.1 m/s down a clear corridor. A run of three outlasts a sample;
whatever ends the floor in fact (a baseboard, a ball, a foot) stands many rows
tall, and its lowest row is where it was.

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

import cv2
import numpy as np
import numpy.typing as npt

from ._camera import CameraGeometry
from ._colours import DEFAULT_FLOOR, FloorModel
from ._noise import Z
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
    floor_light: bool = True  # measure the floor's Y each frame (False: the model's, fixed)
    floor_noise: bool = True  # on a noisy frame, label the floor on smoothed chroma
    floor_chroma: bool = True  # measure the floor's chroma each frame (False: the model's)


# The floor's Y this frame may be this many times the model's: a light level from a quarter to
# four times the usual (a dim stretch at EN 12464-1's least uniformity, 0.4, and the seed's
# light spread below it; an open office door's daylight), through the camera's 1/2.2 gamma,
# before the auto-exposure takes any of it back.
FLOOR_LIGHT_Y = (0.25 ** (1 / 2.2), 4.0 ** (1 / 2.2))
FLOOR_PATCH_ROWS = 0.125  # the patch right ahead: this share of the rows at the bottom ...
FLOOR_PATCH_SHARE = 0.5  # ... whose floor chroma must cover this share of it to be measured
FLOOR_WINDOW_PX = 9  # the widest chroma window (at 160 wide): a JPEG block (8) and its edge
# The floor's chroma this frame may lie this share of the chroma tolerance from the model's
# (the box then still overlaps the model's by half), and never nearer grey than the model's:
# the walls, the baseboard and a passer-by's grey clothes stay as far outside it as before.
FLOOR_CHROMA_SHIFT = 0.5
MAD_SD = 1.4826  # median |x - median| of N(0, s) draws -> s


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


class DepthSensor:
    """Frames in, ``Depth`` out; tables built once per camera geometry."""

    def __init__(self, geometry: CameraGeometry, floor: FloorModel = DEFAULT_FLOOR,
                 config: DepthConfig | None = None, nuv_tables: NuvTables | None = None
                 ) -> None:
        self.geometry = geometry
        self.floor = floor
        self.config = config or DepthConfig()
        self.tables = t = nuv_tables or tables()  # the camera's calibration (``_calibrate``)
        self._chroma_lut: BoolArray = ((np.abs(t.nu - floor.nu) <= floor.chroma_tol)
                                       & (np.abs(t.nv - floor.nv) <= floor.chroma_tol))
        self._floor_lut: BoolArray = (np.abs(t.y - floor.y) <= floor.y_tol) & self._chroma_lut
        self._y8 = np.clip(np.rint(t.y), 0, 255).astype(np.uint8)  # whole levels: a cheap gather
        w = geometry.width
        h = geometry.height
        self._max_window = max(3, int(FLOOR_WINDOW_PX * w / 160.0) | 1)
        self.patch = (slice(h - max(1, int(round(FLOOR_PATCH_ROWS * h))), h),
                       slice(w // 3, w - w // 3))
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
        index = rgb_index(image)
        if not self.config.floor_light:
            return self._floor_lut[index]
        chroma = self._floor_chroma(index)
        y = self._y8[index]
        near = np.abs(np.arange(256.0) - self.floor_y(chroma, y)) <= self.floor.y_tol
        mask: BoolArray = chroma & near[y]
        return mask

    def _floor_chroma(self, index: IntArray) -> BoolArray:
        """Pixels of the floor's chroma as this frame shows it: on a noisy frame the chroma
        averaged over a window wide enough (``smoothed``) that the noise no longer carries
        floor pixels out of the tolerance, and the box centred on the floor right ahead
        (``chroma_centre``). With both off, the model's box (the lookup table's)."""
        cfg, t, f = self.config, self.tables, self.floor
        if not (cfg.floor_noise or cfg.floor_chroma):
            return self._chroma_lut[index]
        nu, nv = t.nu[index], t.nv[index]
        if cfg.floor_noise:
            _, nu, nv = self.smoothed(nu, nv)
        c_nu, c_nv = self.chroma_centre(nu[self.patch], nv[self.patch]) if cfg.floor_chroma \
            else (f.nu, f.nv)
        tol = f.chroma_tol
        inside: BoolArray = (np.abs(nu - c_nu) <= tol) & (np.abs(nv - c_nv) <= tol)
        return inside

    def smoothed(self, nu: Float32Array, nv: Float32Array
                 ) -> tuple[int, Float32Array, Float32Array]:
        """The window (odd, pixels; 1: none) and NU and NV averaged over it: the narrowest
        (at most ``FLOOR_WINDOW_PX``) after which the chroma of the patch right ahead spreads
        no more than the tolerance over ``Z``, its robust spread measured after the averaging,
        not predicted from before it. The camera's chroma noise is not independent pixel to
        pixel (a colour sample spans two rows and two columns, the JPEG's blocks eight), so a
        window of side k does not divide it by k: at seed, windows sized so left holes 4-8
        pixels across in the floor a metre ahead, and the depth map's centre read the bottom
        row down clear corridors (sending follow-corridor to the sonar at 0.35 m/s).
        An ideal camera has no spread and no window."""
        k, out_nu, out_nv = 1, nu, nv
        while self.spread(out_nu[self.patch], out_nv[self.patch]) * Z > self.floor.chroma_tol \
                and k < self._max_window:
            k += 2
            out_nu = cv2.blur(nu, (k, k)).astype(np.float32, copy=False)
            out_nv = cv2.blur(nv, (k, k)).astype(np.float32, copy=False)
        return k, out_nu, out_nv

    @staticmethod
    def spread(nu: Float32Array, nv: Float32Array) -> float:
        """The larger robust s.d. (MAD) of NU and NV over a patch: one surface's, so its
        pixels differ by the noise alone, the JPEG's blocks included (which neighbour
        differences miss)."""
        return max(MAD_SD * float(np.median(np.abs(p - np.median(p)))) for p in (nu, nv))

    def chroma_centre(self, nu: Float32Array, nv: Float32Array) -> tuple[float, float]:
        """The floor's NU, NV this frame: the median over the pixels of the patch right ahead
        within twice the tolerance of the model, where they cover most of it (else the
        model's), at most ``FLOOR_CHROMA_SHIFT`` of the tolerance from the model's, and the
        model's where it would come nearer grey. A camera's black offsets are added to every
        pixel, so the chroma they give a surface grows as its light falls (a dim stretch, the
        vignetted bottom of the frame): at seed a robot's floor read NU, NV 9.5, -9.2 against
        the model's 8.1, -7.1, a quarter of the tolerance gone before any noise."""
        f = self.floor
        near = (np.abs(nu - f.nu) <= 2 * f.chroma_tol) & (np.abs(nv - f.nv) <= 2 * f.chroma_tol)
        if near.mean() < FLOOR_PATCH_SHARE:
            return f.nu, f.nv
        most = FLOOR_CHROMA_SHIFT * f.chroma_tol
        c_nu = f.nu + float(np.clip(np.median(nu[near]) - f.nu, -most, most))
        c_nv = f.nv + float(np.clip(np.median(nv[near]) - f.nv, -most, most))
        if max(abs(c_nu), abs(c_nv)) < max(abs(f.nu), abs(f.nv)):
            return f.nu, f.nv  # grey would come nearer the box than the model lets it
        return c_nu, c_nv

    def floor_y(self, chroma: BoolArray, y: npt.NDArray[np.uint8]) -> float:
        """The floor's Y in this frame: the median over the floor-chroma pixels of the patch
        right ahead, where they cover most of it (else the model's), within
        ``FLOOR_LIGHT_Y`` of the model's."""
        model = self.floor.y
        patch = chroma[self.patch]
        if patch.mean() < FLOOR_PATCH_SHARE:
            return model
        seen = float(np.median(y[self.patch][patch]))
        return float(np.clip(seen, model * FLOOR_LIGHT_Y[0], model * FLOOR_LIGHT_Y[1]))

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
