"""Arrivals: what starts one on a leg, what refuses it, and the record of one committed.

An arrival starts when ``landmark?`` rises (once the robot has left the last landmark and
``landmark?`` has been false since, so a long opening is one arrival), when the robot has
dead-reckoned the length of a corridor whose next landmark cannot be seen from this
direction, or when the robot has stopped at a wall (once down the leg: short of that, the
leg is blocked, as it is before the robot has driven ``leave_distance``). Stopped at
something the camera sees past (a ball, a bin, a person: ``hivemind.perception.sees_past``),
the robot is at an obstacle, not a wall: no arrival starts there (``_obstacle_wait`` waits
for it, then gives way). One the localizer finds implausible (no landmark ahead near where
the robot is) is refused: an obstacle it cannot pass is no wall. A refused ``landmark?``
that never falls arms the arrival once a landmark is plausible ahead (the opening ran on
into it). A commit the localizer doubts (the map and the motion make it implausible:
``hivemind.places._doubt``) is no arrival: the robot drives on down the leg from the last
trusted landmark, and the leg's next commit is judged the same way. Only independent
evidence overrides a doubt: the robot drove on from where the leg's commit was doubted (by
the doubt's base allowance, so it is a different place, not the same look again) and stands
where it cannot drive on (a wall: no other arrival can come on this leg); that commit is
believed whatever its figures. Doubted again where it was doubted and unable to drive on
(``stuck_doubting``), the robot believes neither: it goes back to the last trusted
landmark, the one place it knows, and plans from there (``GiveWay.home``). Believing the
same stop's second commit re-admitted a false commit at the same wrong place.

Going home is the answer once per corridor: the robot drove the leg again from a landmark
it trusts, a fresh dead reckoning, and stopped at the same wall where the leg's commit is
doubted again. That is independent evidence, so the commit at a wall on a corridor it went
home from before is believed (``home_once``); without the limit the robot went home and
back for ever.

What stays is no passerby. Stood at an obstacle at the same place (the same corridor,
within ``SAME_PLACE_M`` of dead reckoning: one back-off's length and a little) for three
waits in all (``STAYS_S``: the waits, give-ways and rejoins in between, and a stop that
flickers on and off, do not restart the count), the robot takes the thing as it is
(``obstacle_stays``): where the map puts a landmark just ahead, the stop is a wall arrival
there, judged like any other (the obstacle rule's "sees past" is fooled by a bare wall at
seed's noise: wait, give way, rejoin for 120 s with nobody within 5 m; a side wall beside
a spur's mouth, dev seed 7803, L-19: 170 s); elsewhere the leg is blocked, and the route
goes round it where it can. A person steps aside within the first wait.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .. import events
from ..perception import Depth, Features, sees_past
from ..places import Walls
from ._follow import FollowCorridor, front_distance
from ._leg import Leg
from ._obstacle_wait import WAIT_S
from ._position import Fix, Position
from ._sensed import Sensed
from ._vision import Vision

FloatArray = npt.NDArray[np.float64]

LEG_BLOCKED_S = 3.0  # stopped this long before it has left its landmark: the way is blocked
WALL_GIVE_UP_S = 3.0  # arrivals at a wall refused this long: take the likeliest landmark
STALL_S = 8.0  # s driving with no headway: held where it is, whatever follow-corridor says
STALL_M = 0.3  # m of headway that counts (turning to and fro in place moves it less)
STAYS_S = 3 * WAIT_S  # s stood at an obstacle at the same place: what is there stays ...
SAME_PLACE_M = 1.0  # ... within this of it (a back-off: GIVE_WAY_S at GIVE_WAY_SPEED, 0.75 m)


@dataclass(frozen=True)
class Arrival:
    """A committed arrival: where the robot decided it is."""

    t: float
    landmark: int
    probability: float
    came_from: int
    heading: float  # deg
    seen: Walls
    displacement: tuple[float, float]
    cause: str  # "landmark?", "dead-reckoned", "wall"
    # The leg from ``came_from`` never fitted the map (a commit on it was doubted, and this
    # one, believed as independent evidence at a wall, is implausible too): the commit to
    # ``came_from`` was wrong, and what it marked is taken back (``TeamSearch.retract``).
    contradicts: bool = False


OBSTACLE = "obstacle"  # ``ArrivalWatch.driving``: stopped at a thing the camera sees past


@dataclass
class ObstacleStop:
    """Where (the corridor, dead-reckoned) the robot stood at an obstacle, and how long."""

    corridor: tuple[int, int | None]
    at: FloatArray
    seconds: float = 0.0


class WallStop:
    """How long the robot has been held stopped at what is ahead: by follow-corridor, or by
    the thing itself (``stalled``)."""

    def __init__(self) -> None:
        self.since: float | None = None
        self.stalls = True  # no headway for STALL_S is a stop too (tests: off)
        self._headway: tuple[float, FloatArray] | None = None  # when and where it last made
        self._last_t: float | None = None  # headway, and when it was last asked

    def new_leg(self) -> None:
        self._headway = None

    def stalled(self, t: float, k: FloatArray) -> bool:
        """Driven for ``STALL_S`` without ``STALL_M`` of headway: something holds the robot
        where it is whatever follow-corridor says (at seed, wedged against a recycling bin
        beside a diagonal corridor, turning to and fro, it stood silent for 140 s:
        random-17-s1080032405). A cycle not asked (another phase) starts the count again."""
        asked, self._last_t = self._last_t, t
        if self._headway is None or asked is None or t - asked > 0.5 \
                or float(np.hypot(*(k - self._headway[1]))) > STALL_M:
            self._headway = (t, k.copy())
            return False
        return self.stalls and t - self._headway[0] >= STALL_S

    def held(self, follow: FollowCorridor, depth: Depth | None, s: Sensed, hold: float,
             k: FloatArray) -> bool:
        """Stopped (by follow-corridor, and in fact, or stalled) for ``hold`` seconds now."""
        stalled = self.stalled(s.t, k)  # asked every cycle: its count runs through holds
        blocked = (follow.translation(depth, s.sonar) < 0.02 and abs(s.velocity[0]) < 0.02
                   or stalled)
        if not blocked:
            self.since = None
            return False
        if self.since is None:
            self.since = s.t
        return s.t - self.since >= hold

    def stuck(self, t: float, wall_stop_time: float) -> bool:
        """Held at a wall where no landmark should be for ``WALL_GIVE_UP_S`` past the wall
        stop (a refusal leaves the stop's clock running): dead reckoning has drifted past
        one; take the likeliest rather than push at the wall for ever."""
        return self.since is not None and t - self.since >= wall_stop_time + WALL_GIVE_UP_S


class ArrivalWatch:
    """Driving a leg: whether an arrival starts (armed once ``landmark?`` has fallen),
    whether the localizer takes it, and how many it refused."""

    def __init__(self, position: Position, follow: FollowCorridor, vision: Vision,
                 leave_distance: float, wall_stop_time: float) -> None:
        self.position = position
        self.follow = follow
        self.vision = vision
        self.leave_distance = leave_distance  # m from the last landmark before one can start
        self.wall_stop_time = wall_stop_time  # s stopped at a wall before it is an arrival
        self.wall_stop = WallStop()
        self.armed = False
        self.lost = False  # the robot does not know where it is: the map's lengths do not hold
        self.refused = 0
        self.obstacles = True  # tell an obstacle from a wall where it stops (tests: off)
        g = vision.geometry
        self._bearings = np.array([g.bearing_of_column(c) for c in range(g.width)])
        self.doubts: list[tuple[float, int]] = []  # (t, landmark) of each doubted commit
        self._doubted_at: FloatArray | None = None  # k where this leg's first doubt was
        self.stuck_doubting = False  # the last commit: doubted again there, no way on
        self.independent = True  # only a commit elsewhere overrides a doubt (tests: off)
        self._refused_opening = False  # landmark? refused as too early and not fallen since
        self._homed: set[tuple[int, int | None]] = set()  # corridors it went home from (stuck)
        self.home_once = True  # ... and believes the wall's commit there next time (tests)
        self._obstacle_stops: list[ObstacleStop] = []  # where it stood at obstacles, how long
        self._obstacle_t: float | None = None  # the last cycle's time, if it stood at one
        self.obstacle_stays = True  # STAYS_S at the same thing takes it as it is (tests: off)

    def new_leg(self) -> None:
        self._refused_opening = False
        self._doubted_at = None
        self.wall_stop.new_leg()

    def driving(self, s: Sensed, f: Features, leg: Leg) -> str | None:
        """One cycle down ``leg``: the cause of an arrival that starts now ("landmark?",
        "dead-reckoned", "wall"); "blocked" when the robot has stood at what is ahead for
        ``LEG_BLOCKED_S`` before it has left its landmark; ``OBSTACLE`` while it stands at
        a thing it sees past; else None."""
        k = self.position.reckoner.displacement
        last_t, self._obstacle_t = self._obstacle_t, None
        if not self.lost and leg.follow_taken_corridor(k):
            self.armed = False
        if not f.landmark or self._refused_opening and self._opening_ran_on(leg):
            self.armed = True
        if self.armed:
            self._refused_opening = False
        if self.position.reckoner.since_anchor < self.leave_distance:
            return "blocked" if self.at_wall(s, LEG_BLOCKED_S) else None
        if self.armed and f.landmark:
            return "landmark?"
        if not self.lost and leg.reckoned_to_end(k):
            return "dead-reckoned"
        if not self.at_wall(s):
            return None
        if self.obstacle_ahead(s, leg):
            self._obstacle_t = s.t
            return self._stood_at_obstacle(leg, k, s.t - last_t if last_t is not None else 0.0)
        # Given way (backed off, stepped aside) and stopped again short of leaving the
        # landmark along the leg: the leg is blocked there, it has not arrived anywhere.
        return "blocked" if self.obstacles and leg.along(k) < self.leave_distance else "wall"

    def _stood_at_obstacle(self, leg: Leg, k: FloatArray, dt: float) -> str:
        """``dt`` s more at an obstacle at ``k``: ``OBSTACLE`` (wait, give way), until the
        robot has stood ``STAYS_S`` at the same place: then "wall" where the map puts a
        landmark just ahead, else "blocked"."""
        corridor = corridor_of(leg)
        stop = next((p for p in self._obstacle_stops if p.corridor == corridor
                     and float(np.hypot(*(p.at - k))) < SAME_PLACE_M), None)
        if stop is None:
            stop = ObstacleStop(corridor, k.copy())
            self._obstacle_stops.append(stop)
        stop.seconds += dt
        if not self.obstacle_stays or stop.seconds < STAYS_S:
            return OBSTACLE
        stop.seconds = 0.0  # taken as it is: a later stop there counts afresh
        wall = self.lost or self.position.localizer.ahead(k, leg.heading) is not None
        events.emit("obstacle", state="stays", taken_for="wall" if wall else "blocked")
        return "wall" if wall else "blocked"

    def obstacle_ahead(self, s: Sensed, leg: Leg) -> bool:
        """What the robot stands at is an obstacle, not the corridor's end: past it, the
        camera still sees down the corridor (a wall across it would hide all that)."""
        depth = self.vision.depth
        if not self.obstacles or depth is None:
            return False
        yaw = math.remainder(self.position.reckoner.heading - math.radians(leg.heading),
                             2 * math.pi)
        cos_d, sin_d = math.cos(yaw), math.sin(yaw)
        xc = depth.x * cos_d - depth.y * sin_d
        yc = depth.x * sin_d + depth.y * cos_d
        d = min(depth.centre, front_distance(s.sonar))
        return sees_past(xc, yc, depth.blocked, self._bearings + yaw, d, leg.half_width())

    def _opening_ran_on(self, leg: Leg) -> bool:
        """The opening refused as too early ran on into the landmark the robot is making for
        (a short leg between two openings, a teammate alongside): without this the robot
        drove through it, its arrival never armed. Not while passing something: centring
        would steer back into it."""
        return self.follow.arbiter.winner != "pass-obstacle" and \
            self.position.localizer.plausible(self.position.reckoner.displacement, leg.heading)

    def at_wall(self, s: Sensed, hold: float | None = None) -> bool:
        """Stopped at what is ahead for ``hold`` (the wall stop time) seconds."""
        return self.wall_stop.held(self.follow, self.vision.depth, s,
                                   self.wall_stop_time if hold is None else hold,
                                   self.position.reckoner.displacement)

    def candidate(self, cause: str, s: Sensed, leg: Leg) -> int | None:
        """The landmark an arrival that ``cause`` started centres on: the one the localizer
        puts ahead near where the robot is; None if there is none (refused), unless it was
        dead-reckoned or has been stuck at a wall (then the likeliest)."""
        k = self.position.reckoner.displacement
        localizer = self.position.localizer
        ahead = localizer.ahead(k, leg.heading)
        stuck = cause == "wall" and self.wall_stop.stuck(s.t, self.wall_stop_time)
        if ahead is None and cause != "dead-reckoned" and not stuck:
            self.refused += 1
            self.armed = False
            self._refused_opening = cause == "landmark?"
            events.emit("arrival_refused", cause=cause,
                        leg_from=self.position.map.names[leg.start], heading=leg.heading)
            return None
        return ahead if ahead is not None else int(np.argmax(localizer.predict(k)))

    def commit(self, s: Sensed, f: Features, leg: Leg, cause: str,
               fix: Fix | None = None) -> Arrival | None:
        """Localize at the centre with the delayed detectors' readings there, commit to the
        most probable landmark, and restart dead reckoning from it; None when the commit
        is doubted (the place is unmoved; the ``doubted`` event says why). ``fix``: where
        the sonar put the robot along the leg (``Position.arrive``)."""
        seen = seen_walls(f)
        k = self.position.reckoner.displacement.copy()
        overrides = self.overrides_doubt(s, k) or self._homed_before(s, leg)
        loc, k = self.position.arrive(leg.heading, seen, may_doubt=not overrides, fix=fix)
        self.armed = False
        figures = vars(loc.doubt) if loc.doubt is not None else {}
        doubted_leg = self._doubted_at is not None
        self.stuck_doubting = False
        if loc.doubted:
            self.doubts.append((s.t, loc.landmark))
            self.stuck_doubting = doubted_leg and self.independent and self.cannot_drive_on(s)
            if self.stuck_doubting:
                self._homed.add(corridor_of(leg))
            if not doubted_leg:
                self._doubted_at = k
            events.emit("doubted", at=self.position.map.names[loc.landmark],
                        p=round(float(loc.probability), 3), cause=cause,
                        again=doubted_leg, stuck=self.stuck_doubting,
                        **{name: value for name, value in figures.items() if name != "enabled"})
            return None
        contradicts = doubted_leg and loc.doubt is not None and loc.doubt.doubted
        self._obstacle_stops.clear()  # dead reckoning starts again from this landmark
        events.emit("arrived", at=self.position.map.names[loc.landmark],
                    p=round(float(loc.probability), 3), cause=cause,
                    residual_m=figures.get("residual_m"), limit_m=figures.get("limit_m"),
                    score=figures.get("score"), contradicts=contradicts)
        return Arrival(s.t, loc.landmark, loc.probability, leg.start, leg.heading, seen,
                       (float(k[0]), float(k[1])), cause, contradicts)

    def _homed_before(self, s: Sensed, leg: Leg) -> bool:
        """Stopped at a wall on a corridor the robot went home from (``home_once``)."""
        return self.home_once and corridor_of(leg) in self._homed and self.cannot_drive_on(s)

    def overrides_doubt(self, s: Sensed, k: FloatArray) -> bool:
        """A commit now is believed whatever its doubt: it is the leg's evidence after a
        doubt, independent of that one (the robot drove on from the doubted place by the
        doubt's base allowance) and final (it cannot drive on: no other arrival can come).
        ``independent=False``: any commit after a doubt on the leg (the old rule)."""
        if self._doubted_at is None:
            return False
        if not self.independent:
            return True
        moved = float(np.hypot(*(k - self._doubted_at)))
        base = self.position.localizer.config.doubt.base_m
        return moved >= base and self.cannot_drive_on(s)

    def cannot_drive_on(self, s: Sensed) -> bool:
        """Follow-corridor holds the robot where it stands: something is right ahead."""
        return self.follow.translation(self.vision.depth, s.sonar) < 0.02


def corridor_of(leg: Leg) -> tuple[int, int | None]:
    """The corridor ``leg`` runs down, this way: (from, to; None at a dead end). The other
    way it ends at another wall."""
    return (leg.start, leg.far_end())


def seen_walls(f: Features) -> Walls:
    """The walls the delayed detectors (and the front sonar) saw where the robot is."""
    d = f.delayed
    return Walls(ahead=bool(d.ahead) or f.sonar_ahead,
                 left=d.left is not False, right=d.right is not False)
