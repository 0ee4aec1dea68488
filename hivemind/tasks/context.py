"""What an activity (a reflected plan of seed 7.4) runs on, and the activity's common cycle.

An activity is a rule program (docs/rules.md) plus the inputs it reads and the
functions and primitives its actions call. Every control cycle it computes its
inputs from perception and the team's joint beliefs, recomputes the rules, and
hands the active action signals to an ``ActionDispatcher``: ``goto`` is the
generic action of 7.4.4 (its visual method drives the pilot's approach
behavior, its place methods the pilot's landmark-to-landmark trips),
``bind(role, f())`` binds a role in the place pool to what ``f`` returns.

The pilot is the only motor authority: actions set its goals (a landmark, an
approach role, or none: stop) and the pilot's own arbitration makes the motor
command.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from hivemind.behaviors import Pilot
from hivemind.control import (
    ActionDispatcher,
    BindTo,
    GotoContext,
    MethodRun,
    MethodStep,
    behavior,
    make_goto,
)
from hivemind.peer.catalog import split_landmark_pair
from hivemind.places import TopoMap
from hivemind.roles import Pool, PoolRegistry, Role, load_rules
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import TeamView

log = logging.getLogger("hivemind.tasks")
DETOUR_S = 15.0  # a stalled approach drives round by the corridors for this long at most

PLACE_POOL = "place-pool"
TARGET_ROLE = Role.OBJECT  # the console binds the colour word to it (find and sentry)


@dataclass
class TaskContext:
    """One robot's task state, shared by the main plan and its activities."""

    robot_id: int
    map: TopoMap
    pilot: Pilot
    places: Pool[str]
    registry: PoolRegistry
    search: TeamSearch
    say: Callable[[str], None]
    view: TeamView
    now: float = 0.0
    text: str = ""  # the theme: what the town crier announces
    sees: int = 0  # roles whose object this robot sees (held briefly over flicker)
    knows: int = 0  # roles whose object's location this robot reports (self-know-location)
    locations: dict[int, int] = field(default_factory=dict)  # role -> landmark pair code
    last_known: dict[int, tuple[int, int]] = field(default_factory=dict)  # heard last, by role
    mode: str = ""  # the activity's mode, for people (search, sentry, stalker, trap, ...)
    new_arrival: bool = False  # the pilot committed an arrival this cycle

    @property
    def here(self) -> int:
        return self.pilot.current

    @property
    def at_landmark(self) -> bool:
        return self.new_arrival or self.pilot.phase in Pilot.AT_LANDMARK

    def know(self) -> int:
        """location(X) known: some live robot (this one included) sees its object."""
        return self.view.know | self.sees

    def position(self) -> npt.NDArray[np.float64]:
        """Where the robot believes it is (m): its last landmark plus dead reckoning."""
        p = self.pilot
        return np.asarray(self.map.xy[p.current] + p.reckoner.displacement, dtype=float)

    def target_location(self, r: Role) -> tuple[int, int] | None:
        """location-of(X) for an object this robot sees: the corridor it is in, as (the end
        on this robot's side of it, the far end; taken along the corridor, so that a robot
        inside it, nearer the end beyond the object, still names its own side). Its bearing
        is the tracker's column's, its range the farther of the depth map's at that column
        and the floor's at the object's lowest row (it stands on the floor; a teammate in
        front hides the floor at the column). None unless its tracker has it in
        this frame (``sees`` holds a lost object a second; the estimate with no column was
        1.5 m straight ahead, and a robot that had turned away since named the corridor
        behind it: a find team converged there and stood at its end for the rest of the
        run), and while the robot turns on the spot (the frame is older than the heading)."""
        target = self.target_point(r)
        return self.corridor_of(target) if target is not None else None

    def corridor_of(self, target: npt.NDArray[np.float64]) -> tuple[int, int] | None:
        """The corridor an object at ``target`` (``target_point``) is in, as
        ``target_location`` names it."""
        here = self.position()
        best = min(self.map.corridors, key=lambda c: _segment_distance(
            target, self.map.xy[c.a], self.map.xy[c.b]), default=None)
        if best is None:
            return None
        a, b = best.a, best.b
        axis = self.map.xy[b] - self.map.xy[a]
        if float((here - target) @ axis) > 0:  # this robot is on b's side of the object
            a, b = b, a
        return (a, b)

    def target_point(self, r: Role) -> npt.NDArray[np.float64] | None:
        """Where the object this robot sees stands (m, the map's frame), as
        ``target_location`` says; None when it cannot say."""
        p = self.pilot
        column = p.trackers.x_coords()[int(r)]
        row = p.trackers.bottom_row(r)
        if p.phase in p.ON_THE_SPOT or p.depth is None or row is None \
                or not 0 <= column < len(p.depth.range):
            return None
        heading = p.reckoner.heading
        reach = float(np.clip(p.depth.range[int(column)], 0.3, 12.0))
        bearing = math.atan((p.geometry.cx - column) / p.geometry.f)
        x, y = p.geometry.floor_point(row + 0.5, float(column))
        if np.isfinite(x):
            reach = max(reach, min(float(np.hypot(x, y)), 12.0))
        ahead = np.array([math.cos(heading + bearing), math.sin(heading + bearing)])
        return np.asarray(self.position() + reach * ahead, dtype=float)

    def all_see(self) -> int:
        return self.view.all_see(mine=self.sees)

    def location(self, r: Role) -> tuple[int, int] | None:
        """location(X): this robot's own report, else the team's, else the last one heard
        (a stalker keeps going where the intruder was seen when nobody sees it now)."""
        code = self.locations.get(int(r))
        if code is not None:
            return split_landmark_pair(code)
        return self.view.location(r) or self.last_known.get(int(r))

    def bind_places(self, landmarks: list[int]) -> BindTo | None:
        if not landmarks:
            return None
        return BindTo(PLACE_POOL, tuple(self.map.names[i] for i in landmarks))

    def next_unsearched_location(self) -> BindTo | None:
        """The landmark to head for to search this robot's share of the map (find, and the
        sentry's search mode), or None when the whole map is searched."""
        goal = self.search.next_location(self.view, self.here)
        return self.bind_places([goal]) if goal is not None else None

    def stop_moving(self) -> None:
        self.pilot.approach_role = None
        self.pilot.goto(None)


