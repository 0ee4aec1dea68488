"""Perception against the truth: what each robot's perception reported, judged by what was there.

Theory of operation
===================

A robot's software says what its perception concluded through its structured events
(``hivemind.events``): ``arrived`` when it commits to a landmark (``at``), ``sighting`` when a
colour tracker starts reporting a colour (its ``bearing``, a range estimate) and when it stops.
The testbed knows what was true. The ``PerceptionJudge`` holds the two together:

* **a landmark commit** is judged against the robot's true position at the commit's time: the
  landmark whose centre is nearest, if within ``tolerance`` (1 m, the perception bench's
  default), else none. The commit is ``correct`` (that landmark), ``wrong`` (another one: a
  misclassification) or a ``false_positive`` (no landmark there: the robot believed it stood
  at one in the middle of a corridor);
* **a doubt** (its ``doubted`` event: a commit the robot's localizer found implausible and
  did not believe) is judged as a commit would have been, as a row of kind ``doubt``: a
  doubt of a ``false_positive`` or ``wrong`` commit is an error caught, one of a ``correct``
  commit a true landmark thrown away (its pass is then missed, as the robot did not commit);
* **a pass** is the robot's true path into a landmark's middle (within ``PASS_IN_M``) and out
  again (beyond ``PASS_OUT_M``); it is ``missed`` when the robot made no commit, during it (give
  or take ``COMMIT_WINDOW_S``), whose truth was that landmark. A pass while the robot's
  pilot was approaching a target (its ``approach`` event: it drives at what it sees, not
  between landmarks, and commits to none) is no pass. A pass is judged ``SETTLE_S`` after
  it ends, since a commit's event may be read a little after the pass is seen;
* **a sighting** (its beginning; the robot holds a sighting over a second's flicker, so one
  target in view is one sighting) is ``true`` when, in the ``SIGHTING_WINDOW_S`` before it (the
  frame's age), a target of that colour -- a ball, the intruder -- was in the robot's camera's
  field of view and range on a clear ray, at a bearing within ``BEARING_TOL_DEG`` (plus the
  target's half width) of the one reported; else ``false`` (nothing of that colour was there:
  a passerby in the task's colour, a wall under a colour cast).

The judge keeps a short history of true poses and of targets in view, sampled at the camera
rate by the testbed's ``truth`` service (``TruthSampler``). Its rates: false positives per
100 m driven (true path length, teleports left out), missed passes over passes, false
sightings per robot-minute. The pure functions (``judge_commit``, ``judge_sighting``,
``pass_missed``) are what the tests and the perception bench use with synthetic or
in-process data.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hil.run.loop import Service

if TYPE_CHECKING:
    from hil.world.intruder import Intruder
    from hil.world.pybullet_world import World
    from hivemind.worldfile import WorldSpec

TOLERANCE_M = 1.0  # a commit this near a landmark's centre is at it
PASS_IN_M = 0.7  # a pass: into a landmark's middle ...
PASS_OUT_M = 1.2  # ... and out again
COMMIT_WINDOW_S = 1.0  # a commit this near a pass's ends still counts for it
SETTLE_S = 2.0  # a pass is judged this long after it ends
SIGHTING_WINDOW_S = 0.5  # what was in view this long before a sighting counts for it
BEARING_TOL_DEG = 10.0  # ... at a true bearing this near the reported one (+ half width)
HISTORY_S = 30.0  # poses and views kept for judging events read late
TELEPORT_M = 1.0  # a jump this long between two samples is a teleport, not driving
FIRST_FEW = 5  # errors the summary lists

CORRECT, WRONG, FALSE_POSITIVE = "correct", "wrong", "false_positive"
MISSED, TRUE, FALSE = "missed", "true", "false"
ERRORS = (WRONG, FALSE_POSITIVE, MISSED, FALSE)


@dataclass(frozen=True)
class Judged:
    """One judged report: a row of the record's ``perception`` table."""

    t: float
    robot: int
    kind: str  # "commit", "doubt", "pass" (only missed ones are kept) or "sighting"
    verdict: str  # correct, wrong, false_positive; missed; true, false
    x: float  # where the robot truly was
    y: float
    reported: str | None  # the landmark committed to, the colour sighted
    truth: str | None  # the landmark really there, the target really in view
    error: float | None  # commit: m from the reported landmark; sighting: bearing error, deg


