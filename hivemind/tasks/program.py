"""The robot's team program: the ``main`` plan over the action pool (seed 7.4).

::

    (define-plan (main)
      (trigger-when bindings-changed?)
      (stop-indirect activity)
      (global-unbind! -1)
      (bind-activity-roles!)
      (bind-color-roles!)
      (start-indirect activity))

Every control cycle, after the pilot's cycle, ``TeamProgram.cycle(now, view)``
takes the team's joint beliefs (``TeamView``), keeps the search record from
the pilot's arrivals, and, when the console's bindings changed, runs ``main``:
the current activity stops, every role is unbound, the activity named by the
``activity`` role and the colour named by the ``object`` role are bound (the
colour pool's model to ``object``, a colour tracker to it), and the new
activity starts. A robot that is lost (rebooted, not told its heading) runs no activity,
claims no corridor and reports no place until its pilot has localized it. Then the
activity's rules run (``Activity.step``). What the robot shares with its team comes back
from ``shared_values``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from hivemind import events
from hivemind.behaviors import Pilot
from hivemind.perception import DEFAULT_COLOURS, Sightings
from hivemind.places import TopoMap, place_pool
from hivemind.roles import ROLE_COUNT, Role, iter_bits
from hivemind.tasks.context import TARGET_ROLE, Activity, TaskContext
from hivemind.tasks.crier import TownCrier
from hivemind.tasks.find import FindObject
from hivemind.tasks.sentry import Sentry
from hivemind.tasks.team_search import TeamSearch
from hivemind.tasks.view import Bindings, TeamView

log = logging.getLogger("hivemind.tasks")

ACTIVITIES: dict[str, type[Activity]] = {"find": FindObject, "sentry": Sentry,
                                         "announce": TownCrier}
SEE_HOLD_S = 1.0  # a target lost for less than this is still seen (tracker flicker)


class TeamProgram:
    def __init__(self, robot_id: int, tmap: TopoMap, pilot: Pilot,
                 say: Callable[[str], None], *, allocation_margin: float = 1.0) -> None:
        registry = pilot.registry
        self.ctx = TaskContext(robot_id=robot_id, map=tmap, pilot=pilot,
                               places=place_pool(tmap, registry), registry=registry,
                               search=TeamSearch(tmap, robot_id, allocation_margin),
                               say=say, view=TeamView(robot_id))
        self.activity: Activity | None = None
        self.bindings: Bindings | None = None
        self._arrivals = 0
        self._seen_at = -1e9
        self._seen = 0
        self._mode = ""
        self._sightings = Sightings()  # the trackers' reports, as events for supervisors

    # -- the cycle --------------------------------------------------------------------------
    def cycle(self, now: float, view: TeamView) -> None:
        ctx = self.ctx
        ctx.now, ctx.view = now, view
        ctx.search.hear(view)
        for r in iter_bits(view.know):  # where each object was last reported
            where = view.location(Role(r))
            if where is not None:
                ctx.last_known[r] = where
        self._record_arrivals()
        self._perceive(now)
        if ctx.pilot.lost is not None:  # rebooted, finding where it is: no task till then
            ctx.mode = "localizing"
            ctx.pilot.lost.stand = self._lost_stands(view)
        elif ctx.mode == "localizing" and self.bindings is None and not view.bindings:
            ctx.mode = ""  # localized, and no task yet
        elif (view.bindings or None) != self.bindings:  # trigger-when bindings-changed?
            self.main(view)
        if self.activity is not None and ctx.pilot.lost is None:
            self.activity.step(now)
        if ctx.mode != self._mode:
            log.info("robot %d: %s mode (at %s)", ctx.robot_id, ctx.mode or "no",
                     ctx.map.names[ctx.here])
            events.emit("mode", mode=ctx.mode or "none", at=ctx.map.names[ctx.here])
            self._mode = ctx.mode

    def _lost_stands(self, view: TeamView) -> bool:
        """Lost: whether the team's task wants it to stand where it woke for now."""
        command = view.command
        cls = ACTIVITIES.get(command.verb) if command is not None else None
        return cls is not None and cls.lost_stands(view, self.ctx.map)

    def _record_arrivals(self) -> None:
        ctx = self.ctx
        arrivals = ctx.pilot.arrivals
        ctx.new_arrival = len(arrivals) > self._arrivals
        for a in arrivals[self._arrivals:]:
            if a.contradicts:  # the commit to where it came from was wrong: take it back
                keys = ctx.search.retract(a.came_from)
                events.emit("retracted", at=ctx.map.names[a.came_from],
                            corridors=[sorted(ctx.map.names[i] for i in k) for k in keys])
                continue
            for x, y in ctx.search.record(a.came_from, a.landmark):
                log.info("robot %d: searched %s-%s", ctx.robot_id, ctx.map.names[x],
                         ctx.map.names[y])
        self._arrivals = len(arrivals)

    def _perceive(self, now: float) -> None:
        for sighting in self._sightings.update(now, self.ctx.pilot.trackers):
            events.emit("sighting", **sighting)
        seen = self.ctx.pilot.trackers.see_object()
        if seen:
            self._seen_at, self._seen = now, seen
        elif now - self._seen_at > SEE_HOLD_S:
            self._seen = 0
        self.ctx.sees = self._seen

    # -- main ---------------------------------------------------------------------------------
    def main(self, view: TeamView) -> None:
        ctx = self.ctx
        self.bindings = view.bindings or None
        if self.activity is not None:  # stop-indirect activity
            self.activity.stop()
            self.activity = None
        ctx.registry.global_unbind()  # global-unbind! -1
        ctx.knows, ctx.mode, ctx.text = 0, "", ""
        ctx.locations.clear()
        ctx.last_known.clear()
        command = view.command
        cls = ACTIVITIES.get(command.verb) if command is not None else None
        if command is None or cls is None:  # "stop", or no command: stand still
            ctx.stop_moving()
            log.info("robot %d: no activity (%s)", ctx.robot_id,
                     command.verb if command is not None else "no command")
            return
        if command.verb == "announce":  # bind-activity-roles!: the theme is the text
            ctx.text = command.argument or ""
        elif not self._bind_colour(command.argument):  # bind-color-roles!
            ctx.stop_moving()
            return
        self.activity = cls(ctx)  # start-indirect activity
        self.activity.start()
        log.info("robot %d: starting %s %s", ctx.robot_id, command.verb, command.argument)

    def _bind_colour(self, colour: str | None) -> bool:
        pilot = self.ctx.pilot
        model = next((m for m in pilot.colours.items if m.name == colour), None)
        if model is None:
            log.warning("robot %d: no colour model for %r (have %s)", self.ctx.robot_id,
                        colour, ", ".join(m.name for m in DEFAULT_COLOURS))
            return False
        pilot.colours.bind_item(model, TARGET_ROLE.bit)
        pilot.trackers.track(TARGET_ROLE)
        return True

    # -- what the robot shares ------------------------------------------------------------------
    def shared_values(self, slots: int | None = None) -> dict[str, Any]:
        """What the robot broadcasts; ``slots``: rows of the team's shared matrices."""
        ctx = self.ctx
        # Lost, it claims no corridor and stands nowhere for its teammates.
        source, dest = ctx.pilot.whereabouts() if ctx.pilot.lost is None else (None, None)
        return {
            "searched": ctx.search.shared_matrix(slots),
            "self_know_location": ctx.knows,
            "role_locations": tuple(ctx.locations.get(r) for r in range(ROLE_COUNT)),
            "source_node": source,
            "dest_node": dest,
        }

    @property
    def mode(self) -> str:
        return self.ctx.mode
