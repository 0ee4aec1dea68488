"""Colour calibration at start-up: each robot measures its own camera's colour response.

Theory of operation
===================

The seed's robots each had their own "initial color values": two cameras of one
make see one ball in different colours (per-channel gains, white balance), so a
colour table made on one robot misleads another. Here a robot calibrates from
what its own camera sees, never from a file about its camera: it knows one
colour of the building, the floor's (``FloorModel``, its configuration), and it
is switched on standing on that floor. On a few start-up frames with nothing
right ahead (the caller checks the sonar), it takes the median R, G, B of the
floor just ahead (``_floor.floor_patch``) when that patch is one even surface,
and the median of those over the frames (a passer-by's foot, a frame's noise
do not move it).

A camera's colour response is modelled as a gain per channel (von Kries). On
gamma-encoded video a gain ``g`` on the light is ``g ** (1 / gamma)`` on the
levels: still one factor per channel, whatever the gamma, so the ratio of the
seen floor's levels to the configured floor's (its Y, NU, NV turned back into
R, G, B) *is* the response, up to a common factor that exposure, vignetting and
the light set and that NU, NV do not see. Dividing every frame by it gives what
a camera of the configured response would have seen: the lookup tables the
trackers and the floor labelling use are rebuilt on the divided bins
(``NuvTables(gains)``), so the colour models and the floor model keep their
configured values and every frame costs what it did.

Three outcomes: the floor matches (the gains within ``MATCH`` of 1: nothing
changes); a camera's response (within ``PLAUSIBLE``: corrected); or a floor
that is not the configured one at all (beyond it: no camera's white balance
is that far off, so the colours stay and the floor is learnt instead,
``_floor.learn_floor``). What a floor of low chroma cannot show is a hue error
of the chroma decoder; the tracker's per-cycle adaptation (``_tracker``)
absorbs what remains within a model's bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ._colours import FloorModel
from ._floor import floor_patch
from ._nuv import NuvTables, nuv

MATCH = 0.02  # ln gain: a camera within 2 % of its configuration is left as it is
PLAUSIBLE = 0.25  # ln gain on the levels (0.55 on the light): beyond it, another floor
EVEN = 0.8  # a patch is one surface when this share is within the floor's tolerances
FRAMES = 5  # floor samples the calibration is made from

U8Array = npt.NDArray[np.uint8]
Vector = npt.NDArray[np.float64]


def rgb_of(y: float, nu: float, nv: float) -> Vector:
    """The R, G, B (0..255 levels) of a colour given as Y, NU, NV (``_nuv``'s inverse)."""
    u, v = nu * y / 100.0, nv * y / 100.0
    r, b = y + v / 0.877, y + u / 0.492
    g = (y - 0.299 * r - 0.114 * b) / 0.587
    return np.array([r, g, b], dtype=np.float64)


@dataclass(frozen=True)
class Calibration:
    """What the start-up frames showed: the floor's median R, G, B seen and configured, and
    the camera's per-channel gains (on the levels; 1, 1, 1 where nothing is corrected)."""

    outcome: str  # "matches", "corrected" or "other floor"
    seen: tuple[float, float, float]
    expected: tuple[float, float, float]
    gains: tuple[float, float, float]
    frames: int

    @property
    def corrected(self) -> bool:
        return self.outcome == "corrected"

    def tables(self) -> NuvTables:
        return NuvTables(self.gains)

    def describe(self) -> str:
        """One line for a person: what was measured and what was done about it."""
        seen = "/".join(f"{v:.0f}" for v in self.seen)
        expected = "/".join(f"{v:.0f}" for v in self.expected)
        gains = ", ".join(f"{v:.3f}" for v in self.gains)
        what = {"matches": "the camera matches its configuration: no correction",
                "corrected": f"correcting the camera's colour response by gains R, G, B "
                             f"{gains} (trackers and floor)",
                "other floor": "too far off for a camera's response: another floor, "
                               "colours left as configured"}[self.outcome]
        return (f"colour calibration: floor seen R/G/B {seen}, configured {expected} "
                f"(median of {self.frames} frames); {what}")


@dataclass
class ColourCalibrator:
    """Collects the floor in front over start-up frames; ``result`` once it has enough."""

    floor: FloorModel
    frames: int = FRAMES
    samples: list[Vector] = field(default_factory=list)

    @property
    def ready(self) -> bool:
        return len(self.samples) >= self.frames

    def look(self, image: U8Array) -> bool:
        """Take the floor patch of ``image`` if it is one even surface (True when taken)."""
        patch = floor_patch(image).reshape(-1, 3).astype(np.float64)
        if patch.size == 0:
            return False
        y, nu, nv = nuv(patch)
        my, mnu, mnv = np.median(y), np.median(nu), np.median(nv)
        f = self.floor
        # Twice the floor's chroma tolerance: a noisy camera's floor is still one surface.
        even = ((np.abs(y - my) <= f.y_tol) & (np.abs(nu - mnu) <= 2 * f.chroma_tol)
                & (np.abs(nv - mnv) <= 2 * f.chroma_tol))
        if float(even.mean()) < EVEN:
            return False
        self.samples.append(np.median(patch[even], axis=0))
        return True

    def result(self) -> Calibration | None:
        """The calibration from the samples so far (None without any)."""
        if not self.samples:
            return None
        seen = np.median(np.vstack(self.samples), axis=0)
        expected = rgb_of(self.floor.y, self.floor.nu, self.floor.nv)
        if np.any(seen <= 1.0) or np.any(expected <= 1.0):
            return None  # a black channel: no ratio to take
        raw = seen / expected
        chroma = raw / float(np.exp(np.mean(np.log(raw))))  # the common factor is the light's
        worst = float(np.max(np.abs(np.log(chroma))))
        outcome = ("matches" if worst < MATCH else
                   "corrected" if worst <= PLAUSIBLE else "other floor")
        # The gains keep the frame's brightness: the corrected floor has the luma seen.
        luma = np.array([0.299, 0.587, 0.114])
        gains = chroma * float(luma @ (seen / chroma)) / float(luma @ seen)
        used = gains if outcome == "corrected" else np.ones(3)
        return Calibration(outcome, _three(seen), _three(expected), _three(used),
                           len(self.samples))


def _three(v: Vector) -> tuple[float, float, float]:
    return (round(float(v[0]), 4), round(float(v[1]), 4), round(float(v[2]), 4))


def correct(image: U8Array, gains: tuple[float, float, float]) -> U8Array:
    """``image`` divided by the camera's gains (what a configured camera would have seen)."""
    if all(math.isclose(g, 1.0) for g in gains):
        return image
    out = image.astype(np.float32) / np.asarray(gains, dtype=np.float32)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)
