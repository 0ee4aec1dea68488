"""Global localization: where a robot told little is, from what it meets on its way.

Theory of operation
===================

A rebooted robot may be told only the landmark nearest it (no heading, no offset) or
nothing at all. It then holds a joint belief over two unknowns:

* ``d``, the offset between its *working frame* (the one its dead reckoning started in,
  with the corridor it stood in along heading 0) and the map's: one of the eight
  multiples of 45 degrees in which the map's corridors leave their landmarks;
* for each ``d``, a probability per landmark: where it last arrived.

Each arrival, measured in the working frame (displacement ``k`` since the last one, the
heading ``h`` it arrived on, the walls ``seen``), updates every offset's belief as the
Markov localizer does (``_localize``): ``b_d = (b_d M'(R_d k)) V(seen, h + d)``, and the
joint belief is normalised over every (d, j), so an offset whose motion and walls fit
the map badly loses its mass to one that fits.

The first arrival has no transition: the robot started at a point it does not know. Its
prior is the *start prior*: a landmark j is possible on offset d when a corridor reaches j
on heading ``h + d`` (the robot drove down one to get there). Told nothing, that prior is
uniform over those (d, j) (the map's *global* prior); told landmark L, it is L (reached
down one of its corridors) and L's neighbours (reached from L), with ``stray`` of the
mass spread as the global prior in case the nearest landmark was through a wall. The told
landmark is the nearest to where the robot woke, so the first leg's length sorts the two
(``nearest_told``): arriving at L it drove at most half of L's corridor, arriving at a
neighbour at least half of theirs (less the detectors' early-firing range).
``global_prior=False`` switches the mechanism off: the robot then believes the landmark it
was told (or the map's first) and heading 0, as a robot not told them used to (the tests'
baseline).

The robot commits (``converged``) once the joint maximum reaches ``commit_p`` after at
least ``min_arrivals`` arrivals, or takes the likeliest after ``give_up`` arrivals. It does
not commit on an arrival the likeliest hypothesis itself makes implausible (``_doubt``: its
motion from where that hypothesis last put the robot far from the landmark, the walls at
odds): normalised, a hypothesis that fits badly can still hold all the mass.

An early stop is taken back (``early_stops``). At ``seed`` the side sonars see a landmark's
opening up to a couple of metres early, and a lost robot, with no landmark to centre on,
stops there and anchors its dead reckoning at a place that is no landmark; driving on, it
arrives at the landmark itself within the localizer's ``ahead_window`` (the detectors'
early-firing range, 2.6 m) on the same heading. Judged alone, both arrivals misfit the map
by the early stop's 2-2.6 m and are doubted (office-17-s770023100, told office4: arrivals
2 and 3, 5 and 6); a stop that is doubted and driven straight on from is the same (there
it stopped 2.7 m short, half an office corridor). So an arrival that follows the last on
the same heading, within that range or after a doubted last, replaces it: the belief goes
back to what it was before the last arrival and takes the two displacements as one (the
last arrival's walls are dropped). A real landmark passed that way loses only its own
evidence: the motion to the next one still fits the map.

Within that range either stop can be the landmark: a false stop also comes *after* one,
when a passerby or a misread opening halts the robot driving on out of it. Neither stop's
walls settle which (a person ahead reads as a wall; a stop short of an opening sees it), and
on a first arrival neither does the motion (the start prior says nothing of it). So both
readings are kept (``fittest_stop``), a *fork*: the earlier stop the landmark, the later
dropped (its leg runs on into the next arrival: its displacement is added to the next's), or
the later the landmark, the earlier taken back. The next arrival settles it: the reading
under which the whole run fits the map better (each reading's fit, the probability the map
gives its landmark's arrival, times the next arrival's under it) is kept; or at once, when
one reading's share of the two fits reaches ``commit_p``. The robot does not commit while a
fork stands. Unforked, the later always replaced the earlier:
U-9-s1020030604's lost robot, arrived rightly at u1 (told u1, walls ``-ww``), stopped 1.9 m
on, read ``w--`` there, took the two for u1 reached down a diagonal corridor, and was
doubted from then on and localized 6 m wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from ._doubt import Doubt, assess
from ._localize import LocalizerConfig, MarkovLocalizer
from ._map import TopoMap, Walls, angle_diff

FloatArray = npt.NDArray[np.float64]

OFFSETS = tuple(45.0 * i for i in range(8))  # deg: working frame -> map frame


@dataclass(frozen=True)
class RelocalizeConfig:
    commit_p: float = 0.95  # the joint maximum a commit needs
    min_arrivals: int = 2  # arrivals before a commit, told nothing (told a landmark: 1)
    give_up: int = 12  # arrivals after which the likeliest is taken whatever its p
    stray: float = 0.1  # told a landmark: the prior's mass elsewhere (through a wall)
    sigma: float = 1.2  # m, the transition's width: a lost robot centres by its sonar alone
    global_prior: bool = True  # False: the mechanism off (the map's first landmark, 0 deg)
    nearest_told: bool = True  # False: the first leg's length says nothing (the baseline)
    early_stops: bool = True  # False: a stop the detectors made early stands (the baseline)
    fittest_stop: bool = True  # False: of two stops in range the later is the landmark


@dataclass(frozen=True)
class Hypothesis:
    offset: float  # deg, working frame -> map frame
    landmark: int
    probability: float


@dataclass(frozen=True)
class TakenStop:
    """An arrival as the belief took it, kept so that it can be taken back."""

    before: FloatArray | None  # the belief before it (None: it was the first)
    k: FloatArray  # its displacement (working frame)
    heading: float  # deg, working frame
    fit: float  # the probability the map gave it (its motion and walls)


@dataclass(frozen=True)
class Reading:
    """The belief under one reading of two close stops, and how well that reading fits."""

    belief: FloatArray
    last: TakenStop | None
    arrivals: int
    doubt: Doubt | None
    run_on: FloatArray  # a dropped stop's displacement: its leg runs on into the next
    fit: float
    late: bool  # the later stop dropped (else the earlier taken back)


def rotate(k: FloatArray, deg: float) -> FloatArray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([c * k[0] - s * k[1], s * k[0] + c * k[1]], dtype=np.float64)


class GlobalLocalizer:
    """The joint belief over (working-frame offset, landmark) of a robot that is lost."""

    def __init__(self, tmap: TopoMap, told: int | None = None,
                 config: RelocalizeConfig | None = None,
                 localizer: LocalizerConfig | None = None) -> None:
        self.map = tmap
        self.told = told
        self.config = config or RelocalizeConfig()
        base = localizer or LocalizerConfig()  # its transition (wider) and evidence
        # Its transition is wider (a lost robot centres by its sonar alone), and so is the
        # residual its doubt allows.
        doubt = replace(base.doubt, base_m=base.doubt.base_m * self.config.sigma / base.sigma)
        self._markov = MarkovLocalizer(tmap, replace(base, sigma=self.config.sigma, doubt=doubt))
        self.belief: FloatArray = np.zeros((len(OFFSETS), len(tmap)))
        self.arrivals = 0
        self.doubt: Doubt | None = None  # the last arrival's, under its likeliest hypothesis
        # The last arrival, so that an early stop can be taken back.
        self._last: TakenStop | None = None
        self.early = 0  # stops taken back (early_stops)
        self.late = 0  # stops dropped after a landmark that fits better (fittest_stop)
        self._run_on = np.zeros(2)  # a dropped stop's displacement: its leg runs on
        self.fork: tuple[Reading, Reading] | None = None  # two close stops' readings

    # -- the start prior -----------------------------------------------------------------------
    def reached(self, j: int, heading: float) -> bool:
        """Whether a corridor arrives at landmark j on ``heading`` (deg, map frame)."""
        return any(abs(angle_diff(self.map.heading(i, j), heading)) < 22.5
                   for i in self.map.neighbours(j))

    def start_prior(self, heading: float, length: float = 0.0) -> FloatArray:
        """(offsets, landmarks): where a first arrival on working ``heading``, ``length``
        metres from where the robot woke, can be."""
        n = len(self.map)
        reach = np.array([[self.reached(j, heading + d) for j in range(n)] for d in OFFSETS],
                         dtype=np.float64)
        if not self.config.global_prior:
            fixed = np.zeros_like(reach)
            fixed[0, self.told or 0] = 1.0
            return fixed
        if reach.sum() == 0:
            reach[:] = 1.0
        reach /= reach.sum()
        if self.told is None:
            return reach
        near = np.zeros_like(reach)
        for a, d in enumerate(OFFSETS):
            h = heading + d
            near[a, self.told] = float(any(
                abs(angle_diff(self.map.heading(i, self.told), h)) < 22.5
                and self._nearer_told(i, length, at_told=True)
                for i in self.map.neighbours(self.told)))
            for j in self.map.neighbours(self.told):
                near[a, j] = float(abs(angle_diff(self.map.heading(self.told, j), h)) < 22.5
                                   and self._nearer_told(j, length, at_told=False))
        if near.sum() == 0:
            return reach
        out: FloatArray = (1 - self.config.stray) * near / near.sum() + self.config.stray * reach
        return out

    def _nearer_told(self, other: int, length: float, at_told: bool) -> bool:
        """Whether a first leg of ``length`` m down the corridor between the told landmark
        and ``other`` fits the told landmark being the nearest where the robot woke: to
        the told one it is at most half the corridor (and the transition's width), to
        ``other`` at least half less the detectors' early-firing range (a stop short of it,
        taken back when the landmark follows). Unheeded, a robot told u1 that drove the
        2.6 m to it believed the neighbour 13 m on, the same walls seen (U-9-s1020030604:
        localized 6 m wrong)."""
        if not self.config.nearest_told:
            return True
        half = self.map.distance(self.told or 0, other) / 2
        if at_told:
            return length <= half + self.config.sigma
        return length >= half - self._markov.config.ahead_window[1]

    # -- arrivals ------------------------------------------------------------------------------
    def _early_stop(self, k: FloatArray, heading: float) -> str | None:
        """Whether the last arrival may have been a stop short of this one's landmark: the
        robot drove straight on through it (the same heading), and it was either within the
        detectors' early-firing range of this one (``"near"``: either may be the landmark),
        or doubted (``"doubted"``: a stop its likeliest hypothesis's motion misfits;
        office-17-s770023100 stopped half a corridor short, 2.7 m, at seed)."""
        if not self.config.early_stops or self._last is None:
            return None
        if abs(angle_diff(heading, self._last.heading)) >= 22.5:
            return None
        if float(np.hypot(k[0], k[1])) <= self._markov.config.ahead_window[1]:
            return "near"
        return "doubted" if self.doubt is not None and self.doubt.doubted else None

    def arrive(self, k: FloatArray, heading: float, seen: Walls) -> Hypothesis:
        """One arrival, measured in the working frame; returns the likeliest hypothesis."""
        if self.fork is not None:
            self._settle(k, heading, seen)
        k = k + self._run_on
        self._run_on = np.zeros(2)
        early = self._early_stop(k, heading)
        last = self._last
        if last is None or early is None:
            return self._update(k, heading, seen)
        if early == "near" and self.config.fittest_stop:
            return self._fork(k, heading, seen)
        self._take_back(last)
        return self._update(last.k + k, heading, seen)

    def _take_back(self, last: TakenStop) -> None:
        self.arrivals -= 1
        self.early += 1
        if last.before is not None:
            self.belief = last.before

    def _fork(self, k: FloatArray, heading: float, seen: Walls) -> Hypothesis:
        """Two stops in range: keep both readings, adopting the better fit for now."""
        assert self._last is not None
        earlier = self._reading(late=True, run_on=k.copy())
        self._take_back(self._last)
        self.early -= 1  # counted when the fork is settled
        self._update(self._last.k + k, heading, seen)
        later = self._reading(late=False, run_on=self._run_on)
        better = max(earlier, later, key=lambda r: r.fit)
        if better.fit >= self.config.commit_p * (earlier.fit + later.fit):
            self._keep(better)  # the odds alone settle it
        else:
            self.fork = (earlier, later)
            self._adopt(better)
        return self.best()

    def _reading(self, late: bool, run_on: FloatArray) -> Reading:
        """The belief as it stands, as one reading of a fork."""
        assert self._last is not None
        return Reading(self.belief, self._last, self.arrivals, self.doubt, run_on,
                       self._last.fit, late)

    def _adopt(self, r: Reading) -> None:
        self.belief, self._last, self.arrivals = r.belief, r.last, r.arrivals
        self.doubt, self._run_on = r.doubt, r.run_on

    def _settle(self, k: FloatArray, heading: float, seen: Walls) -> None:
        """The next arrival settles a fork: the reading under which it fits better."""
        assert self.fork is not None

        def score(r: Reading) -> float:
            return r.fit * self._posterior(r.belief, k + r.run_on, heading, seen)[1]

        kept = max(self.fork, key=score)
        self.fork = None
        self._keep(kept)

    def _keep(self, r: Reading) -> None:
        self._adopt(r)
        if r.late:
            self.late += 1
        else:
            self.early += 1

    def _posterior(self, before: FloatArray | None, k: FloatArray, heading: float,
                   seen: Walls) -> tuple[FloatArray, float]:
        """An arrival's unnormalised posterior after belief ``before`` (None: the first, from
        the start prior), and its fit: the probability the map gives its motion and walls."""
        prior = self.start_prior(heading, float(np.hypot(k[0], k[1]))) if before is None \
            else None
        post = np.zeros_like(self.belief)
        for a, d in enumerate(OFFSETS):
            if prior is not None:
                p = prior[a]
            else:
                assert before is not None
                p = before[a] @ self._markov.transition(rotate(k, d))
            post[a] = p * self._markov.evidence(seen, heading + d)
        return post, float(post.sum())

    def _update(self, k: FloatArray, heading: float, seen: Walls) -> Hypothesis:
        first = self.arrivals == 0
        previous = None if first else self.belief
        post, total = self._posterior(previous, k, heading, seen)
        self._last = TakenStop(previous, k.copy(), heading,
                               total if math.isfinite(total) else 0.0)
        if not (total > 0 and math.isfinite(total)):  # nothing fits: keep the motion alone
            if previous is None:
                post = self.start_prior(heading, float(np.hypot(k[0], k[1])))
            else:
                post = self.belief
            total = float(post.sum()) or 1.0
        before = self.belief
        self.belief = post / total
        self.arrivals += 1
        best = self.best()
        if not first:
            a = OFFSETS.index(best.offset)
            self.doubt = assess(self.map, before[a] / max(float(before[a].sum()), 1e-300),
                                rotate(k, best.offset), heading + best.offset, seen,
                                best.landmark, self._markov.config.doubt)
        return best

    def best(self) -> Hypothesis:
        a, j = np.unravel_index(int(np.argmax(self.belief)), self.belief.shape)
        return Hypothesis(OFFSETS[int(a)], int(j), float(self.belief[a, j]))

    @property
    def converged(self) -> bool:
        c = self.config
        if not c.global_prior:
            return self.arrivals >= 1
        need = 1 if self.told is not None else c.min_arrivals
        doubted = self.doubt is not None and self.doubt.doubted
        if self.fork is not None:  # two readings of the last stops stand
            return False
        return self.arrivals >= c.give_up or (
            self.arrivals >= need and self.best().probability >= c.commit_p and not doubted)
