"""Markov localization over the landmarks of the topological map (seed 7.3.2).

Theory of operation
===================

The belief b is a probability per landmark. It is updated each time the robot
arrives at a landmark::

    b(s_t) = eta (b(s_t-1) M') V

M' is the transition matrix: from each landmark i to each landmark j, how well
the robot's measured motion since the last arrival, k, agrees with the
displacement m_ij from i to j. V is the evidence vector: per landmark j, the
probability of what the three wall detectors report there given the walls
the map says j has, seen from the direction the robot arrived in. eta
normalises. The robot then commits to the most probable landmark, unless the commit is
doubted (``_doubt``: the unnormalised evidence, the motion's residual and the walls, says
no landmark fits; the belief then stays as it was).

Two points where the seed's text, read literally, cannot be meant:

* It prints ``m' = exp(-((k - m) / sigma^2))`` and calls sigma "the standard
  deviation of the assumed Gaussian error". Without a square on (k - m) the
  weight grows without bound with m, so the farthest landmark would always
  win; the Gaussian it describes is ``exp(-(k - m)^2 / sigma^2)``, used here.
  (sigma as printed, without the 1/2: sigma here is sqrt(2) standard deviations.)
* Its table for the evidence weights reads "if f and not r then 1 - y" and
  "if not f and not r then y", with y the false-positive probability (seeing a
  wall where none exists). That makes a correct "no wall" the unlikely case.
  The likelihood it defines in words is p(wall seen | no wall) = y and
  p(no wall seen | no wall) = 1 - y, used here; the other two cases (1 - x
  and x, x the false-negative probability) are as printed.

M holds *vector* distances between landmarks ("a matrix of vector
distances"): m_ij = p_j - p_i in the map's frame, and k is the robot's
displacement vector, dead-reckoned from the odometer along the heading the
robot keeps (its heading filter). |k - m| is then the distance between where
the robot is and where it would be had it started at i and arrived at j; a
corridor of the right length but in the wrong direction does not match.

Arrival at a place that is no landmark (a false positive of ``landmark?``,
the seed robots' failure) is caught by the same displacements: the detectors
fire up to a couple of metres before a landmark's centre (a diagonal corridor
opens the wall early), so an arrival is plausible only if, for some start i
the belief allows, some landmark j lies ahead of the robot on its heading
(within ``ahead_window`` metres along it, ``cross_track`` across); otherwise
it is refused and the belief is left alone. ``ahead`` names that landmark: the
place the robot then drives on to before it localizes.

The belief update uses filterpy's discrete Bayes ``update`` (element-wise
product and normalisation); the transition is the matrix product above.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from filterpy.discrete_bayes import normalize, update

from ._doubt import Doubt, DoubtConfig, OdometryError, assess
from ._map import TopoMap, Walls

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LocalizerConfig:
    sigma: float = 0.6  # m, the transition's width (exp(-|k - m|^2 / sigma^2))
    sigma_per_metre: float = 0.05  # growth of sigma with the distance travelled
    false_negative: float = 0.15  # x: not seeing a wall that is there
    false_positive: float = 0.15  # y: seeing a wall that is not there
    ahead_window: tuple[float, float] = (-0.8, 2.6)  # m along the heading: where the landmark
    cross_track: float = 0.9  # may be, relative to the robot, for an arrival to be plausible
    plausible: float = 1e-3  # a start landmark counts when its belief is above this
    doubt: DoubtConfig = field(default_factory=DoubtConfig)  # implausible commits (_doubt)


@dataclass(frozen=True)
class Localization:
    landmark: int  # committed: the most probable landmark
    probability: float
    belief: FloatArray
    evidence: FloatArray
    transition_prior: FloatArray  # b M', normalised
    doubt: Doubt | None = None  # the commit's doubt figures
    doubted: bool = False  # not believed: the belief is as it was before the arrival


class MarkovLocalizer:
    def __init__(self, tmap: TopoMap, config: LocalizerConfig | None = None) -> None:
        self.map = tmap
        self.config = config or LocalizerConfig()
        n = len(tmap)
        self.belief: FloatArray = np.full(n, 1.0 / n)
        # m_ij = p_j - p_i, shape (n, n, 2)
        self._m = tmap.xy[None, :, :] - tmap.xy[:, None, :]

    def start_at(self, landmark: int) -> None:
        """The robot is told where it starts (the seed's robots started at a known landmark)."""
        self.belief = np.zeros(len(self.map))
        self.belief[landmark] = 1.0

    def sigma(self, k: FloatArray) -> float:
        c = self.config
        return c.sigma + c.sigma_per_metre * float(np.hypot(k[0], k[1]))

    def transition(self, k: FloatArray) -> FloatArray:
        """M': exp(-|k - m_ij|^2 / sigma^2) for the measured displacement k."""
        d2 = ((k[None, None, :] - self._m) ** 2).sum(axis=2)
        out: FloatArray = np.exp(-d2 / self.sigma(k) ** 2)
        return out

    def evidence(self, seen: Walls, heading: float) -> FloatArray:
        """V: per landmark, the probability of ``seen`` given the map's walls there."""
        x, y = self.config.false_negative, self.config.false_positive
        v = np.ones(len(self.map))
        for j in range(len(self.map)):
            expected = self.map.expected_walls(j, heading).as_tuple()
            for f, r in zip(seen.as_tuple(), expected, strict=True):
                if r:
                    v[j] *= (1 - x) if f else x
                else:
                    v[j] *= y if f else (1 - y)
        return v

    def ahead(self, k: FloatArray, heading_deg: float) -> int | None:
        """The nearest landmark ahead of the robot that an arrival now could be, or None.

        Candidates j are those some plausible start i puts within the ahead window (along
        ``heading_deg``, relative to where the robot is) and ``cross_track`` of its line.
        """
        c = self.config
        h = np.radians(heading_deg)
        u = np.array([np.cos(h), np.sin(h)])
        starts = np.nonzero(self.belief > c.plausible)[0]
        rel = self._m[starts] - k[None, None, :]  # (starts, n, 2): landmark j relative to robot
        along = rel @ u
        across = np.abs(rel[..., 0] * u[1] - rel[..., 1] * u[0])
        ok = (along >= c.ahead_window[0]) & (along <= c.ahead_window[1]) & (across <= c.cross_track)
        if not ok.any():
            return None
        along = np.where(ok, along, np.inf)
        i, j = np.unravel_index(int(np.argmin(np.abs(along))), along.shape)
        return int(j)

    def plausible(self, k: FloatArray, heading_deg: float) -> bool:
        return self.ahead(k, heading_deg) is not None

    def predict(self, k: FloatArray) -> FloatArray:
        """b M', normalised: where the motion alone says the robot is."""
        prior = self.belief @ self.transition(k)
        total = prior.sum()
        if total <= 0 or not np.isfinite(total):
            return np.full(len(self.map), 1.0 / len(self.map))
        return np.asarray(normalize(prior), dtype=np.float64)

    def arrive(self, k: FloatArray, heading: float, seen: Walls, may_doubt: bool = True,
               odometry: OdometryError | None = None) -> Localization:
        """Update the belief on arrival and commit to the most probable landmark, unless
        the map and the motion make that commit implausible (``_doubt``): then the belief
        stays as it was and the Localization says so (``doubted``; ``may_doubt=False``:
        the commit is believed whatever its figures; ``odometry``: what dead reckoning
        says of its error, which sets the doubt's allowance)."""
        prior = self.predict(k)
        v = self.evidence(seen, heading)
        if (prior * v).sum() <= 0:
            posterior = prior
        else:
            posterior = np.asarray(update(v, prior), dtype=np.float64)
        best = int(np.argmax(posterior))
        doubt = assess(self.map, self.belief, k, heading, seen, best, self.config.doubt,
                       odometry)
        doubted = may_doubt and doubt.doubted
        if not doubted:
            self.belief = posterior
        return Localization(best, float(posterior[best]), posterior, v, prior, doubt, doubted)