@dataclass(frozen=True)
class InView:
    """A target in a robot's camera's view at a sample: its true bearing (rad, counter-
    clockwise from the optical axis) and half its angular width."""

    t: float
    robot: int
    colour: str
    what: str  # "green ball", "intruder"
    bearing: float
    half_width: float


@dataclass(frozen=True)
class Pass:
    robot: int
    landmark: str
    t_in: float
    t_out: float
    x: float  # where it was nearest the centre
    y: float


@dataclass(frozen=True)
class Landmarks:
    names: tuple[str, ...]
    xy: npt.NDArray[np.float64]

    @classmethod
    def of(cls, spec: WorldSpec) -> Landmarks:
        names = tuple(spec.landmarks)
        xy = np.array([spec.landmarks[n].xy for n in names], dtype=float).reshape(-1, 2)
        return cls(names, xy)

    def distances(self, x: float, y: float) -> npt.NDArray[np.float64]:
        return np.asarray(np.hypot(self.xy[:, 0] - x, self.xy[:, 1] - y), dtype=float)


# -- the pure judgements ------------------------------------------------------------------
def judge_commit(t: float, robot: int, at: str, x: float, y: float, landmarks: Landmarks,
                 tolerance: float = TOLERANCE_M) -> Judged:
    """A commit to landmark ``at`` by a robot truly at (x, y)."""
    dist = landmarks.distances(x, y)
    near = int(np.argmin(dist))
    error = float(dist[landmarks.names.index(at)]) if at in landmarks.names else None
    if dist[near] > tolerance:
        return Judged(t, robot, "commit", FALSE_POSITIVE, x, y, at, None, _r(error))
    truth = landmarks.names[near]
    return Judged(t, robot, "commit", CORRECT if truth == at else WRONG, x, y, at, truth,
                  _r(error))


def judge_sighting(t: float, robot: int, colour: str, bearing: float | None, x: float,
                   y: float, views: Iterable[InView]) -> Judged:
    """A sighting of ``colour`` at ``bearing`` against the targets that were in view."""
    best: tuple[float, InView] | None = None
    for v in views:
        if v.robot != robot or v.colour != colour or not t - SIGHTING_WINDOW_S <= v.t <= t:
            continue
        off = 0.0 if bearing is None else max(
            0.0, abs(math.remainder(bearing - v.bearing, 2 * math.pi)) - v.half_width)
        if best is None or off < best[0]:
            best = (off, v)
    if best is None or math.degrees(best[0]) > BEARING_TOL_DEG:
        return Judged(t, robot, "sighting", FALSE, x, y, colour,
                      best[1].what if best else None,
                      _r(math.degrees(best[0])) if best else None)
    return Judged(t, robot, "sighting", TRUE, x, y, colour, best[1].what,
                  _r(math.degrees(best[0])))


def approaching_during(p: Pass, approaches: Sequence[tuple[float, float]]) -> bool:
    """Whether the robot was approaching a target at some time of the pass."""
    return any(begin <= p.t_out and end >= p.t_in for begin, end in approaches)


def pass_missed(p: Pass, commits: Iterable[Judged]) -> bool:
    """Whether the robot passed through ``p``'s landmark without committing to it (a commit
    whose truth was that landmark, during the pass)."""
    return not any(c.robot == p.robot and c.truth == p.landmark
                   and p.t_in - COMMIT_WINDOW_S <= c.t <= p.t_out + COMMIT_WINDOW_S
                   for c in commits)


def _r(value: float | None) -> float | None:
    return None if value is None else round(value, 3)


