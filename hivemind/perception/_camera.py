"""Camera geometry: pixels to rays, rays to points on the floor (seed 7.5.4).

The robot's camera is a pinhole at ``height_m`` above the floor, ``forward_m``
ahead of the base's centre, pitched ``tilt_deg`` down, with a horizontal field
of view ``hfov_deg`` and square pixels. The robot frame is x forward, y left,
z up, origin at the base's centre on the floor. Pixel (row r, column c) has
its centre at image-plane coordinates ``u = (c - cx) / f`` (right) and
``v = (r - cy) / f`` (down), ``f = (W/2) / tan(hfov/2)``, where the principal
point ``(cy, cx)`` is the image centre ``((H-1)/2, (W-1)/2)`` moved by
``principal_offset`` pixels (a calibration: +0.5 column and -0.5 row on the
testbed's renderer, docs/perception.md); its ray in the
robot frame is ``(cos t - v sin t, -u, -sin t - v cos t)`` and meets the floor
at ``height / (sin t + v cos t)`` along it when that is positive (below the
horizon). Tables of floor x and y per pixel are computed once.

The numbers come from the robot's configuration (``[camera]`` in its TOML
file, see ``hivemind.perception.config``); the defaults are the testbed's mast
camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CameraMount:
    """The lens and where it sits on the robot, whatever the frame size: the one record of
    the mast camera that the testbed renders with and the robot calibrates from."""

    hfov_deg: float = 60.0
    height_m: float = 0.6  # "only about two feet off ground level" (seed 8.4)
    forward_m: float = 0.10  # ahead of the base's centre
    tilt_deg: float = 12.0  # "mounted at a slight downward angle" (seed 6.2)


MAST_CAMERA = CameraMount()  # the ProVideo CVC-514BC board camera on the Magellan (seed 6.2)


@dataclass(frozen=True)
class CameraGeometry:
    width: int = 160
    height: int = 120
    hfov_deg: float = MAST_CAMERA.hfov_deg
    height_m: float = MAST_CAMERA.height_m
    forward_m: float = MAST_CAMERA.forward_m
    tilt_deg: float = MAST_CAMERA.tilt_deg
    principal_offset: tuple[float, float] = (-0.5, 0.5)  # (row, column) pixels, calibrated
    # Boundary tables: the floor point just below pixel (r, c), i.e. at row r + 0.5, where
    # Polly's boundary lies when r is a column's lowest non-floor pixel (NaN above the horizon).
    floor_x: FloatArray = field(init=False, repr=False, compare=False)
    floor_y: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError("camera size must be positive")
        if not 0 < self.hfov_deg < 180:
            raise ValueError("hfov_deg must be within (0, 180)")
        rows, cols = np.mgrid[0:self.height, 0:self.width]
        fx, fy = self.floor_point(rows + 0.5, cols.astype(np.float64))
        object.__setattr__(self, "floor_x", fx)
        object.__setattr__(self, "floor_y", fy)

    @property
    def f(self) -> float:
        """Focal length in pixels."""
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def cx(self) -> float:
        """Principal point column (pixel-index coordinates)."""
        return (self.width - 1) / 2 + self.principal_offset[1]

    @property
    def cy(self) -> float:
        """Principal point row (pixel-index coordinates)."""
        return (self.height - 1) / 2 + self.principal_offset[0]

    @property
    def horizon_row(self) -> float:
        """Image row (continuous pixel-index coordinates) of the horizon."""
        return self.cy - self.f * math.tan(math.radians(self.tilt_deg))

    @classmethod
    def of(cls, width: int, height: int, mount: CameraMount = MAST_CAMERA) -> CameraGeometry:
        """A ``width`` x ``height`` camera on ``mount``."""
        return cls(width, height, mount.hfov_deg, mount.height_m, mount.forward_m,
                   mount.tilt_deg)

    @property
    def mount(self) -> CameraMount:
        return CameraMount(self.hfov_deg, self.height_m, self.forward_m, self.tilt_deg)

    def scaled(self, width: int, height: int) -> CameraGeometry:
        """The same camera at another resolution."""
        return CameraGeometry(width, height, self.hfov_deg, self.height_m, self.forward_m,
                              self.tilt_deg, self.principal_offset)

    def bearing_of_column(self, col: float) -> float:
        """Bearing (rad, counter-clockwise from straight ahead) of a column's centre."""
        return -math.atan((col - self.cx) / self.f)

    def column_of_bearing(self, bearing: float) -> float:
        """Continuous column seen at ``bearing`` (rad, CCW)."""
        return self.cx - self.f * math.tan(bearing)

    def project(self, x: float, y: float, z: float) -> tuple[float, float] | None:
        """(row, col) of a point in the robot frame, or None behind the camera."""
        t = math.radians(self.tilt_deg)
        dx, dy, dz = x - self.forward_m, y, z - self.height_m
        depth = dx * math.cos(t) - dz * math.sin(t)  # along the optical axis
        if depth <= 1e-9:
            return None
        down = -(dx * math.sin(t) + dz * math.cos(t))
        col = self.cx + self.f * (-dy) / depth
        row = self.cy + self.f * down / depth
        return (row, col)

    def row_of_floor_distance(self, x: float) -> float:
        """Image row (continuous) where the floor ``x`` metres ahead of the base appears."""
        p = self.project(x, 0.0, 0.0)
        return math.inf if p is None else p[0]

    def floor_point(self, row: FloatArray | float, col: FloatArray | float
                    ) -> tuple[FloatArray, FloatArray]:
        """Floor (x, y) in the robot frame seen at continuous (row, col); NaN above the horizon.

        ``floor_point(r + 0.5, c)`` is where the lowest non-floor pixel ``r`` of column ``c``
        meets the floor below it: Polly's boundary point.
        """
        r = np.asarray(row, dtype=np.float64)
        c = np.asarray(col, dtype=np.float64)
        u = (c - self.cx) / self.f
        v = (r - self.cy) / self.f
        t = math.radians(self.tilt_deg)
        down = math.sin(t) + v * math.cos(t)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(down > 1e-9, self.height_m / down, np.nan)
        return self.forward_m + s * (math.cos(t) - v * math.sin(t)), -s * u