def _segment_distance(q: npt.NDArray[np.float64], a: npt.NDArray[np.float64],
                      b: npt.NDArray[np.float64]) -> float:
    ab = b - a
    t = float(np.clip((q - a) @ ab / max(float(ab @ ab), 1e-9), 0.0, 1.0))
    return float(np.hypot(*(q - (a + t * ab))))


class _PilotGoto:
    """GotoContext's motion callbacks on the pilot."""

    def __init__(self, ctx: TaskContext) -> None:
        self.ctx = ctx
        self._detour_until = -1.0  # a stalled approach drives round until then

    def approach(self, r: Role, now: float) -> MethodStep:
        pilot = self.ctx.pilot
        if now < self._detour_until and pilot.destination is not None and not pilot.arrived:
            v, w = pilot.command  # on the detour: the corridors to the target's corridor
            return MethodStep(behavior(True, w, v))
        if pilot.approach_stalled:
            self._detour(r, now)
            v, w = pilot.command
            return MethodStep(behavior(True, w, v))
        pilot.goto(None)  # leave the landmark trip: the target is in sight
        pilot.approach_role = r
        v, w = pilot.command
        return MethodStep(behavior(True, w, v))

    def _detour(self, r: Role, now: float) -> None:
        """The straight approach stalled: drive to the near end of the target's corridor (or,
        standing there already, on to its far end), where the target is straight ahead."""
        ctx, pilot = self.ctx, self.ctx.pilot
        where = ctx.target_location(r)
        if where is None:
            return
        near, far = where
        goal = far if (ctx.here == near and ctx.at_landmark) else near
        log.info("robot %d: the approach stalled; going round by %s", ctx.robot_id,
                 ctx.map.names[goal])
        pilot.approach_role = None
        pilot.forget_stall()
        pilot.goto(goal)
        self._detour_until = now + DETOUR_S

    def goto_landmark(self, name: Any) -> MethodRun:
        self.ctx.pilot.approach_role = None
        return self.ctx.pilot.goto_landmark(name)


class Activity:
    """A reflected plan: rules, their inputs, and what their actions do."""

    name: ClassVar[str] = ""
    RULES: ClassVar[str] = ""

    def __init__(self, ctx: TaskContext) -> None:
        self.ctx = ctx
        self.rules = load_rules(self.RULES, f"<{self.name} rules>")
        motion = _PilotGoto(ctx)
        goto_ctx = GotoContext(trackers=ctx.pilot.trackers.pool, places=ctx.places,
                               see_object=ctx.pilot.trackers.see_object,
                               approach=motion.approach, goto_landmark=motion.goto_landmark)
        self.dispatcher: ActionDispatcher[GotoContext] = ActionDispatcher(
            goto_ctx, generic=[make_goto()], functions=self.functions(),
            primitives=self.primitives(), pools=ctx.registry)

    # -- what a task defines ------------------------------------------------------------------
    def inputs(self) -> Mapping[str, int | bool]:
        raise NotImplementedError

    def functions(self) -> dict[str, Callable[..., BindTo | None]]:
        return {}

    def primitives(self) -> dict[str, Callable[..., None]]:
        return {}

    def start(self) -> None:
        """Called once when the main plan starts the activity."""

    @classmethod
    def lost_stands(cls, view: TeamView, tmap: TopoMap) -> bool:
        """Whether a teammate that is lost (rebooted, finding where it is) should stand
        where it woke for now rather than drive off to localize (``Sentry``'s exit)."""
        return False

    # -- the cycle ------------------------------------------------------------------------------
    def step(self, now: float) -> None:
        self.ctx.pilot.approach_role = None  # the visual goto sets it again while it runs
        self.rules.update(self.inputs())
        self.dispatcher.update(self.rules.activations(), now)

    def stop(self) -> None:
        self.dispatcher.invocations.clear()
        self.rules.reset()
        self.ctx.stop_moving()