# -- the summary --------------------------------------------------------------------------
@dataclass(frozen=True)
class PerceptionError:
    """One thing perception got wrong, for people: when, where, what it said, what was."""

    t: float
    robot: int
    kind: str
    verdict: str
    x: float
    y: float
    reported: str | None
    truth: str | None


@dataclass(frozen=True)
class PerceptionSummary:
    """What perception got right and wrong over a run (``hil.run.truth``)."""

    commits: int
    correct: int
    wrong_landmark: int
    false_positives: int
    passes: int
    missed: int
    sightings: int
    false_sightings: int
    driven_m: float  # true path length, all robots
    robot_minutes: float
    landmark_false_positives_per_100m: float | None  # None: nothing driven
    landmark_miss_rate: float | None  # None: no landmark passed
    false_sightings_per_min: float | None
    first_errors: tuple[PerceptionError, ...]  # the first few, in time order
    doubts: int = 0  # commits the robot doubted (did not believe) ...
    doubts_of_errors: int = 0  # ... that were false positives or the wrong landmark (good)
    doubts_of_correct: int = 0  # ... that were right (a landmark thrown away)


def summarise_perception(rows: Sequence[Judged], passes: int, driven_m: float,
                         robot_minutes: float) -> PerceptionSummary:
    """The counts and rates of a run's judged rows."""
    def count(kind: str, verdict: str) -> int:
        return sum(r.kind == kind and r.verdict == verdict for r in rows)

    commits = [r for r in rows if r.kind == "commit"]
    false_positives, missed = count("commit", FALSE_POSITIVE), count("pass", MISSED)
    false_sightings = count("sighting", FALSE)
    doubts = [r for r in rows if r.kind == "doubt"]
    errors = sorted((r for r in rows if r.verdict in ERRORS), key=lambda r: (r.t, r.robot))
    return PerceptionSummary(
        commits=len(commits), correct=count("commit", CORRECT),
        wrong_landmark=count("commit", WRONG), false_positives=false_positives,
        passes=passes, missed=missed, sightings=sum(r.kind == "sighting" for r in rows),
        false_sightings=false_sightings, driven_m=round(driven_m, 1),
        robot_minutes=round(robot_minutes, 2),
        landmark_false_positives_per_100m=round(100 * false_positives / driven_m, 3)
        if driven_m > 0 else None,
        landmark_miss_rate=round(missed / passes, 4) if passes else None,
        false_sightings_per_min=round(false_sightings / robot_minutes, 3)
        if robot_minutes > 0 else None,
        first_errors=tuple(PerceptionError(r.t, r.robot, r.kind, r.verdict, round(r.x, 2),
                                           round(r.y, 2), r.reported, r.truth)
                           for r in errors[:FIRST_FEW]),
        doubts=len(doubts), doubts_of_errors=sum(r.verdict != CORRECT for r in doubts),
        doubts_of_correct=sum(r.verdict == CORRECT for r in doubts))


# -- the judge ----------------------------------------------------------------------------
@dataclass
class _Track:
    """One robot's true path so far: where it was last, and the pass it is in."""

    x: float
    y: float
    t: float
    inside: str | None = None  # the landmark whose middle it is passing through
    t_in: float = 0.0
    nearest: tuple[float, float, float] = (math.inf, 0.0, 0.0)  # (distance, x, y)
    counted: bool = True  # the landmark it starts in is no pass


