"""Doubt: a landmark commit the map and odometry make implausible is not believed.

Theory of operation
===================

The Markov localizer (``_localize``) normalises its belief, so its commit is "the most
probable landmark" even when every landmark fits badly: a robot that stopped short of a
corner (its centring cut short by a side opening the sonars saw too early, or by a wall it
took to be ahead) commits to the corner 2 m before it with probability near 1, because
no other landmark fits better. The evidence against the commit is still in the
localizer's terms, *unnormalised*:

* motion: the residual ``r = min_i |k - m_ij|`` over the plausible starts i, the metres
  between where the robot's dead reckoning puts it and where the committed landmark j is.
  The robot centres on a landmark's dead-reckoned centre, so a true commit's residual is
  the odometer's error (a few per cent of the distance driven, ``per_metre``; the seed's
  carpet over-counts 2 %) plus how far off the centre a commit still is at the landmark
  (``base_m``, a metre, the perception judge's tolerance); a commit outside that is
  doubted;
* walls: how many of the three detectors disagree with the walls the map gives j seen
  from the arrival's heading; each ``per_mismatch`` of the motion's allowance, so walls
  that disagree doubt a commit whose motion is only a little off, and walls alone never do
  (the detectors are noisy at a corridor's mouth).

The score is ``(r / limit)^2 + per_mismatch * mismatches`` with ``limit = base_m +
per_metre * |k|``; a commit scoring over 1 is doubted. A doubted commit does not move the
robot's place: the belief and the dead reckoning stay as they were (the pilot drives on,
and its next arrival is judged from the last trusted landmark). ``enabled=False`` switches
the mechanism off (every commit believed: the tests' baseline).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._map import TopoMap, Walls

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class DoubtConfig:
    base_m: float = 1.0  # a true commit is within a metre of the centre (the judge's too) ...
    per_metre: float = 0.04  # ... plus the odometer's error per metre driven
    per_mismatch: float = 0.25  # a wall detector at odds with the map, in the score
    plausible: float = 1e-3  # a start counts when its belief is above this
    enabled: bool = True


@dataclass(frozen=True)
class Doubt:
    """Why a commit is doubted (or the figures of one that is not)."""

    residual_m: float  # m between dead reckoning and the committed landmark
    limit_m: float  # the residual a true commit may have, driven this far
    driven_m: float  # |k|: metres (straight) from the last trusted landmark
    expected_m: float  # the map's distance from the likeliest start to the landmark
    mismatches: int  # wall detectors at odds with the map there
    score: float  # over 1: implausible
    enabled: bool = True

    @property
    def doubted(self) -> bool:
        return self.enabled and self.score > 1.0


def mismatches(tmap: TopoMap, landmark: int, heading: float, seen: Walls) -> int:
    """Wall detectors whose reading disagrees with the map's walls at ``landmark``."""
    expected = tmap.expected_walls(landmark, heading).as_tuple()
    return sum(f != r for f, r in zip(seen.as_tuple(), expected, strict=True))


def assess(tmap: TopoMap, belief: FloatArray, k: FloatArray, heading: float, seen: Walls,
           landmark: int, config: DoubtConfig) -> Doubt:
    """The doubt figures of a commit to ``landmark`` at displacement ``k`` (from the last
    trusted landmark, map frame) on ``heading`` (deg), given the belief before it."""
    starts = np.nonzero(belief > config.plausible)[0]
    if len(starts) == 0:
        starts = np.array([int(np.argmax(belief))])
    m = tmap.xy[landmark][None, :] - tmap.xy[starts]  # (starts, 2): m_ij for j = landmark
    gaps = np.hypot(*(k[None, :] - m).T)
    best = int(np.argmin(gaps))
    driven = float(np.hypot(k[0], k[1]))
    limit = config.base_m + config.per_metre * driven
    wrong = mismatches(tmap, landmark, heading, seen)
    residual = float(gaps[best])
    score = (residual / limit) ** 2 + config.per_mismatch * wrong
    return Doubt(round(residual, 3), round(limit, 3), round(driven, 3),
                 round(float(np.hypot(*m[best])), 3), wrong, round(score, 3), config.enabled)
