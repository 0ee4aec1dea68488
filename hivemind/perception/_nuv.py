"""Intensity-normalised YUV ("NUV", seed 7.1).

BT.601 luma and colour differences on 0..255 RGB::

    Y = 0.299 R + 0.587 G + 0.114 B
    U = 0.492 (B - Y)          V = 0.877 (R - Y)
    NU = 100 U / max(Y, Y_MIN)  NV = 100 V / max(Y, Y_MIN)

Dividing by the intensity makes a surface's (NU, NV) nearly independent of how
brightly it is lit (the tracker's colour models stay valid as a ball rolls from
light into shade); ``Y_MIN`` keeps near-black pixels, whose chroma is noise,
from blowing up. The scale (100) puts the values in the tens, like the seed's
Table 7-1 (its camera's channels differ from these, so its numbers do not
carry over; ours are calibrated on the testbed, docs/perception.md).

Per-frame conversion goes through lookup tables indexed by RGB quantised to
6 bits a channel (``rgb_index``): one gather per table instead of a dozen
float operations per pixel.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Y_MIN = 16.0
SCALE = 100.0
BITS = 6
_SHIFT = 8 - BITS
_LEVELS = 1 << BITS

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]
IntArray = npt.NDArray[np.intp]
U8Array = npt.NDArray[np.uint8]


def yuv(rgb: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Y, U, V of RGB values (last axis R, G, B; 0..255)."""
    a = np.asarray(rgb, dtype=np.float64)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    y = 0.299 * r + 0.587 * g + 0.114 * b
    return y, 0.492 * (b - y), 0.877 * (r - y)


def nuv(rgb: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Y, NU, NV of RGB values (last axis R, G, B; 0..255)."""
    y, u, v = yuv(rgb)
    norm = SCALE / np.maximum(y, Y_MIN)
    return y, u * norm, v * norm


def rgb_index(image: U8Array) -> IntArray:
    """Per-pixel index into the 6-bit RGB lookup tables."""
    q = image >> _SHIFT
    index: IntArray = ((q[..., 0].astype(np.intp) << (2 * BITS))
                       | (q[..., 1].astype(np.intp) << BITS) | q[..., 2].astype(np.intp))
    return index


def _bin_centres() -> FloatArray:
    levels = (np.arange(_LEVELS) << _SHIFT) + (1 << _SHIFT) / 2 - 0.5
    r, g, b = np.meshgrid(levels, levels, levels, indexing="ij")
    return np.stack([r.ravel(), g.ravel(), b.ravel()], axis=-1)


class NuvTables:
    """Y, NU and NV of every 6-bit RGB bin (float32, 2^18 entries each). With ``gains``
    (a camera's per-channel response, ``_calibrate``) each bin is first divided by them:
    the tables then give the colour a camera of the configured response would have seen."""

    def __init__(self, gains: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        self.gains = gains
        y, nu, nv = nuv(_bin_centres() / np.asarray(gains, dtype=np.float64))
        self.y: Float32Array = y.astype(np.float32)
        self.nu: Float32Array = nu.astype(np.float32)
        self.nv: Float32Array = nv.astype(np.float32)

    def convert(self, image: U8Array) -> tuple[Float32Array, Float32Array, IntArray]:
        """(NU, NV, bin index) images of an RGB frame."""
        idx = rgb_index(image)
        return self.nu[idx], self.nv[idx], idx


_TABLES: NuvTables | None = None


def tables() -> NuvTables:
    """The shared lookup tables (built on first use)."""
    global _TABLES
    if _TABLES is None:
        _TABLES = NuvTables()
    return _TABLES
