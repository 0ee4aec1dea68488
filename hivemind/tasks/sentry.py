"""Capture an evading target: the "sentry" plan (seed 6.1.3, 7.4.3).

Modes, set by the rules and held until a rule sets another (``current-mode``):

``search``   nobody has observed the intruder: search the map (rule 1).
``sentry``   this robot sees it and not every robot does: halt and taunt
             (rules 3-4). A sentry that loses sight stays where it is.
``stalker``  it is not seen here but its location is known from a teammate:
             drive the trapping path, to the far end of the intruder's
             corridor around the teammate, then down that corridor (rules 5-6).
``trap``     every robot sees it: close in and announce the capture (rule 7). Closing
             in means taking the end of the intruder's corridor on this robot's side
             (``trap_post``): with a robot at each end the corridor is shut both ways.
             (The seed's robots drove at the person; a person stopped, an agent that
             keeps looking for a way out slips past a robot that stops beside it.)

When the intruder runs from the sentry into the stalker, the stalker sees it
and becomes the sentry, and the old sentry, now blind, becomes the stalker.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from hivemind.control import BindTo
from hivemind.peer.catalog import landmark_pair
from hivemind.places import trapping_path
from hivemind.roles import Role
from hivemind.tasks.context import TARGET_ROLE, Activity

TAUNT_EVERY_S = 6.0
TAUNTS = {
    "sentry": "Do not attempt to run, human intruder!",
    "sentry-blind": "You can run, but you can't hide!",
    "trap": "We have you now, human scum.",
}


class Sentry(Activity):
    name = "sentry"
    RULES = """
    % Capture evading target, seed 7.4.3: rules 1-7.
    input target/1, see_object/1, know_location/1, all_see/1, mode_sentry/0, mode_stalker/0.
    action goto/1, stop_moving/0, announce_taunt/0, announce_capture/0,
           set_mode_sentry/0, set_mode_stalker/0, set_mode_trap/0.
    bind(destination, next_unsearched_location()), goto(destination) :-
        target(X), not observed(X).                                          % 1
    observed(X) :- target(X), see_object(X) ; target(X), know_location(X) ;
                   observed(X).                                              % 2
    set_mode_sentry() :- target(X), not all_see(X), see_object(X).          % 3
    stop_moving(), announce_taunt() :- mode_sentry().                        % 4
    set_mode_stalker() :- target(X), not see_object(X), know_location(X).    % 5
    bind(path, trapping_path(X)), goto(path) :- mode_stalker(), target(X).   % 6
    set_mode_trap(), bind(goal, trap_post(X)), goto(goal), announce_capture() :-
        target(X), all_see(X).                                               % 7
    """

    def start(self) -> None:
        self.ctx.mode = "search"
        self._last_taunt = -1e9
        self._taunt = ""
        self._captured = False

    def inputs(self) -> Mapping[str, int | bool]:
        ctx = self.ctx
        seen = ctx.sees & TARGET_ROLE.bit
        corridor = ctx.target_location(TARGET_ROLE) if seen else None
        if seen and corridor is not None:
            ctx.knows = TARGET_ROLE.bit
            ctx.locations[int(TARGET_ROLE)] = landmark_pair(*corridor)
        elif not seen:
            ctx.knows = 0  # it moves: where it was is no longer where it is
            ctx.locations.pop(int(TARGET_ROLE), None)
        return {"target": TARGET_ROLE.bit, "see_object": seen, "know_location": ctx.know(),
                "all_see": ctx.all_see(), "mode_sentry": ctx.mode == "sentry",
                "mode_stalker": ctx.mode == "stalker"}

    def functions(self) -> dict[str, Callable[..., BindTo | None]]:
        return {"next_unsearched_location": self.ctx.next_unsearched_location,
                "trapping_path": self.trapping_path, "trap_post": self.trap_post}

    def primitives(self) -> dict[str, Callable[..., None]]:
        return {"stop_moving": self.ctx.stop_moving, "announce_taunt": self.announce_taunt,
                "announce_capture": self.announce_capture,
                "set_mode_sentry": lambda: self._set_mode("sentry"),
                "set_mode_stalker": lambda: self._set_mode("stalker"),
                "set_mode_trap": lambda: self._set_mode("trap")}

    def _set_mode(self, mode: str) -> None:
        if self.ctx.mode != mode:
            self.ctx.mode = mode
            self._taunt = ""  # a new mode speaks at once

    def trapping_path(self, r: Role) -> BindTo | None:
        """Round the teammate at the near end of the intruder's corridor to its far end,
        then down the corridor towards the teammate (seed 7.3.4)."""
        ctx = self.ctx
        where = ctx.location(r)
        if where is None:
            return None  # never heard where it is: keep the path we have
        near, far = where
        here = ctx.here
        if here == far:
            return ctx.bind_places([near])
        path = trapping_path(ctx.map, here, far, frozenset({near})) if here != near else []
        legs = path[1:] if path else [far]
        return ctx.bind_places([*legs, near])

    def trap_post(self, r: Role) -> BindTo | None:
        """The end of the intruder's corridor on this robot's side: the nearer end of what it
        sees itself, else of what the team reports."""
        where = self.ctx.location(r)
        return self.ctx.bind_places([where[0]]) if where is not None else None

    def announce_taunt(self) -> None:
        ctx = self.ctx
        taunt = TAUNTS["sentry"] if ctx.sees & TARGET_ROLE.bit else TAUNTS["sentry-blind"]
        self._speak(taunt)

    def announce_capture(self) -> None:
        self._speak(TAUNTS["trap"])

    def _speak(self, text: str) -> None:
        ctx = self.ctx
        if text != self._taunt or ctx.now - self._last_taunt >= TAUNT_EVERY_S:
            ctx.say(text)
            self._taunt, self._last_taunt = text, ctx.now
