"""An obstacle, not the corridor's end: what the depth map shows of a thing in the way.

Theory of operation
===================

A wall across the corridor (a T's crossbar, a corner, a dead end) closes every ray down
the corridor at about one range; a ball, a bin or a person standing in it closes only a few
columns, and the columns beside it see past it (the floor beyond, the side walls further
on). The seed's robots stopped at any of them alike; on a floor it had never seen one
took a ball in a narrow corridor for a wall, committed to the wrong landmark there and
was stuck (issue 34). Two readings of one depth map (``Depth``, robot frame, or turned
into the corridor's frame by the caller):

``narrow_run``
    the run of columns around column ``j0`` whose boundary lies at about its range
    ``d0``: an *obstacle* when it ends inside the image, the columns just beyond it on
    both sides see at least ``STANDS_OUT_M`` further (a wall's edge cut off by the field of
    view or by a side opening does not), and it is at most ``max_width`` across.
    Pass-obstacle steers round such a run; see-wall-ahead leaves it out of its median.
``sees_past``
    stopped in front of something (``d`` ahead, the camera's near field blind), whether
    any column still sees down the corridor past it: a boundary ``STANDS_OUT_M`` beyond
    ``d`` within the corridor's lateral extent, or free floor to the horizon on a bearing
    close to the corridor's. Behind a wall across nothing is seen; beside a ball, a
    person's legs or a bin, the corridor goes on.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

STANDS_OUT_M = 0.5  # what is beside an obstacle is at least this much further away
RUN_NEAR_M = 0.1  # a run's columns lie within this nearer ...
RUN_FAR_M = 0.35  # ... and this further than its nearest column
SIDE_MARGIN_M = 0.2  # past a side wall's line by less than this is still the corridor
FREE_BEARING_RAD = math.radians(12.0)  # free to the horizon this near the corridor's axis


def narrow_run(x: FloatArray, y: FloatArray, blocked: BoolArray, j0: int,
               max_width: float) -> tuple[int, int] | None:
    """The columns ``a..b`` (inclusive) of the obstacle at column ``j0``, or None when what
    is there is no narrow obstacle (too wide, cut off by the image's edge, or not standing
    out from what is beside it). ``x``, ``y``: each column's boundary point (NaN free)."""
    ok = np.isfinite(x) & ~blocked
    if not ok[j0]:
        return None
    d0 = float(x[j0])
    near = ok & (x >= d0 - RUN_NEAR_M) & (x <= d0 + RUN_FAR_M)
    a = b = j0
    while a > 0 and near[a - 1]:
        a -= 1
    while b < len(x) - 1 and near[b + 1]:
        b += 1
    if a == 0 or b == len(x) - 1:
        return None
    for j in (a - 1, b + 1):
        if blocked[j] or (np.isfinite(x[j]) and x[j] < d0 + STANDS_OUT_M):
            return None
    ys = y[a:b + 1]
    if float(ys.max() - ys.min()) > max_width:
        return None
    return a, b


def sees_past(x: FloatArray, y: FloatArray, blocked: BoolArray, bearings: FloatArray,
              d: float, half_width: float) -> bool:
    """Whether some column sees down the corridor past a thing ``d`` ahead (corridor frame:
    ``x`` along it, ``y`` across, ``bearings`` each column's direction in that frame)."""
    far = ~blocked & np.isfinite(x) & (x > d + STANDS_OUT_M) \
        & (np.abs(y) <= half_width + SIDE_MARGIN_M)
    free = ~blocked & ~np.isfinite(x) & (np.abs(bearings) <= FREE_BEARING_RAD)
    return bool(far.any() or free.any())
