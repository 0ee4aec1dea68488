"""Judges: what happened in a run, from ground truth the robots never see.

Each judge watches the world after every step (``observe``) and gives a
``Verdict`` at the end: an outcome, the times that matter, and the evidence.

* ``FindJudge`` (find static object, 6.1.2): the first time any robot's camera
  sees the ball, and when every robot has converged on it: within
  ``converge_m`` of it, having seen it (in a corridor the robot that got there
  first stands between the ball and the next one). Outcome ``converged`` or
  ``not_found``.
* ``CaptureJudge`` (capture evading target, 6.1.3): first sighting of the
  intruder, then ``trapped`` (it is cornered and two robots see it) or
  ``escaped`` (it reached the exit), else ``at_large``.
* ``TownCrierJudge`` (6.1.1): every landmark announced at its place. It reads
  the robots' spoken lines (``SAY robot N: ...`` on the robots' clock) and
  counts an announcement for a landmark when the speaker was within
  ``at_m`` of it then. Outcome ``complete`` or ``incomplete``.

"Sees" is the camera's geometry: the target within the horizontal field of
view and range, and the first thing on the ray from the lens to it is the
target.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import pybullet as pb

from hil.world.intruder import Intruder
from hil.world.pybullet_world import PlacedObject, World
from hivemind.worldfile import WorldSpec


@dataclass
class Verdict:
    task: str
    outcome: str
    times: dict[str, float | None] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.outcome in ("converged", "trapped", "complete")

    def asdict(self) -> dict[str, Any]:
        return {"task": self.task, "outcome": self.outcome, "success": self.success,
                "times": self.times, **self.details}


def camera_sees(world: World, robot_id: int, target: tuple[float, float, float], body: int,
                 max_range: float = 12.0, half_width: float = 0.0) -> bool:
    """Whether robot ``robot_id``'s camera sees ``body`` at ``target``: within the field of
    view and range, and the first thing on a ray from the lens to it is the body. With
    ``half_width`` (a person's legs) rays also go to its left and right edges, so a body
    half hidden behind a teammate is still seen, as the colour tracker would see it."""
    eye, look = world.camera_pose(robot_id)
    dx, dy = target[0] - eye[0], target[1] - eye[1]
    dist = math.hypot(dx, dy)
    if dist > max_range:
        return False
    heading = math.atan2(look[1] - eye[1], look[0] - eye[0])
    half = math.radians(world.camera.hfov_deg) / 2
    if abs(math.remainder(math.atan2(dy, dx) - heading, 2 * math.pi)) > half:
        return False
    points = [target]
    if half_width > 0 and dist > 1e-6:
        ux, uy = -dy / dist, dx / dist  # across the line of sight
        w = 0.8 * half_width
        points += [(target[0] + ux * w, target[1] + uy * w, target[2]),
                   (target[0] - ux * w, target[1] - uy * w, target[2])]
    hits = pb.rayTestBatch([list(eye)] * len(points), [list(p) for p in points],
                           physicsClientId=world.client)
    centre, *edges = hits
    return bool(centre[0] == body or centre[0] < 0 or any(h[0] == body for h in edges))


class FindJudge:
    task = "find"

    def __init__(self, spec: WorldSpec, colour: str, converge_m: float = 2.5) -> None:
        self.colour = colour
        self.converge_m = converge_m
        self.first_sighting: float | None = None
        self.converged: float | None = None
        self.seen_by: set[int] = set()
        self.ball: PlacedObject | None = None
        self._spec = spec

    def observe(self, world: World) -> None:
        if self.ball is None:
            balls = [o for o in world.objects if o.spec.colour == self.colour]
            if not balls:
                raise ValueError(f"no {self.colour} ball in {self._spec.source}")
            self.ball = balls[0]
        b = self.ball.spec
        target = (b.x, b.y, b.radius)
        near = 0
        for robot in world.robots:
            sees = camera_sees(world, robot.robot_id, target, self.ball.body_id)
            if sees:
                self.seen_by.add(robot.robot_id)
                if self.first_sighting is None:
                    self.first_sighting = world.time
            x, y, _ = robot.pose()
            if math.dist((x, y), (b.x, b.y)) <= self.converge_m and robot.robot_id in self.seen_by:
                near += 1
        if self.converged is None and world.robots and near == len(world.robots):
            self.converged = world.time

    @property
    def done(self) -> bool:
        return self.converged is not None

    def verdict(self) -> Verdict:
        return Verdict(self.task, "converged" if self.converged is not None else "not_found",
                       {"first_sighting": self.first_sighting, "converge": self.converged},
                       {"seen_by": sorted(self.seen_by)})


class CaptureJudge:
    task = "capture"

    def __init__(self, intruder: Intruder, alive: Callable[[], set[int]] | None = None) -> None:
        self.intruder = intruder
        self.alive = alive  # robot ids whose programs run (the testbed knows; None: all)
        self.first_sighting: float | None = None
        self.trapped: float | None = None
        self.escaped: float | None = None
        self.seen_by: set[int] = set()

    def observe(self, world: World) -> None:
        x, y = self.intruder.position(world)
        target = (x, y, 0.5)  # the coloured legs
        alive = self.alive() if self.alive is not None else None
        seeing = [r.robot_id for r in world.robots
                  if (alive is None or r.robot_id in alive)  # a crashed robot sees nothing
                  and camera_sees(world, r.robot_id, target, self.intruder.body_id,
                                  half_width=self.intruder.config.radius)]
        if seeing and self.first_sighting is None:
            self.first_sighting = world.time
        self.seen_by |= set(seeing)
        if self.intruder.escaped and self.escaped is None and self.trapped is None:
            self.escaped = world.time
        if (self.trapped is None and self.escaped is None and self.intruder.cornered
                and len(seeing) >= 2):
            self.trapped = world.time

    @property
    def done(self) -> bool:
        return self.trapped is not None or self.escaped is not None

    def verdict(self) -> Verdict:
        outcome = "trapped" if self.trapped is not None else (
            "escaped" if self.escaped is not None else "at_large")
        return Verdict(self.task, outcome,
                       {"first_sighting": self.first_sighting, "trap": self.trapped,
                        "escape": self.escaped},
                       {"seen_by": sorted(self.seen_by),
                        "intruder_sightings": self.intruder.sightings})


SAY = re.compile(r"^t=([0-9.]+) robot(\d+) \S+ \S+: SAY robot \d+: (.*)$")


class TownCrierJudge:
    task = "announce"

    def __init__(self, spec: WorldSpec, at_m: float = 1.5) -> None:
        self.spec = spec
        self.at_m = at_m
        self.trail: dict[int, list[tuple[float, float, float]]] = {}  # robot -> (t, x, y)
        self.announced: dict[str, tuple[float, int]] = {}
        self.misplaced: list[dict[str, Any]] = []

    def observe(self, world: World) -> None:
        if world.steps % 6 and self.trail:  # 10 Hz is plenty for where a robot stood
            return
        for robot in world.robots:
            x, y, _ = robot.pose()
            self.trail.setdefault(robot.robot_id, []).append((world.time, x, y))

    def hear(self, log_text: str) -> None:
        """Feed a robot's log: its SAY lines are its announcements."""
        for line in log_text.splitlines():
            m = SAY.match(line)
            if m:
                self.heard(float(m.group(1)), int(m.group(2)), m.group(3))

    def heard(self, t: float, robot: int, text: str) -> None:
        """Robot ``robot`` said ``text`` at sim time ``t``."""
        where = self._where(robot, t)
        if where is None:
            return
        near = [lm for lm in self.spec.landmarks.values()
                if math.dist(lm.xy, where) <= self.at_m]
        for lm in near:
            if lm.name in text.lower() and lm.name not in self.announced:
                self.announced[lm.name] = (t, robot)
                return
        self.misplaced.append({"t": t, "robot": robot, "text": text,
                               "at": [round(where[0], 2), round(where[1], 2)]})

    def _where(self, robot: int, t: float) -> tuple[float, float] | None:
        trail = self.trail.get(robot)
        if not trail:
            return None
        best = min(trail, key=lambda e: abs(e[0] - t))
        return (best[1], best[2])

    @property
    def done(self) -> bool:
        return set(self.announced) >= set(self.spec.landmarks)

    def verdict(self) -> Verdict:
        missing = sorted(set(self.spec.landmarks) - set(self.announced))
        last = max((t for t, _ in self.announced.values()), default=None)
        return Verdict(self.task, "complete" if not missing else "incomplete",
                       {"all_announced": last if not missing else None},
                       {"announced": {k: {"t": v[0], "robot": v[1]}
                                      for k, v in sorted(self.announced.items())},
                        "missing": missing, "misplaced": self.misplaced})


Judge = FindJudge | CaptureJudge | TownCrierJudge


def judge_for(task: str, spec: WorldSpec, *, colour: str | None = None,
              converge_m: float = 2.5, intruder: Intruder | None = None,
              alive: Callable[[], set[int]] | None = None) -> Judge | None:
    """The judge of a task (None for ``none``), on the world ``spec`` it runs in: find takes
    the target's ``colour`` and ``converge_m``, capture the ``intruder`` and ``alive`` (as
    for ``CaptureJudge``)."""
    if task == "find":
        if colour is None:
            raise ValueError("a find task needs the colour of its target")
        return FindJudge(spec, colour, converge_m)
    if task == "capture":
        if intruder is None:
            raise ValueError("a capture task needs an intruder")
        return CaptureJudge(intruder, alive=alive)
    if task == "announce":
        return TownCrierJudge(spec)
    return None
