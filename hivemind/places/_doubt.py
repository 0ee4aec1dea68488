"""Doubt: a landmark commit the map and odometry make implausible is not believed.

Theory of operation
===================

The Markov localizer (``_localize``) normalises its belief, so its commit is "the most
probable landmark" even when every landmark fits badly: a robot that stopped short of a
corner (its centring cut short by a side opening the sonars saw too early, or by a wall it
took to be ahead) commits to the corner 2 m before it with probability near 1, because
no other landmark fits better. The evidence against the commit is still in the
localizer's terms, *unnormalised*:

* motion: the residual ``d = k - m_ij`` for the plausible start i that fits best, the
  vector between where the robot's dead reckoning puts it and where the committed landmark
  j is, split along the arrival's heading and across it, each against the odometry's own
  error growth. The robot centres on a landmark's dead-reckoned centre, so a true commit's
  residual is how far off the centre a commit still is at the landmark (``base_m``, a
  metre, the perception judge's tolerance) plus what dead reckoning got wrong since the
  last trusted landmark:

  - along: the encoders' over-count, a fraction of every metre the wheels rolled
    (``per_metre`` of the odometer's path since that landmark, not of the straight
    displacement: a robot that backed off, stepped aside or drove on past a doubt
    rolled more than |k|; the seed's carpet over-counts 2 %);
  - across: the same, plus the heading filter's own uncertainty swept over the distance
    (``heading_z`` standard deviations of the filter's heading, times |k|): the lateral
    error of a straight line driven on a heading known to within sigma.

  A commit outside that ellipse is doubted. The allowance grows with what the odometry
  itself says of its error, not with a figure fitted to a bench;
* walls: how many of the three detectors disagree with the walls the map gives j seen
  from the arrival's heading; each ``per_mismatch`` of the motion's allowance, so walls
  that disagree doubt a commit whose motion is only a little off, and walls alone never do
  (the detectors are noisy at a corridor's mouth).

The score is ``(along / limit_along)^2 + (across / limit_across)^2 + per_mismatch *
mismatches`` with ``limit_along = base_m + per_metre * path`` and ``limit_across =
limit_along + heading_z * sigma_heading * |k|``; a commit scoring over 1 is doubted. A
caller that does not know its odometry (the global localizer's hypotheses) gives none:
the path is then |k| and the heading exact. A doubted commit does not move the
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
    heading_z: float = 2.0  # the heading filter's sigmas a true commit may be off across
    per_mismatch: float = 0.25  # a wall detector at odds with the map, in the score
    plausible: float = 1e-3  # a start counts when its belief is above this
    enabled: bool = True


@dataclass(frozen=True)
class Doubt:
    """Why a commit is doubted (or the figures of one that is not)."""

    residual_m: float  # m between dead reckoning and the committed landmark
    limit_m: float  # the residual along the heading a true commit may have, driven this far
    driven_m: float  # |k|: metres (straight) from the last trusted landmark
    expected_m: float  # the map's distance from the likeliest start to the landmark
    mismatches: int  # wall detectors at odds with the map there
    score: float  # over 1: implausible
    enabled: bool = True
    along_m: float = 0.0  # the residual along the arrival's heading (+: past the landmark)
    across_m: float = 0.0  # ... and across it
    path_m: float = 0.0  # the odometer's path since the last trusted landmark
    limit_across_m: float = 0.0  # the residual across a true commit may have

    @property
    def doubted(self) -> bool:
        return self.enabled and self.score > 1.0


@dataclass(frozen=True)
class OdometryError:
    """What dead reckoning says of its own error at an arrival."""

    path_m: float  # metres the wheels rolled since the last trusted landmark
    heading_sigma: float  # rad, the heading filter's standard deviation


def mismatches(tmap: TopoMap, landmark: int, heading: float, seen: Walls) -> int:
    """Wall detectors whose reading disagrees with the map's walls at ``landmark``."""
    expected = tmap.expected_walls(landmark, heading).as_tuple()
    return sum(f != r for f, r in zip(seen.as_tuple(), expected, strict=True))


def assess(tmap: TopoMap, belief: FloatArray, k: FloatArray, heading: float, seen: Walls,
           landmark: int, config: DoubtConfig, odometry: OdometryError | None = None) -> Doubt:
    """The doubt figures of a commit to ``landmark`` at displacement ``k`` (from the last
    trusted landmark, map frame) on ``heading`` (deg), given the belief before it and what
    the odometry says of its error (None: a path of |k|, an exact heading)."""
    starts = np.nonzero(belief > config.plausible)[0]
    if len(starts) == 0:
        starts = np.array([int(np.argmax(belief))])
    m = tmap.xy[landmark][None, :] - tmap.xy[starts]  # (starts, 2): m_ij for j = landmark
    d = k[None, :] - m
    h = np.radians(heading)
    along, across = d @ np.array([np.cos(h), np.sin(h)]), d @ np.array([-np.sin(h), np.cos(h)])
    driven = float(np.hypot(k[0], k[1]))
    path = max(driven, odometry.path_m) if odometry is not None else driven
    sigma = odometry.heading_sigma if odometry is not None else 0.0
    limit = config.base_m + config.per_metre * path
    limit_across = limit + config.heading_z * sigma * driven
    wrong = mismatches(tmap, landmark, heading, seen)
    motion = (along / limit) ** 2 + (across / limit_across) ** 2
    best = int(np.argmin(motion))
    score = float(motion[best]) + config.per_mismatch * wrong
    return Doubt(round(float(np.hypot(*d[best])), 3), round(limit, 3), round(driven, 3),
                 round(float(np.hypot(*m[best])), 3), wrong, round(score, 3), config.enabled,
                 round(float(along[best]), 3), round(float(across[best]), 3), round(path, 3),
                 round(limit_across, 3))
