"""The chroma noise floor: below what intensity a pixel's colour is the camera's noise.

Theory of operation
===================

NU and NV divide the colour differences by the intensity (``_nuv``), so a dark
pixel's chroma is its noise amplified: at Y = 13 a level or two of sensor noise
is a swing of 15-30 in NV, as wide as a whole colour model. A baseboard in
shadow, the floor under the robot in a vignetted corner, a dim stretch of
corridor then hold scattered pixels of every colour, and a tracker looking for
green over the whole image finds a dozen of them (the false sightings at
``--realism seed``: the tracker's cluster on the baseboard's noise).

The floor is measured from the frame itself, not fitted to a camera: the
chroma of two horizontally adjacent pixels of one surface differs by the noise
alone (surfaces here are of one colour; their texture is in intensity), so the
robust spread (median) of the neighbour differences of NU and NV, among pairs
binned by the darker pixel's Y, is the chroma noise at that intensity. From
the darkest bin up, every bin noisier than ``tolerance`` raises the floor to
its top; the first quiet bin ends the scan (brighter bins hold the edges and
shading of objects, not more noise). More gain (a dim corridor, the AGC turned
up) is more noise and a higher floor; an ideal camera has none and the floor
stays at ``Y_MIN``.

The tolerance comes from the colour models (``tolerance_for``): noise matters
when it can carry a grey pixel (a wall, a baseboard) into a model's acquisition
box, so it is the nearest box's distance from grey over ``Z`` s.d. (green's box
lies 33 NV from grey: 8.2).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from ._colours import ColourModel
from ._nuv import Y_MIN

Float32Array = npt.NDArray[np.float32]

BIN = 8.0  # Y levels a bin
TOP = 128.0  # bins up to mid-grey: brighter pixels' chroma is never noise-dominated here
MIN_PAIRS = 24  # a bin with fewer neighbour pairs says nothing
TOLERANCE = 8.0  # NU/NV s.d. beyond which chroma is not trusted (no model to derive it from)
Z = 4.0  # s.d. of noise a pixel may swing: 3e-5 of pixels, under one a 160x120 frame
_MAD = 1.4826 / np.sqrt(2.0)  # median |a - b| of two N(0, s) draws -> s


def noise_floor(y: Float32Array, nu: Float32Array, nv: Float32Array,
                tolerance: float = TOLERANCE) -> float:
    """The intensity below which this frame's chroma is noise (at least ``Y_MIN``): from the
    darkest bin up, the top of each bin whose noise exceeds ``tolerance``, until the first
    bin that is quiet (brighter bins hold surfaces' edges and shading, not more noise).
    Bins are measured lazily, darkest first: the scan usually ends within a few."""
    dark = np.minimum(y[:, 1:], y[:, :-1])
    keep = dark < TOP
    if not keep.any():
        return Y_MIN
    bins = (dark[keep] / BIN).astype(np.intp)
    diff = np.maximum(np.abs(nu[:, 1:] - nu[:, :-1])[keep], np.abs(nv[:, 1:] - nv[:, :-1])[keep])
    floor = Y_MIN
    for b in range(int(TOP / BIN)):
        part = diff[bins == b]
        if part.size < MIN_PAIRS:
            continue
        if float(np.median(part)) * _MAD <= tolerance:
            break
        floor = max(floor, (b + 1) * BIN)
    return floor


def tolerance_for(models: Iterable[ColourModel], threshold: float, z: float = Z) -> float:
    """The chroma noise (s.d.) a frame may have before a grey pixel's noise can carry it
    into a colour model's acquisition box (``threshold`` initial stdevs about its mean)
    ``z`` s.d. away: the nearest box's distance from grey, over ``z``."""
    margins = []
    for m in models:
        gaps = [max(0.0, abs(a.mean) - threshold * a.stdev) for a in (m.nu, m.nv)]
        if max(gaps) > 0.0:
            margins.append(max(gaps))  # a pixel must reach the box in both axes
    return min(margins) / z if margins else TOLERANCE


def trusted(y: Float32Array, nu: Float32Array, nv: Float32Array, floor: float
            ) -> tuple[Float32Array, Float32Array]:
    """NU and NV with the pixels darker than ``floor`` made NaN (no model matches NaN)."""
    dark = y < floor
    if not dark.any():
        return nu, nv
    return (np.where(dark, np.float32(np.nan), nu).astype(np.float32),
            np.where(dark, np.float32(np.nan), nv).astype(np.float32))
