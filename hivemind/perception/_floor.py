"""Learning the floor at start-up: the seed's adaptive spirit, for a floor nobody calibrated.

The depth map trusts one colour, the floor's. A robot switched on in a building whose floor is
not the one its configuration describes would take the whole floor for obstacles and crawl.
So at start-up it looks at the patch of floor right in front of it (the bottom rows, the
middle columns: a robot is switched on standing in a corridor) and, when its model does not
fit that patch but the patch is one even surface, takes the patch's median Y, NU, NV as the
floor. A model that fits already is kept: a calibrated configuration stays a refinement.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from ._colours import FloorModel
from ._nuv import nuv

FIT = 0.6  # the model fits when this share of the patch is floor to it
EVEN = 0.8  # the patch is one surface when this share lies within the tolerances of its median


def floor_patch(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The pixels of the floor just ahead: the bottom fifth, the middle two fifths."""
    h, w = image.shape[:2]
    return image[h - max(1, h // 5):, w * 3 // 10: w - w * 3 // 10]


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