@dataclass
class PerceptionJudge:
    """A run's reports judged as they come (see the module docstring)."""

    landmarks: Landmarks
    tolerance: float = TOLERANCE_M
    sink: Callable[[Judged], None] | None = None  # each row as judged (the record)
    rows: list[Judged] = field(default_factory=list)
    driven_m: float = 0.0
    robot_seconds: float = 0.0
    _tracks: dict[int, _Track] = field(default_factory=dict)
    _poses: deque[tuple[float, dict[int, tuple[float, float]]]] = field(
        default_factory=deque)
    _views: deque[InView] = field(default_factory=deque)
    _closed: list[Pass] = field(default_factory=list)  # passes not yet judged
    _passes: int = 0  # passes judged
    # robot -> (began, ended) of each approach (ended inf while it goes on)
    _approaches: dict[int, list[tuple[float, float]]] = field(default_factory=dict)

    def observe(self, t: float, poses: dict[int, tuple[float, float]],
                views: Iterable[InView] = ()) -> None:
        """A sample of the truth: each robot's true (x, y), the targets in view."""
        self._poses.append((t, dict(poses)))
        self._views.extend(views)
        while self._poses and self._poses[0][0] < t - HISTORY_S:
            self._poses.popleft()
        while self._views and self._views[0].t < t - HISTORY_S:
            self._views.popleft()
        for robot, (x, y) in poses.items():
            self._follow(robot, t, x, y)

    def _follow(self, robot: int, t: float, x: float, y: float) -> None:
        track = self._tracks.get(robot)
        first = track is None
        if track is None:
            track = self._tracks[robot] = _Track(x, y, t)
        step = math.hypot(x - track.x, y - track.y)
        self.driven_m += step if step < TELEPORT_M else 0.0
        self.robot_seconds += t - track.t
        track.x, track.y, track.t = x, y, t
        dist = self.landmarks.distances(x, y)
        if track.inside is None:
            near = int(np.argmin(dist))
            if dist[near] < PASS_IN_M:
                track.inside, track.t_in = self.landmarks.names[near], t
                track.nearest, track.counted = (float(dist[near]), x, y), not first
            return
        here = float(dist[self.landmarks.names.index(track.inside)])
        if here < track.nearest[0]:
            track.nearest = (here, x, y)
        if here > PASS_OUT_M:
            if track.counted:
                self._closed.append(Pass(robot, track.inside, track.t_in, t,
                                         track.nearest[1], track.nearest[2]))
            track.inside = None

    def where(self, robot: int, t: float) -> tuple[float, float]:
        """The robot's true (x, y) at the sample nearest ``t``."""
        best = min((s for s in self._poses if robot in s[1]), key=lambda s: abs(s[0] - t),
                   default=None)
        if best is None:
            track = self._tracks.get(robot)
            return (track.x, track.y) if track else (math.nan, math.nan)
        return best[1][robot]

    def committed(self, t: float, robot: int, at: str) -> Judged:
        x, y = self.where(robot, t)
        return self._keep(judge_commit(t, robot, at, x, y, self.landmarks, self.tolerance))

    def doubted(self, t: float, robot: int, at: str) -> Judged:
        """A commit the robot doubted, judged as the commit would have been."""
        x, y = self.where(robot, t)
        row = judge_commit(t, robot, at, x, y, self.landmarks, self.tolerance)
        return self._keep(dataclasses.replace(row, kind="doubt"))

    def sighted(self, t: float, robot: int, colour: str, bearing: float | None) -> Judged:
        x, y = self.where(robot, t)
        return self._keep(judge_sighting(t, robot, colour, bearing, x, y, self._views))

    def approach(self, t: float, robot: int, begins: bool) -> None:
        spans = self._approaches.setdefault(robot, [])
        if begins:
            spans.append((t, math.inf))
        elif spans and spans[-1][1] == math.inf:
            spans[-1] = (spans[-1][0], t)

    def _passes_to_judge(self, passes: list[Pass]) -> list[Pass]:
        return [p for p in passes
                if not approaching_during(p, self._approaches.get(p.robot, []))]

    def settle(self, until: float = math.inf) -> list[Judged]:
        """Judge the passes that ended ``SETTLE_S`` before ``until``: the missed ones."""
        due = self._passes_to_judge([p for p in self._closed if p.t_out + SETTLE_S <= until])
        self._closed = [p for p in self._closed if p.t_out + SETTLE_S > until]
        self._passes += len(due)
        commits = [r for r in self.rows if r.kind == "commit"]
        return [self._keep(Judged(p.t_out, p.robot, "pass", MISSED, p.x, p.y, None,
                                  p.landmark, None))
                for p in due if pass_missed(p, commits)]

    def _keep(self, row: Judged) -> Judged:
        self.rows.append(row)
        if self.sink is not None:
            self.sink(row)
        return row

    def summary(self) -> PerceptionSummary:
        """The run so far; passes not yet settled are judged on what is known now."""
        commits = [r for r in self.rows if r.kind == "commit"]
        closed = self._passes_to_judge(self._closed)
        pending = [Judged(p.t_out, p.robot, "pass", MISSED, p.x, p.y, None, p.landmark, None)
                   for p in closed if pass_missed(p, commits)]
        return summarise_perception(self.rows + pending, self._passes + len(closed),
                                    self.driven_m, self.robot_seconds / 60.0)

    def take(self, event: dict[str, Any]) -> None:
        """A robot's event: a commit, a doubt or a sighting's beginning is judged, an
        approach kept (passes during it are not judged); others pass."""
        t, robot, kind = float(event["t"]), int(event.get("robot", 0)), event.get("event")
        if kind == "arrived":
            self.committed(t, robot, str(event.get("at")))
        elif kind == "doubted":
            self.doubted(t, robot, str(event.get("at")))
        elif kind == "approach":
            self.approach(t, robot, event.get("state") == "begins")
        elif kind == "sighting" and event.get("state") == "begins":
            bearing = event.get("bearing")
            self.sighted(t, robot, str(event.get("colour")),
                         float(bearing) if isinstance(bearing, int | float) else None)


