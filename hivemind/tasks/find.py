"""Find a static object (seed 6.1.2, 7.4.2).

The robots divide the unsearched corridors between them (``TeamSearch``);
the first to see the object tells the team where it is (its
``self_know_location`` bit and the corridor in ``role_locations``); the others
drive to that corridor, where they see it and approach it themselves. The
object is static, so a robot that has seen it keeps reporting its location.

A robot that has closed in on the object (``near-object?``) and then loses it without
moving stays where it is (``hold``, ``StandingAt``): the object is static and so is the
robot, so the object is still in front of it, and the likelier explanation is the
camera (a flickering light, a noisy frame, the tracker's colour drifting at close range).
Driving on from there took the robot away from the ball it stood at, down the corridor
to its far end, and the team never converged (seed-realism find, the ball 0.6 m ahead).

The corridor it reports is the one its nearest sighting puts the object in
(``NearestSighting``): closer estimates are better, and a frame's estimate much farther
out than the nearest is the estimate's error, not the object moving.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
import numpy.typing as npt

from hivemind.control import BindTo
from hivemind.peer.catalog import landmark_pair
from hivemind.roles import Role
from hivemind.tasks.context import TARGET_ROLE, Activity, TaskContext

HOLD_S = 30.0  # a stand at the object lasts this long unseen: the seed's teammate converged
# within 20-30 s of the first sighting (8.2), so a longer wait is for something not there
# (a passer-by in the task's colour who walked on) ...
TEAM_HOLD_S = 150.0  # ... unless a live teammate does not see it yet: it is on its way in,
# from wherever it was on the floor (half the 300 s a task run has; a teammate farther out
# than that would not make it anyway). At seed a robot left the ball after 30 s, 18 s before
# its teammate came round from a corridor 11 m off, and the two never stood there together
# (comb-14-s1160034856)


FARTHER_SLACK_M = 1.0  # an estimate this much farther out than the nearest still counts (the
# range's own noise at a few metres); beyond, it is a bad frame's, and the nearest stands


class NearestSighting:
    """Where a static object is, by the sighting made nearest to it so far. A robot that had
    the ball 0.6 m in front of it (its estimate 0.6 m right) took one frame's estimate, 6 m
    out, as better since it was the latest; it put the ball in the main corridor behind the
    spur it lay in, and both robots converged on that corridor, out of sight of the ball,
    for the last 70 s (comb-14-s1160034826 at seed)."""

    def __init__(self) -> None:
        self.range = math.inf  # m from the robot, of the nearest sighting

    def better(self, seen_at: npt.NDArray[np.float64], here: npt.NDArray[np.float64]) -> bool:
        """Whether an estimate at ``seen_at`` made from ``here`` is to be reported."""
        reach = float(np.hypot(*(seen_at - here)))
        if reach > self.range + FARTHER_SLACK_M:
            return False
        self.range = min(self.range, reach)
        return True


class StandingAt:
    """Whether the robot stands at its target, lost from sight: less than ``HOLD_S`` ago it
    had it near (``near-object?``: centred and no farther than the tracker's
    ``near_distance``, so that far straight ahead; or its estimated place that near), and it
    is still no farther than ``near_distance`` from where the target then was. The robot's
    own stop after the target comes near (the approach aims a few rows on, and brakes)
    keeps it there; driving on past the target, or being pushed off, ends it."""

    def __init__(self, near_distance: float) -> None:
        self.near_distance = near_distance
        self.target: npt.NDArray[np.float64] | None = None  # where it was, last seen near
        self.since = 0.0  # when it last had the target near

    def update(self, near: bool, seen_at: npt.NDArray[np.float64] | None,
               here: npt.NDArray[np.float64], heading: float, now: float,
               hold_s: float = HOLD_S) -> bool:
        """One cycle: ``near`` the percept, ``seen_at`` the target's estimated place in this
        frame (None: not in it), ``hold_s`` how long a stand lasts unseen; whether the robot
        stands at the target, not seeing it."""
        if near:
            ahead = np.array([math.cos(heading), math.sin(heading)])
            self.target, self.since = here + self.near_distance * ahead, now
        elif seen_at is not None and self._within(here, seen_at):
            self.target, self.since = seen_at, now
        elif self.target is not None and (now - self.since > hold_s
                                          or not self._within(here, self.target)):
            self.target = None
        return self.target is not None and not near and seen_at is None

    def _within(self, here: npt.NDArray[np.float64], there: npt.NDArray[np.float64]) -> bool:
        return float(np.hypot(*(here - there))) <= self.near_distance


class FindObject(Activity):
    name = "find"
    RULES = """
    % Find static object, seed 7.4.2: the three rules, and a stand at the object lost
    % from sight close in front (at_object).
    input target/1, see_object/1, know_location/1, at_object/1.
    action goto/1, hold/0.
    goto(X) :- target(X), see_object(X).
    hold() :- target(X), at_object(X), not see_object(X).
    bind(path, location(X)), goto(path) :-
        target(X), know_location(X), not see_object(X), not at_object(X).
    bind(destination, next_unsearched_location()), goto(destination) :-
        target(X), not know_location(X), not see_object(X), not at_object(X).
    """

    def __init__(self, ctx: TaskContext) -> None:
        self._ends: tuple[frozenset[int], list[int]] | None = None  # the trip converging
        self.standing = StandingAt(ctx.pilot.trackers.config.near_distance)
        self.nearest = NearestSighting()
        super().__init__(ctx)

    def start(self) -> None:
        self.ctx.pilot.turn_back = True  # told where the ball is: not on to the corridor's end

    def stop(self) -> None:
        self.ctx.pilot.turn_back = False
        super().stop()

    def inputs(self) -> Mapping[str, int | bool]:
        ctx = self.ctx
        seen = ctx.sees & TARGET_ROLE.bit
        seen_at = ctx.target_point(TARGET_ROLE) if seen else None
        here = ctx.position()
        corridor = ctx.corridor_of(seen_at) if seen_at is not None \
            and self.nearest.better(seen_at, here) else None
        if corridor is not None:  # better estimates as it comes closer
            ctx.knows |= TARGET_ROLE.bit  # static: once known, known
            ctx.locations[int(TARGET_ROLE)] = landmark_pair(*corridor)
        near = bool(seen and ctx.pilot.trackers.near_object() & TARGET_ROLE.bit)
        hold_s = TEAM_HOLD_S if self.teammate_on_its_way() else HOLD_S
        at = self.standing.update(near, seen_at, here, ctx.pilot.reckoner.heading, ctx.now,
                                  hold_s) and not seen
        ctx.mode = "approach" if seen or at else (
            "converge" if ctx.know() & TARGET_ROLE.bit else "search")
        if ctx.mode != "converge":
            self._ends = None  # a new way in, from wherever the robot is then
        return {"target": TARGET_ROLE.bit, "see_object": seen, "know_location": ctx.know(),
                "at_object": TARGET_ROLE.bit if at else 0}

    def teammate_on_its_way(self) -> bool:
        """Some live teammate does not see the object: it converges (or will, once told)."""
        view = self.ctx.view
        return any(not view.sees.get(r, 0) & TARGET_ROLE.bit
                   for r in view.alive - {self.ctx.robot_id})

    def functions(self) -> dict[str, Callable[..., BindTo | None]]:
        return {"location": self.location,
                "next_unsearched_location": self.ctx.next_unsearched_location}

    def primitives(self) -> dict[str, Callable[..., None]]:
        return {"hold": self.ctx.stop_moving}

    def location(self, r: Role) -> BindTo | None:
        where = self.ctx.location(r)
        if where is None:
            return None
        if self._ends is None or self._ends[0] != frozenset(where):
            # Chosen once a trip: re-binding the role starts a new one, and from inside
            # the corridor "the end ahead" turns round at each end.
            self._ends = (frozenset(where), self.ends_in_turn(*where))
        return self.ctx.bind_places(self._ends[1])

    def ends_in_turn(self, a: int, b: int) -> list[int]:
        """The corridor's two ends in the order this robot drives them to search it: from
        inside it, the end ahead first (the one behind was passed: a robot that lost the
        ball behind a teammate went back for it, 35 s round a dead end); from elsewhere,
        the nearer end first."""
        ctx = self.ctx
        node, ahead = ctx.pilot.whereabouts()
        if node != ahead and {node, ahead} == {a, b}:
            return [ahead, node]
        here = ctx.position()

        def cost(end: int) -> float:
            return min(float(np.hypot(*(here - ctx.map.xy[n]))) + float(ctx.search.dist[n, end])
                       for n in (node, ahead))
        return sorted((a, b), key=lambda end: (cost(end), end))
