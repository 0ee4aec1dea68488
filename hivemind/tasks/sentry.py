"""Capture an evading target: the "sentry" plan (seed 6.1.3, 7.4.3), with an exit guard.

Modes, set by the rules and held until a rule sets another (``current-mode``):

``guard``    (an addition to the seed) the live robot with the lowest id holds the exit
             (or, where the exit is a dead end off a junction, that junction: ``_post``)
             while the intruder is at large, taunting when it sees it (rule 0). The
             seed's robots all left the exit to search; an intruder that runs for the exit
             then walked out past them whenever both chased it to one side (2 of the 8
             runs of the first generated-world sample), and a guarded exit is also what
             corners an intruder: it stops in sight of the guard, and a robot coming up
             behind it shuts it in.
``search``   nobody has observed the intruder, or its trail went cold: search the map
             (rule 1). A team that has searched every corridor searches again.
``sentry``   this robot sees it and not every robot does: taunt, and close in on it (rules
             3-4; the seed's sentry halted, for a person to run from it into the stalker;
             with the exit guarded a robot that comes up behind the intruder shuts it in
             against the guard), or, where the guard can shut the far end of its corridor,
             hold the near end for it (``posted``: pushed round an office loop, the intruder
             kept ahead of a lone chaser for 250 s). A sentry that loses sight is a
             stalker, on the intruder's trail (rule 5).
``stalker``  it is not seen here but its location is known from a teammate: drive the
             trapping path, to the far end of the intruder's corridor around the
             teammate, then down that corridor (rules 5-6). With nobody seeing it now, the
             stalker follows its trail instead: to the far end of the corridor it was last
             seen in, then the way it would take to the exit, or, with no way to the exit
             but back past this robot, into the pocket beyond; a trail followed to its end
             without a sighting has gone cold (back to ``search``), and so has one never
             placed: a sentry that glimpsed it while turning has no corridor to follow (it
             stood at a dead end for 224 s, L-15-s1100033015 at seed).
``trap``     every robot sees it: close in and announce the capture (rule 7). Closing
             in means driving at the intruder, or, when a teammate holds this side of its
             corridor already and the corridors lead round, taking the corridor's far end
             (``trap_post``): with a robot on each side the corridor is shut both ways.
             With no way round, it drives at the intruder, pushing it into its pocket.
             The guard stays at the exit.

When the intruder runs from the sentry into the stalker, the stalker sees it
and becomes the sentry, and the old sentry, now blind, becomes the stalker.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping

from hivemind.control import BindTo
from hivemind.peer.catalog import landmark_pair
from hivemind.places import TopoMap, angle_diff, trapping_path
from hivemind.roles import Role
from hivemind.tasks.context import TARGET_ROLE, Activity
from hivemind.tasks.view import TeamView

log = logging.getLogger("hivemind.tasks")

TAUNT_EVERY_S = 6.0
LOOK_S = 4.0  # the guard looks down one of the exit's corridors this long
SALLY_M = 16.0  # the guard closes a trap's far end if it is this near by a way round ...
SALLY_HOLD_S = 8.0  # ... and keeps to it this long after the intruder was last seen,
SALLY_STILL_S = 3.0  # once the intruder has stood this long in the corridor
HOLD_S = 10.0  # a chaser holds its end for the guard's sally this long, unless it comes
TAUNTS = {
    "sentry": "Do not attempt to run, human intruder!",
    "sentry-blind": "You can run, but you can't hide!",
    "trap": "We have you now, human scum.",
}


class Sentry(Activity):
    name = "sentry"
    lost_hold_nothing = True  # False: a lost teammate may be the guard (the tests' baseline)
    lost_stand_by_exit = True  # False: a lost robot drives off at once (the tests' baseline)
    placeless_searches = True  # False: a stalker with no place for the intruder idles (tests)
    RULES = """
    % Capture evading target, seed 7.4.3: rules 1-7, and rule 0, the exit guard.
    input target/1, see_object/1, know_location/1, all_see/1, guard/0, posted/0,
          mode_search/0, mode_sentry/0, mode_stalker/0.
    action goto/1, look_out/0, announce_taunt/0, announce_capture/0,
           set_mode_guard/0, set_mode_sentry/0, set_mode_stalker/0, set_mode_trap/0.
    set_mode_guard(), bind(location, exit_post()), goto(location), look_out() :-
        guard(), target(X), not all_see(X).                                  % 0
    announce_taunt() :- guard(), target(X), see_object(X), not all_see(X).
    bind(destination, next_unsearched_location()), goto(destination) :-
        target(X), not observed(X), not guard() ;
        target(X), mode_search(), not guard().                              % 1
    observed(X) :- target(X), see_object(X) ; target(X), know_location(X) ;
                   observed(X).                                              % 2
    set_mode_sentry() :- target(X), not all_see(X), see_object(X), not guard().  % 3
    announce_taunt() :- mode_sentry(), target(X).                            % 4
    goto(X) :- mode_sentry(), target(X), not posted().
    bind(goal, trap_post(X)), goto(goal) :- mode_sentry(), target(X), posted().
    set_mode_stalker() :-
        target(X), not see_object(X), know_location(X), not guard() ;
        target(X), not see_object(X), mode_sentry(), not guard().           % 5
    bind(path, trapping_path(X)), goto(path) :- mode_stalker(), target(X).   % 6
    set_mode_trap(), announce_capture() :- target(X), all_see(X).             % 7
    bind(goal, trap_post(X)), goto(goal) :- target(X), all_see(X), posted().
    goto(X) :- target(X), all_see(X), not posted().
    """

    @classmethod
    def lost_stands(cls, view: TeamView, tmap: TopoMap) -> bool:
        """A lost robot stands where it woke till a placed teammate holds the exit: stands
        at the guard's post, or is on its last leg into it (``guard_post``: the junction
        before an exit that is a dead end; the exit itself, it waited there for a guard
        that never came, office-7-s770323109). A crashed base stops where it is, and the
        guard's post is the exit: a rebooted guard that drove off to localize left the
        exit open while the new guard was still far off (loop-8-s770023101: it passed the
        intruder in the corridor, and the intruder walked out). Standing, its body still
        shuts the way it stands in; it cannot know it is not at the exit, and it has no
        task to do till it has localized. With no placed teammate (alone, or all lost)
        nobody will come: it localizes at once."""
        post = guard_post(tmap)
        if not cls.lost_stand_by_exit or post is None:
            return False
        others = view.placed() - {view.me}
        return bool(others) and not any(view.places.get(r, (None, None))[1] == post
                                        for r in others)

    def start(self) -> None:
        self.ctx.mode = "search"
        self._last_taunt = -1e9
        self._taunt = ""
        self._trail: tuple[int, int] | None = None  # the cold corridor a stalker follows
        self._trail_path: list[int] = []  # and the landmarks it follows it by, still ahead
        self._trail_from = -1  # the landmark it last arrived at on the trail
        self._looked = -1e9  # when the guard last turned to look down a corridor
        self._sally: tuple[int, list[int]] | None = None  # the guard's trap end, and route
        self._sally_seen = -1e9  # when the intruder was last in view
        self._still_in: frozenset[int] | None = None  # the corridor it has been seen in ...
        self._still_since = 0.0  # ... since then
        self._outlet = 0  # which of the exit's corridors it looks down
        self._said_path: tuple[str, tuple[int, int], tuple[object, ...] | None] | None = None
        self._hold: tuple[frozenset[int], float] | None = None  # the corridor held, since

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
        guard = self.guard_id()
        post = self._post()
        # Others keep out of the guard's way (a post it stands in blocks a corridor).
        ctx.pilot.keep_clear([post] if guard not in (None, ctx.robot_id) and post is not None
                             else [])
        return {"target": TARGET_ROLE.bit, "see_object": seen,
                "know_location": self.robots_see(),
                "all_see": ctx.all_see(), "guard": guard == ctx.robot_id,
                "posted": self.posted(),
                "mode_search": ctx.mode == "search", "mode_sentry": ctx.mode == "sentry",
                "mode_stalker": ctx.mode == "stalker"}

    def functions(self) -> dict[str, Callable[..., BindTo | None]]:
        return {"next_unsearched_location": self.next_unsearched_location,
                "exit_post": self.exit_post,
                "trapping_path": self.trapping_path, "trap_post": self.trap_post}

    def primitives(self) -> dict[str, Callable[..., None]]:
        return {"look_out": self.look_out, "announce_taunt": self.announce_taunt,
                "announce_capture": self.announce_capture,
                "set_mode_guard": lambda: self._set_mode("guard"),
                "set_mode_sentry": lambda: self._set_mode("sentry"),
                "set_mode_stalker": lambda: self._set_mode("stalker"),
                "set_mode_trap": lambda: self._set_mode("trap")}

    def _set_mode(self, mode: str) -> None:
        if self.ctx.mode != mode:
            self.ctx.mode = mode
            self._taunt = ""  # a new mode speaks at once

    def robots_see(self) -> int:
        """know-location for a target that moves: the roles whose object some live robot
        sees now. (The console's memory of where it was, which serves find, is only where
        it was.)"""
        ctx = self.ctx
        out = ctx.sees
        for robot in ctx.view.alive - {ctx.robot_id}:
            out |= ctx.view.sees.get(robot, 0)
        return out

    # -- the exit guard -------------------------------------------------------------------------
    def guard_id(self) -> int | None:
        """The robot that holds the exit: the live robot with the lowest id that says where
        it stands (two live robots at least: a lone robot searches). A rebooted teammate
        finding where it is holds nothing: counted the guard, it left the exit open and its
        corridors unsearched for the 107 s it took to localize (loop-25-s750022501,
        escaped); its teammate holds the exit meanwhile, and hands it back once it has
        localized. Every robot computes it alike from who is alive and placed, and it
        changes only when that does (a guard that crashes is replaced)."""
        ctx = self.ctx
        if not ctx.map.exit or len(ctx.view.alive) < 2:
            return None
        return min(ctx.view.placed() if self.lost_hold_nothing else ctx.view.alive)

    def stop(self) -> None:
        self.ctx.pilot.keep_clear([])
        super().stop()

    def _exit(self) -> int | None:
        exit_ = self.ctx.map.exit
        return self.ctx.map.index.get(exit_) if exit_ else None

    def _post(self) -> int | None:
        return guard_post(self.ctx.map)

    def look_out(self) -> None:
        """At its post, the guard looks down each of the exit's corridors in turn, for
        ``LOOK_S`` each (its camera sees 60 degrees, and the intruder may come by any)."""
        ctx = self.ctx
        pilot = ctx.pilot
        if ctx.here != self._post() or pilot.phase not in ("idle", "arrived") \
                or ctx.now - self._looked < LOOK_S:
            return
        if ctx.sees & TARGET_ROLE.bit:
            self._looked = ctx.now  # it is in view: keep looking at it
            return
        outlets = ctx.map.outlets(ctx.here)
        if not outlets:
            return
        self._outlet = (self._outlet + 1) % len(outlets)
        self._looked = ctx.now
        pilot.face(outlets[self._outlet])

    def guard(self) -> bool:
        return self.guard_id() == self.ctx.robot_id

    def exit_post(self) -> BindTo | None:
        """The guard's goal: its post, or the far end of a trap (``_sally_route``)."""
        route = self._sally_route()
        if route:
            return self.ctx.bind_places(route)
        post = self._post()
        return self.ctx.bind_places([post]) if post is not None else None

    def _sally_route(self) -> list[int]:
        """Where the exit is on a loop (an office grid) the intruder circles a loop ahead of
        a lone chaser for ever (5 of 13 capture failures): when it has stood
        ``SALLY_STILL_S`` in one corridor with the chaser at one end, the guard takes the
        other end by a way round that passes neither, if that is within ``SALLY_M`` of the
        post. The corridor is then shut both ways, and so is the exit. The guard goes back
        to its post as soon as the intruder is seen anywhere else, or not seen for
        ``SALLY_HOLD_S`` (a guard that followed it from corridor to corridor let it out)."""
        ctx = self.ctx
        now = ctx.now
        where = ctx.location(TARGET_ROLE) if self.robots_see() & TARGET_ROLE.bit else None
        if where is not None:
            if frozenset(where) != self._still_in:
                if self._sally is not None:
                    log.info("robot %d: guard back to its post (the intruder seen in %s-%s)",
                             ctx.robot_id, ctx.map.names[where[0]], ctx.map.names[where[1]])
                self._still_in, self._still_since, self._sally = frozenset(where), now, None
            self._sally_seen = now
            if self._sally is None and now - self._still_since >= SALLY_STILL_S:
                self._sally = self._sally_end(where)
                if self._sally is not None:  # the one move that takes the guard off its post
                    names = ctx.map.names
                    log.info("robot %d: guard sallies to %s, the far end of %s-%s, by %s",
                             ctx.robot_id, names[self._sally[0]], names[where[0]],
                             names[where[1]], " -> ".join(names[n] for n in self._sally[1])
                             or "where it stands")
        elif now - self._sally_seen > SALLY_HOLD_S:
            if self._sally is not None:
                log.info("robot %d: guard back to its post (the intruder unseen %.0f s)",
                         ctx.robot_id, now - self._sally_seen)
            self._sally, self._still_in = None, None
        if self._sally is None:
            return []
        goal, route = self._sally
        if ctx.here in route:
            route = route[route.index(ctx.here) + 1:]
        return route or [goal]

    def _sally_end(self, where: tuple[int, int]) -> tuple[int, list[int]] | None:
        """(far end, route there) of the intruder's corridor from the end a chaser holds."""
        ctx = self.ctx
        post = self._post()
        if post is None or post in where:
            return None  # the post is one end already (a chaser standing at it would
            # follow the guard out, and the exit with them: loop-8-s50001531, escaped)
        for held, free in (where, where[::-1]):
            if not self._chaser_at(held):
                continue
            if free == ctx.here:
                return free, []
            path = self._sally_path(post, held, free)
            if path and not self._drives_at_it(path + [held]):
                return free, path[1:]
        return None

    def _drives_at_it(self, way: list[int]) -> bool:
        """Whether the sally ``way`` (post, ..., free end, held end) would drive at the
        intruder: the guard sees it down the way's first corridor, and the way does not go
        straight on from there into the trap. Seen down that corridor, the intruder is on
        the guard's way, not in the corridor round the corner the team puts it in (it
        stood at the junction itself, 0.6 m into the exit's corridor, and the guard's own
        estimate named the side corridor); driven at, it ran, and came round to the exit
        behind the guard (office-22-s1130033900 and office-18-s1130033924 at seed)."""
        ctx = self.ctx
        if not ctx.sees & TARGET_ROLE.bit:
            return False
        tmap = ctx.map
        first = tmap.heading(way[0], way[1])
        facing = math.degrees(ctx.pilot.reckoner.heading)
        if abs(angle_diff(first, facing)) > ctx.pilot.geometry.hfov_deg / 2:
            return False  # what it sees is not down that corridor
        # Map headings snap to 45 degrees: straight on is the same heading.
        return any(tmap.heading(a, b) != first for a, b in zip(way[1:], way[2:], strict=False))

    def _sally_path(self, post: int, held: int, free: int) -> list[int]:
        """The guard's way from its post to ``free`` that passes neither ``held`` nor the
        corridor between them, if it is within ``SALLY_M``; else empty."""
        tmap = self.ctx.map
        path = trapping_path(tmap, post, free, frozenset({held}))
        length = sum(tmap.distance(p, q) for p, q in zip(path, path[1:], strict=False))
        return path if path and length <= SALLY_M else []

    def _guard_can_close(self, where: tuple[int, int]) -> bool:
        """Whether, with this robot holding the near end of the intruder's corridor, the
        guard would sally to its far end (``_sally_route``): it can, and it has left its
        post or has had less than ``HOLD_S`` to (robots that place an intruder standing at
        a junction in different corridors of it disagree on the trap, and a chaser held
        its end for 240 s while the guard saw no trap to shut: office-21-s70002130)."""
        ctx = self.ctx
        post, guard = self._post(), self.guard_id()
        near, far = where
        if guard in (None, ctx.robot_id) or post is None or post in where \
                or not self._sally_path(post, near, far):
            self._hold = None
            return False
        if self._hold is None or self._hold[0] != frozenset(where):
            self._hold = (frozenset(where), ctx.now)
        left_post = ctx.view.places.get(guard, (post, post)) != (post, post)
        return left_post or ctx.now - self._hold[1] < HOLD_S

    def _chaser_at(self, end: int) -> bool:
        """Whether a live teammate stands at landmark ``end``."""
        ctx = self.ctx
        return any(place == (end, end) for robot, place in ctx.view.places.items()
                   if robot != ctx.robot_id and robot in ctx.view.alive)

    def next_unsearched_location(self) -> BindTo | None:
        """Search the map, leaving the guard out of the division, and the corridors at its
        post, which it looks down (searching them, a robot drove up to the guard, was
        blocked by it, and went back and forth for 150 s); a map searched through is
        searched again (the intruder moves)."""
        ctx = self.ctx
        guard = self.guard_id()
        post = self._post()
        view = ctx.view
        watched: frozenset[frozenset[int]] = frozenset()
        if guard is not None and guard != ctx.robot_id:
            view = dataclasses.replace(view, alive=view.alive - {guard},
                                       places={r: p for r, p in view.places.items()
                                               if r != guard})
            if post is not None:
                watched = frozenset(frozenset((post, n)) for n in ctx.map.neighbours(post))
        goal = ctx.search.next_location(view, ctx.here, watched)
        if goal is None:  # all searched, and it moves: patrol to the far side of the map
            far = ctx.search.dist[ctx.here]
            goal = max(range(len(far)), key=lambda i: (float(far[i]), -i))
        return ctx.bind_places([goal])

    # -- the stalker ----------------------------------------------------------------------------
    def trapping_path(self, r: Role) -> BindTo | None:
        """Round the teammate at the near end of the intruder's corridor to its far end,
        then down the corridor towards the teammate (seed 7.3.4); with nobody seeing the
        intruder now, its trail (``_follow_trail``)."""
        ctx = self.ctx
        where = ctx.location(r)
        if where is None:  # seen, never placed (a glimpse while turning): no trail at all
            if self.placeless_searches:
                self._set_mode("search")
            return None
        if not self.robots_see() & r.bit:
            return self._told("trail", where, self._follow_trail(where))
        self._trail = None
        near, far = where
        here = ctx.here
        if here == far:
            return self._told("trap", where, ctx.bind_places([near]))
        path = self._round(near, far)
        legs = path[1:] if path else [far]
        return self._told("trap", where, ctx.bind_places([*legs, near]))

    def _told(self, why: str, where: tuple[int, int], bound: BindTo | None) -> BindTo | None:
        """Log the stalker's path when it changes (a person following a run wants to know
        which way it goes and why)."""
        said = (why, where, bound.items if bound is not None else None)
        if said != self._said_path:
            self._said_path = said
            names = self.ctx.map.names
            log.info("robot %d: stalker %s, intruder in %s-%s: %s", self.ctx.robot_id,
                     "follows its trail" if why == "trail" else "closes the trap",
                     names[where[0]], names[where[1]],
                     " -> ".join(map(str, bound.items)) if bound is not None else "trail cold")
        return bound

    def _follow_trail(self, where: tuple[int, int]) -> BindTo | None:
        """Nobody sees the intruder: it went on from where it was last seen, away from the
        robot that saw it and on for the exit (or, with no way there but past the robot,
        into the pocket beyond). Follow: to the far end of that corridor (round the near
        end where there is a way), then that way. At the end of the trail with no sight
        of it, the trail is cold: search again."""
        ctx = self.ctx
        near, far = where
        here = ctx.here
        if self._trail != where:
            self._trail, self._trail_from = where, here
            self._trail_path = self._trail_landmarks(near, far)
        if here != self._trail_from and here in self._trail_path:
            # Progress, one arrival at a time: a trail round a loop passes some landmarks
            # twice (round to the far end, then on into the pocket), and its last one may be
            # on the way (loop-14-s1220036619 at seed: cold at the deepest landmark, 35 m
            # before the far end, with the intruder standing there).
            self._trail_path = self._trail_path[self._trail_path.index(here) + 1:]
            self._trail_from = here
        path = self._trail_path
        if not path or (path == [here] and ctx.at_landmark):  # at its end (or where it began)
            self._trail = None
            ctx.last_known.pop(int(TARGET_ROLE), None)
            self._set_mode("search")
            return None
        return ctx.bind_places(path)

    def _trail_landmarks(self, near: int, far: int) -> list[int]:
        ctx = self.ctx
        here = ctx.here
        path = [far] if here == far else (self._round(near, far) or [here, far])
        exit_ = self._exit()
        if exit_ is not None and exit_ != far:
            onward = trapping_path(ctx.map, far, exit_, frozenset({near}))
            if not onward:  # it cannot have passed this side: it went on into the pocket
                onward = self._into_pocket(far, near)
            elif self.guard_id() is not None:  # up to the guard, who holds its post itself
                post = self._post()
                onward = onward[:onward.index(post)] if post in onward else onward[:-1]
            path = path + onward[1:]
        return path[1:] if path and path[0] == here and len(path) > 1 else path

    def _into_pocket(self, far: int, near: int) -> list[int]:
        """From ``far`` to the deepest landmark of the pocket beyond it (what ``far``
        reaches without passing ``near``): the intruder backed away into it, round a
        bend out of sight, not past the robot (it used to be trailed back to the exit)."""
        ctx = self.ctx
        pocket, frontier = {far}, [far]
        while frontier:
            node = frontier.pop()
            for n in ctx.map.neighbours(node):
                if n != near and n not in pocket:
                    pocket.add(n)
                    frontier.append(n)
        deepest = max(pocket, key=lambda n: (float(ctx.search.dist[far][n]), -n))
        return trapping_path(ctx.map, far, deepest, frozenset({near})) or [far]

    def _round(self, near: int, far: int) -> list[int]:
        """From here to ``far`` without passing the intruder between ``near`` and ``far``:
        round ``near`` (seed 7.3.4), or, standing at ``near``, out by another corridor and
        round. Empty when there is no way round."""
        ctx = self.ctx
        here = ctx.here
        if here != near:
            return trapping_path(ctx.map, here, far, frozenset({near}))
        ways = [[near, *trapping_path(ctx.map, n, far, frozenset({near}))]
                for n in ctx.map.neighbours(near) if n != far]
        ways = [w for w in ways if len(w) > 1]
        return min(ways, key=lambda w: (sum(ctx.map.distance(a, b) for a, b in
                                            zip(w, w[1:], strict=False)), w), default=[])

    # -- the trap -------------------------------------------------------------------------------
    def posted(self) -> bool:
        """Whether this robot's place in a trap is a landmark (``trap_post``): the guard's,
        or the far end of the intruder's corridor when a teammate holds this side and there
        is a way round to it, or this side when the guard can close the far end
        (``_guard_can_close``: driven at, the intruder backed out past the guard's way in
        before it came); else it closes in on the intruder itself (which backs away,
        into what is left of its pocket: a robot that stopped at the corridor's end left it
        20 m and more, and one sent "past" an intruder with no way round stood behind the
        guard for minutes)."""
        if self.guard():
            return True
        where = self.ctx.location(TARGET_ROLE)
        if where is None:
            return False
        near, far = where
        if not self._held_by_teammate(near):
            return self._guard_can_close(where)  # hold the near end for the guard
        return self.ctx.here == far or bool(self._round(near, far))

    def trap_post(self, r: Role) -> BindTo | None:
        """The end of the intruder's corridor on this robot's side: the nearer end of what it
        sees itself, else of what the team reports; its far end when a teammate with a
        lower id (or the guard) stands at or makes for that end already, reached round by
        the corridors where there is a way (else straight on, past the intruder). The
        guard's post stays the exit (3 of 40 runs escaped while a guard closed in)."""
        ctx = self.ctx
        if self.guard():
            return self.exit_post()  # the guard never opens the exit: the others close in
        where = ctx.location(r)
        if where is None:
            return None
        near, far = where
        if not self._held_by_teammate(near):
            return ctx.bind_places([near])
        if ctx.here == far:
            return ctx.bind_places([far])
        path = self._round(near, far)  # there is one: ``posted``
        return ctx.bind_places(path[1:] if len(path) > 1 else [far])

    def _held_by_teammate(self, end: int) -> bool:
        ctx = self.ctx
        guard = self.guard_id()
        if guard == ctx.robot_id:
            return False  # the guard keeps its side
        for robot, (src, dst) in ctx.view.places.items():
            if robot == ctx.robot_id or robot not in ctx.view.alive:
                continue
            if end in (src, dst) and (robot < ctx.robot_id or robot == guard):
                return True
        return False

    # -- speech ---------------------------------------------------------------------------------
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


def guard_post(tmap: TopoMap) -> int | None:
    """Where the guard stands: the exit, or, where the exit is a dead end off a junction,
    that junction. It shuts the exit as well and splits the floor besides: on a small
    office floor a 21.6 m loop behind the exit's one corridor was longer than any trap's
    pocket while the guard stood at the exit."""
    exit_ = tmap.index.get(tmap.exit) if tmap.exit else None
    if exit_ is None:
        return None
    way_in = tmap.neighbours(exit_)
    if len(way_in) == 1 and len(tmap.neighbours(way_in[0])) >= 3:
        return way_in[0]
    return exit_
