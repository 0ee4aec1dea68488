"""Learning the floor at start-up: the seed's adaptive spirit, for a floor nobody calibrated.

The depth map trusts one colour, the floor's. A robot switched on in a building whose floor is
not the one its configuration describes would take the whole floor for obstacles and crawl.
So at start-up it looks at the patch of floor right in front of it (the bottom rows, the
middle columns: a robot is switched on standing in a corridor) and, when its model does not
fit that patch but the patch is one even surface, takes the patch's median Y, NU, NV as the
floor. A model that fits already is kept: a calibrated configuration stays a refinement.

The patch is the floor only if the camera looks at the floor: a robot switched on beside a
wall, or turning on the spot at start-up, may have a wall filling it, which is one even
surface too (and at seed the front sonar, swept at 2 Hz and deaf to a smooth wall met
obliquely, need not say so). The floor lies below the camera, so in the image it ends below
the horizon row; a wall stands taller than the camera, so it goes on above it
(``rises_above_camera``). A wall close enough to fill the patch (the camera within about
0.7 m of it) fills every row from the patch up past the horizon; on the floor some row in
between is something else (the far wall's skirting, its other colour, the side walls).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from ._colours import FloorModel
from ._nuv import nuv

FIT = 0.6  # the model fits when this share of the patch is floor to it
EVEN = 0.8  # the patch is one surface when this share lies within the tolerances of its median
RISES = 0.5  # a row is the patch's surface when more than half of it is
ABOVE_PX = 4.0  # rows (at 160 wide) above the horizon that a surface rising past it must fill


def floor_patch(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The pixels of the floor just ahead: the bottom fifth, the middle two fifths."""
    h, w = image.shape[:2]
    return image[h - max(1, h // 5):, w * 3 // 10: w - w * 3 // 10]


def _surface_rows(image: npt.NDArray[np.uint8], top: float, model: FloorModel
                  ) -> npt.NDArray[np.float64]:
    """For each row from ``top`` down to the floor patch (in its columns), the share of it
    that is the patch's surface: the patch's median within ``model``'s Y tolerance and twice
    its chroma tolerance (a noisy camera's surface is still one), as the start-up
    calibration judges a patch even. Empty when there are no such rows."""
    h, w = image.shape[:2]
    patch = floor_patch(image)
    first, bottom = max(0, math.floor(top)), h - patch.shape[0]
    if patch.size == 0 or first >= bottom:
        return np.zeros(0)
    y, nu, nv = (a.ravel() for a in nuv(patch))
    my, mnu, mnv = float(np.median(y)), float(np.median(nu)), float(np.median(nv))
    ay, anu, anv = nuv(image[first:bottom, w * 3 // 10: w - w * 3 // 10])
    same = ((np.abs(ay - my) <= model.y_tol) & (np.abs(anu - mnu) <= 2 * model.chroma_tol)
            & (np.abs(anv - mnv) <= 2 * model.chroma_tol))
    shares: npt.NDArray[np.float64] = same.mean(axis=1)
    return shares


def rises_above_camera(image: npt.NDArray[np.uint8], horizon_row: float,
                       model: FloorModel) -> bool:
    """Whether the surface filling the floor patch also fills (more than half of) every row
    above it up to ``ABOVE_PX`` rows above the horizon: a wall standing close, not the
    floor, which ends below the horizon."""
    w = image.shape[1]
    shares = _surface_rows(image, horizon_row - ABOVE_PX * w / 160.0, model)
    return bool(shares.size and np.all(shares > RISES))


def reaches(image: npt.NDArray[np.uint8], row: float, model: FloorModel) -> bool:
    """Whether the surface filling the floor patch goes on (more than half of every row) up
    to image row ``row``: the floor that far ahead. A patch that is half a wall's skirting
    and half floor is even to the tolerances, but the rows above it are the wall."""
    return bool(np.all(_surface_rows(image, math.ceil(row), model) > RISES))


def _within(y: npt.NDArray[np.float64], nu: npt.NDArray[np.float64],
            nv: npt.NDArray[np.float64], model: FloorModel) -> float:
    """The share of pixels ``model`` calls floor."""
    inside = ((np.abs(y - model.y) <= model.y_tol) & (np.abs(nu - model.nu) <= model.chroma_tol)
              & (np.abs(nv - model.nv) <= model.chroma_tol))
    return float(inside.mean()) if inside.size else 0.0


def floor_fits(image: npt.NDArray[np.uint8], model: FloorModel) -> bool:
    """Whether ``model`` calls the floor just ahead floor."""
    y, nu, nv = (a.ravel() for a in nuv(floor_patch(image)))
    return _within(y, nu, nv, model) >= FIT


def learn_floor(image: npt.NDArray[np.uint8], current: FloorModel) -> FloorModel | None:
    """A floor model learnt from ``image`` if ``current`` does not fit the floor in front
    and that floor is one even surface; None otherwise (keep ``current``, or look again)."""
    y, nu, nv = (a.ravel() for a in nuv(floor_patch(image)))
    if y.size == 0 or _within(y, nu, nv, current) >= FIT:
        return None
    my, mnu, mnv = float(np.median(y)), float(np.median(nu)), float(np.median(nv))
    learned = replace(current, y=round(my, 1), nu=round(mnu, 1), nv=round(mnv, 1))
    return learned if _within(y, nu, nv, learned) >= EVEN else None