# -- the testbed's side: what was in view ---------------------------------------------------
@dataclass(frozen=True)
class Target:
    """Something a tracker is meant to report: its colour, body and where it is now."""

    colour: str
    what: str
    body: int
    position: Callable[[], tuple[float, float, float]]
    radius: float


def targets_of(world: World, intruder: Intruder | None) -> list[Target]:
    """The balls and the intruder of a run."""
    out = [Target(o.spec.colour, f"{o.spec.colour} ball", o.body_id,
                  functools.partial(_still, (o.spec.x, o.spec.y, o.spec.radius)),
                  o.spec.radius) for o in world.objects]
    if intruder is not None:
        out.append(Target(intruder.config.colour, "intruder", intruder.body_id,
                          lambda: (*intruder.position(world), 0.5), intruder.config.radius))
    return out


def _still(at: tuple[float, float, float]) -> tuple[float, float, float]:
    return at


def in_view(world: World, targets: Sequence[Target]) -> list[InView]:
    """Each target in each robot's camera's view now (``camera_sees``: field of view, range,
    a clear ray)."""
    from hil.run.judges import camera_sees

    out = []
    for robot in world.robots:
        rid = robot.robot_id
        for target in targets:
            at = target.position()
            if not camera_sees(world, rid, at, target.body, half_width=target.radius):
                continue
            eye, look = world.camera_pose(rid)
            axis = math.atan2(look[1] - eye[1], look[0] - eye[0])
            dx, dy = at[0] - eye[0], at[1] - eye[1]
            bearing = math.remainder(math.atan2(dy, dx) - axis, 2 * math.pi)
            half = math.atan2(target.radius, max(math.hypot(dx, dy), 1e-6))
            out.append(InView(world.time, rid, target.colour, target.what, bearing, half))
    return out


class TruthSampler(Service):
    """The truth perception is judged against, sampled at the camera rate: the robots' true
    positions and the targets in their cameras' view (``PerceptionJudge.observe``)."""

    name = "truth"
    reads = frozenset({"world"})
    writes = frozenset({"perception"})

    def __init__(self, judge: PerceptionJudge, world: World, every: int,
                 targets: Sequence[Target]) -> None:
        self.judge, self.world, self.every, self.targets = judge, world, every, targets

    def step(self) -> None:
        world = self.world
        if world.steps % self.every:
            return
        poses = {r.robot_id: r.pose()[:2] for r in world.robots}
        self.judge.observe(world.time, poses, in_view(world, self.targets))
