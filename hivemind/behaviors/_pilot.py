"""The pilot: perception, localization and landmark-to-landmark driving in one cycle.

Theory of operation
===================

Each control cycle (10 Hz) the pilot takes what the devices gave it
(``Sensed``, ``_sensed``: a camera frame, the base's odometry pose and measured velocity,
the sonar ranges) and returns the motor command. In order:

1. dead reckoning (``_position``): the odometry increment drives the heading filter and
   the displacement since the last landmark;
2. perception (``_vision``): the Polly depth map, the colour trackers;
3. while driving down a corridor, the vanishing point corrects the heading
   (``_heading``; the corridor's direction comes from the map);
4. the landmark signals (delayed wall detectors, ``corridor?``, ``landmark?``:
   ``hivemind.perception.LandmarkSignals``);
5. the trip (``goto-landmark``), a small state machine, here (``Pilot._trip``), on the
   leg it drives (``_leg``) and the route it follows (``_route``):

   ``turning``
       turn-to the lookup table's heading for (current landmark, destination);
       then the detectors' delay lines are cleared and the robot drives.
   ``driving``
       follow-corridor. An *arrival* (``_arrival``) starts when ``landmark?`` rises (once
       the robot has left the last landmark and ``landmark?`` has been false since,
       so a long opening is one arrival), when the robot has dead-reckoned the length of a
       corridor whose next landmark cannot be seen from this direction (it looks like a
       corridor: the map says so), or when the robot has stopped at a wall.
       Stopped at something the camera sees past (a ball, a bin, a person), no arrival
       starts: the robot waits, then backs off and tries again (``_obstacle_wait``).
       An arrival that the localizer finds implausible (no landmark ahead near
       where the robot is) is refused: an obstacle it cannot pass is no wall. A
       refused ``landmark?`` that never falls arms the arrival once a landmark is
       plausible ahead (the opening ran on into it).
   ``backing``, ``turning-aside``, ``stepping-aside``
       giving way (``_give_way``): a leg blocked before the robot has left its landmark,
       with no way round, backs off a little, or with a wall close behind steps aside;
       then the leg again.
   ``centring``
       (``_centring``, with the side sonars' openings from ``_sides``) the detectors fire
       a little before the landmark's centre (a diagonal corridor opens the wall 2 m
       early); the robot drives on to where the motion model puts the centre (or, with a
       wall ahead, to where the front sonar puts it), then localizes: ``b = eta (b M') V``
       with the delayed detectors' readings there, and commits to the most probable
       landmark. It brakes for that point at a steady ``CENTRING_DECEL`` (for a wall or a
       teammate ahead too, to follow-corridor's stopping distance), not at a speed
       in proportion to the way left, which crept the last half metre.
       Dead reckoning restarts from it; the next heading comes from the table.

6. behaviors under priority arbitration (``Pilot._behaviors``; an approach held back
   as ``_approach_hold`` says): unwedge > turn-to > approach > follow-corridor (Figure
   7.14's order as this implementation reads it: the escape reflex first, a ballistic
   turn never interrupted by driving).

The pilot reads no clock: ``Sensed.t`` is the cycle's time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .. import events
from ..control import STOP, Behavior, MethodStep, PriorityArbiter, behavior
from ..perception import (
    DEFAULT_COLOURS,
    DEFAULT_FLOOR,
    CameraGeometry,
    ColourModel,
    Depth,
    FeatureConfig,
    Features,
    FloorModel,
    LandmarkSignals,
)
from ..places import (
    CalibrationConfig,
    LocalizerConfig,
    RelocalizeConfig,
    TopoMap,
    Walls,
    angle_diff,
)
from ..roles import PoolRegistry, RoleLike
from ._approach_hold import ApproachHold
from ._arrival import OBSTACLE, Arrival, ArrivalWatch, seen_walls
from ._basic import ApproachConfig, TurnTo, Unwedge, approach
from ._centring import Centring, braking_speed
from ._follow import FollowConfig, FollowCorridor, front_distance
from ._give_way import GiveWay
from ._heading import correct_heading
from ._leg import Leg
from ._lost import CHECKED_STRETCH_M, Lost, corridor_axis, seen_text, sonar_checked
from ._obstacle_wait import ObstacleWait
from ._position import Position
from ._route import Route
from ._sensed import Sensed
from ._vision import Vision


@dataclass
class PilotConfig:
    features: FeatureConfig = field(default_factory=FeatureConfig)
    follow: FollowConfig = field(default_factory=FollowConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    relocalize: RelocalizeConfig = field(default_factory=RelocalizeConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    leave_distance: float = 1.0  # m from the last landmark before an arrival can start
    centring_speed: float = 0.4  # m/s
    max_centring: float = 2.6  # m an arrival may still have to go to the centre
    wall_stop_time: float = 1.0  # s stopped at a wall before it counts as an arrival
    straight_through_deg: float = 10.0  # turns smaller than this do not stop the robot
    vp_correction: bool = True
    approach_vp_correction: bool = True  # closing in on a target, by the corridor it is in
    one_wall_vp_correction: bool = True  # by one wall's vanishing point too (tests: off)


class Pilot:
    """Drives landmark to landmark (``goto``), one ``cycle`` of sensor readings at a time."""

    BEHAVIORS = ("give-way", "unwedge", "turn-to", "approach", "follow-corridor")
    ON_THE_SPOT = ("turning", "facing")  # phases turning in place at a landmark
    AT_LANDMARK = ("idle", "arrived", *ON_THE_SPOT)  # phases at a landmark, not on a leg
    ON_A_LEG = ("driving", "centring")  # phases driving down a corridor

    def __init__(self, tmap: TopoMap, geometry: CameraGeometry, start: int | str | None,
                 heading_deg: float | None, config: PilotConfig | None = None,
                 registry: PoolRegistry | None = None, *, floor: FloorModel = DEFAULT_FLOOR,
                 colours: Iterable[ColourModel] = DEFAULT_COLOURS,
                 offset: tuple[float, float] = (0.0, 0.0)) -> None:
        self.map = tmap
        self.geometry = geometry
        self.config = config or PilotConfig()
        c = self.config
        self.route = Route(tmap)
        told = tmap.index[start] if isinstance(start, str) else start
        # Not told its heading (a reboot), it finds it, and its landmark if not told that.
        self.lost = Lost(tmap, told, c.relocalize) if heading_deg is None else None
        first = told if told is not None else 0
        heading_deg = 0.0 if heading_deg is None else heading_deg
        self.position = Position(tmap, first, heading_deg, c.localizer, offset, c.calibration)
        if self.lost is not None:
            self.position.lost()
        self.reckoner = self.position.reckoner
        self.vision = Vision(geometry, floor, colours, registry or PoolRegistry())
        self.registry, self.colours = self.vision.registry, self.vision.colours
        self.trackers = self.vision.trackers
        self.signals = LandmarkSignals(geometry, c.features)
        self.follow = FollowCorridor(geometry, c.follow)
        self.turn = TurnTo()
        self.unwedge = Unwedge()
        self.arbiter = PriorityArbiter(self.BEHAVIORS)
        self.approach_role: RoleLike | None = None
        self._approaching = False  # as last reported (the ``approach`` event)
        # The seed's approach law (7.5.1) has no cap but the base's; ours is the cruise speed.
        # 0.5 m/s pushed an intruder down a 150 m chain for longer than the run, and took a
        # find robot 10 s over its last 5 m to the ball (it stops short of it all the same).
        self.approach_config = ApproachConfig(max_speed=c.follow.max_speed)
        self.approach_hold = ApproachHold()
        # Turn round down a leg for a destination behind (``goto``): find's converging robot
        # does. Off by default: a sentry's guard and stalker, whose goals move with every
        # sighting, turned round after them and let the intruder out (4 escapes in 40 runs).
        self.turn_back = False
        self._now = 0.0  # the last cycle's time
        self.phase = "idle" if self.lost is None else "waking"
        self._standing = "idle"  # the phase a ``face`` turn returns to
        self.leg = Leg(tmap, first, heading_deg % 360.0, self.reckoner.displacement.copy())
        self.arrival = ArrivalWatch(self.position, self.follow, self.vision, c.leave_distance,
                                    c.wall_stop_time)
        self.arrival.lost = self.lost is not None
        self.centring = Centring(tmap, c.centring_speed, c.max_centring)
        self.give_way = GiveWay(self.route, self.position, self.turn)
        self.obstacle_wait = ObstacleWait()
        self.arrivals: list[Arrival] = []
        self.features: Features | None = None
        self._command = (0.0, 0.0)

    # -- what the tasks read ------------------------------------------------------------------
    @property
    def current(self) -> int:
        """The landmark the robot last arrived at (or was re-anchored to)."""
        return self.position.current

    @property
    def depth(self) -> Depth | None:
        """The latest frame's depth map (None while turning on the spot since)."""
        return self.vision.depth

    @property
    def destination(self) -> int | None:
        return self.route.destination

    @property
    def leg_start(self) -> int:
        return self.leg.start

    @property
    def leg_heading(self) -> float:
        return self.leg.heading

    @property
    def refused(self) -> int:
        """Arrivals refused as implausible."""
        return self.arrival.refused

    @property
    def command(self) -> tuple[float, float]:
        """The last cycle's (v, w)."""
        return self._command

    @property
    def arrived(self) -> bool:
        return self.destination is not None and self.phase == "arrived"

    @property
    def approach_stalled(self) -> bool:
        """An approach has wanted to close in but something ahead held it back: the target
        is round a bend or behind a teammate (``_approach_hold``)."""
        return self.approach_hold.stalled(self._now)

    def forget_stall(self) -> None:
        """The stalled approach is being dealt with (a detour): start timing afresh."""
        self.approach_hold.since = None

    def whereabouts(self) -> tuple[int, int]:
        """(source, destination) landmarks for the team: the corridor the robot is in and
        the end it is making for, or (L, L) at landmark L. Driving a leg, the leg's ends;
        off its landmark otherwise, the corridor nearest its dead-reckoned position
        (``Position.whereabouts``)."""
        if self.phase in self.ON_A_LEG:
            ahead = self.leg.far_end()
            return self.current, ahead if ahead is not None else self.current
        return self.position.whereabouts(self.config.leave_distance)

    # -- goals --------------------------------------------------------------------------------
    def goto(self, landmark: int | str | None,
             avoid: Iterable[int | str] = ()) -> None:
        """Drive to ``landmark`` (None: stop where it is), not through the ``avoid`` ones.

        A new destination takes effect at once while the robot is still at its landmark
        (idle, arrived, turning); on the way down a corridor, at the next landmark, unless
        ``turn_back`` is set and the way back is shorter: then it turns round where it is
        (``Route.back_is_shorter``). ``avoid``: teammates' landmarks (7.3.4, ``Route``).
        Lost (``_lost``), the robot takes no goal until it has found where it is.
        """
        if self.lost is not None:
            return
        dest = self.map.index[landmark] if isinstance(landmark, str) else landmark
        blocked = frozenset(self.map.index[a] if isinstance(a, str) else a for a in avoid)
        if not self.route.set(dest, blocked):
            return
        if dest is None:
            self.phase = "idle"
        elif self.phase in self.AT_LANDMARK:
            self._next_leg()
        elif self.phase in self.ON_A_LEG and self.turn_back \
                and self.route.back_is_shorter(self.position, self.leg, dest):
            self.phase = "idle"  # a leg from where it stands (``_rejoin``)
            self._next_leg()

    def face(self, heading_deg: float) -> None:
        """Standing at its landmark (idle or arrived), turn on the spot to ``heading_deg``
        and stand again: a guard looking down each of its corridors in turn."""
        if self.phase not in ("idle", "arrived"):
            return
        self._standing = self.phase
        self.turn.start(self.position.goal_radians(heading_deg))
        self.phase = "facing"

    def keep_clear(self, landmarks: Iterable[int]) -> None:
        """Route round these landmarks wherever there is another way (a teammate stands
        there: the exit's guard), unless one is where the robot is or is going."""
        self.route.keep_clear(frozenset(landmarks))

    def goto_landmark(self, landmark: Any) -> GotoLandmarkRun:
        """A ``goto-landmark`` run for ``hivemind.control.make_goto``'s place methods."""
        return GotoLandmarkRun(self, landmark)

    # -- the cycle ----------------------------------------------------------------------------
    def _report_approach(self) -> None:
        """Say when the pilot starts and stops approaching a target: then it drives at what
        it sees, not between landmarks, and no landmark commit is due (``hil.run.truth``)."""
        approaching = self.approach_role is not None
        if approaching != self._approaching:
            self._approaching = approaching
            events.emit("approach", state="begins" if approaching else "ends")

    def cycle(self, s: Sensed) -> tuple[float, float]:
        """One control cycle: sensor readings in, (v m/s, w rad/s) out."""
        self._report_approach()
        self.reckoner.update(s.odometry)
        depth = self.vision.look(s, self.phase in self.ON_THE_SPOT)
        leg = math.radians(self.leg.heading)
        moving_leg = self.phase in self.ON_A_LEG
        if depth is not None and self.config.vp_correction:
            axis = leg if moving_leg else self._approach_axis()
            if axis is not None:
                correct_heading(self.reckoner, depth, self.geometry, axis,
                                moving_leg and self.lost is not None,
                                self.config.one_wall_vp_correction and not self.follow.passing)
        yaw_offset = math.remainder(self.reckoner.heading - leg, 2 * math.pi)
        self.features = self.signals.update(
            s.t, self.reckoner.odometer, depth if moving_leg else None, self.leg.half_width(),
            yaw_offset, s.sonar)
        self._trip(s)
        behaviors = self._behaviors(s, self.depth)  # the latest frame's, if none came now
        result = self.arbiter(*behaviors)
        motor = result.motor if result.activation > 0 else STOP
        self._command = (motor.translation, motor.rotation)
        return self._command

    def _approach_axis(self) -> float | None:
        """Closing in on a target off its landmark, the axis (rad) of the corridor it is in,
        the way nearer its heading: the vanishing point corrects the heading by it as on a
        leg. Uncorrected, a sentry that followed the intruder 88 m down a straight corridor
        at seed believed itself 10 deg off it and 9.5 m beside it, placed the intruder in the
        diagonal spur past the corner instead of the corridor it turned up, and drove into
        the spur's dead end (L-21-s1100033003). None at a landmark (which corridor it faces
        is not known) and turning on the spot; the filter's gate refuses a corridor the robot
        does not face along."""
        if self.approach_role is None or not self.config.approach_vp_correction \
                or self.lost is not None or self.phase in self.ON_THE_SPOT:
            return None
        near, far = self.position.whereabouts(self.config.leave_distance)
        if near == far:
            return None
        axis = math.radians(self.map.heading(near, far))
        facing_back = abs(math.remainder(self.reckoner.heading - axis, 2 * math.pi)) > math.pi / 2
        return axis + math.pi if facing_back else axis

    # -- the trip: planning a leg -------------------------------------------------------------
    def _next_leg(self) -> None:
        if self.destination is None:
            self.phase = "idle"
            return
        heading = self.route.next_leg(self.position, self.phase in ("idle", "arrived"),
                                      self._now, self.config.leave_distance)
        if heading is None:
            self.phase = "arrived"  # there, or no way on
        else:
            self._start_leg(heading)

    def _start_leg(self, heading: float) -> None:
        turn = abs(angle_diff(heading, math.degrees(self.reckoner.heading)))
        self.leg = Leg(self.map, self.current, heading, self.reckoner.displacement.copy())
        self.arrival.new_leg()
        self.centring.sides.new_leg()
        if turn < self.config.straight_through_deg:
            if self.phase == "turning":  # re-planned in mid-turn: what was seen is stale
                self.signals.reset()
            self.phase = "driving"
            self.arrival.armed = False  # still inside this landmark's opening
        else:
            self.turn.start(self.position.goal_radians(heading))
            self.follow.reset()
            self.phase = "turning"

    def _leg_again(self) -> None:
        self.phase = "arrived"
        self._next_leg()

    # -- the trip: one step of its state machine ----------------------------------------------
    def _trip(self, s: Sensed) -> None:
        if self.phase in self.ON_A_LEG and self.reckoner.since_anchor >= self.config.leave_distance:
            self.centring.watch_sides(s, self.leg, self.reckoner.displacement,
                                      self.reckoner.heading, self.phase == "centring")
        step = {"waking": self._waking, "turning": self._turned, "facing": self._turned,
                "turning-aside": self._turned,
                "backing": self._given_way, "stepping-aside": self._given_way,
                "driving": self._driving, "centring": self._centring}.get(self.phase)
        if step is not None:
            step(s)

    def _turned(self, s: Sensed) -> None:
        """A turn on the spot, once done: down the leg, stand again, or step aside."""
        if not self.turn.done:
            return
        if self.phase == "turning":
            self.signals.reset()
            self.arrival.armed = True
        after = {"turning": "driving", "facing": self._standing, "turning-aside": "stepping-aside"}
        self.phase = after[self.phase]

    def _waking(self, s: Sensed) -> None:
        """Lost and just switched on: once the sonar ring has swept, the corridor's axis is
        heading 0 of the working frame, and the robot drives down it (``_lost``)."""
        assert self.lost is not None
        if not self.lost.woken(s.t):
            return
        self.reckoner.filter.kf.x[0, 0] = -math.radians(corridor_axis(s.sonar))
        self._start_leg(0.0)

    def _given_way(self, s: Sensed) -> None:
        if self.give_way.done(self.phase, s):
            self._leg_again()

    def _driving(self, s: Sensed) -> None:
        assert self.features is not None
        outcome = self.arrival.driving(s, self.features, self.leg)
        if outcome == OBSTACLE:
            self._at_obstacle(s)
            return
        self.obstacle_wait.clear()
        if outcome == "blocked" and self.lost is not None:
            self._start_leg((self.leg.heading + 90.0) % 360.0)  # no way on there: another
        elif outcome == "blocked":
            self._leg_blocked(s)
        elif outcome is not None:
            self._begin_arrival(outcome, s)

    def _at_obstacle(self, s: Sensed) -> None:
        """Stopped at an obstacle down the leg: wait, then back off (``_obstacle_wait``)."""
        if not self.obstacle_wait.waited(s.t, self.follow.room(self.depth, s.sonar)
                                         + self.config.follow.d_stop):
            return
        phase = self.give_way.back_off(s)
        if phase is not None:
            self.arrival.wall_stop.since = None
            self.phase = phase

    def _centring(self, s: Sensed) -> None:
        if self.centring.due(self.leg, self.reckoner.displacement, s.t,
                             lambda: self.arrival.at_wall(s)):
            self._commit(s)

    def _leg_blocked(self, s: Sensed) -> None:
        dest = self.destination
        phase = self.give_way.leg_blocked(s, self.leg, dest, self._now) \
            if dest is not None else None
        if phase is None:
            return
        self.arrival.wall_stop.since = None
        if phase == "arrived":
            self._leg_again()  # the way round
        else:
            self.phase = phase

    def _begin_arrival(self, cause: str, s: Sensed) -> None:
        if self.lost is not None:  # no landmark to centre on: a little further on
            self.centring.begin_blind(self.leg, self.reckoner.displacement, s.sonar, s.t, cause)
            self.phase = "centring"
            self.centring.recentre(self.leg)
            return
        cand = self.arrival.candidate(cause, s, self.leg)
        if cand is None:
            return
        self.centring.begin(self.leg, cand, self.reckoner.displacement, s.sonar, s.t, cause)
        self.arrival.wall_stop.since = None
        self.phase = "centring"
        self.centring.recentre(self.leg)  # the opening's edge may be behind it already

    def _commit(self, s: Sensed) -> None:
        assert self.features is not None
        if self.lost is not None:
            camera = seen = seen_walls(self.features)
            if self.lost.sonar_checks and self.centring.cause == "landmark?":
                since = self.leg.along(self.reckoner.displacement) - CHECKED_STRETCH_M
                walled = self.centring.sides.walled_since(since)
                seen = sonar_checked(camera, walled, front_distance(s.sonar))
                if seen.corridor:  # a plain corridor: no landmark here, on down the leg
                    events.emit("lost_stop_refused", seen=seen_text(camera))
                    self.arrival.wall_stop.since = None
                    self.arrival.armed = False
                    self.phase = "driving"
                    return
            self._commit_lost(seen)
            return
        arrival = self.arrival.commit(s, self.features, self.leg, self.centring.cause,
                                      self.centring.fix(self.leg))
        if arrival is None:  # doubted: on down the leg from the last trusted landmark
            self.arrival.wall_stop.since = None
            self.phase = self.give_way.home(s, self.leg) if self.arrival.stuck_doubting \
                else "driving"
            return
        self.arrivals.append(arrival)
        self.phase = "arrived"
        self._next_leg()

    def _commit_lost(self, seen: Walls) -> None:
        """Lost: the arrival goes to the global belief; the pilot adopts its likeliest
        hypothesis, and drives on to the next landmark, or, converged, is localized."""
        assert self.lost is not None
        best, turn = self.lost.arrive(self.reckoner.displacement.copy(), self.leg.heading, seen)
        self.reckoner.filter.kf.x[0, 0] += math.radians(turn)
        heading = (self.leg.heading + turn) % 360.0
        self.position.current = best.landmark
        self.position.localizer.start_at(best.landmark)
        self.reckoner.anchor()
        self.arrival.armed = False
        if self.lost.belief.converged:
            events.emit("localized", at=self.map.names[best.landmark],
                        p=round(best.probability, 3), arrivals=self.lost.belief.arrivals,
                        told=self.map.name_of(self.lost.told) if self.lost.told is not None
                        else None, heading=round(heading, 1))
            self.lost = None
            self.arrival.lost = False
            self.phase = "idle"
            return
        self.phase = "arrived"
        self._start_leg(self.lost.next_heading(best.landmark, heading, seen))

    # -- behaviors ----------------------------------------------------------------------------
    def _behaviors(self, s: Sensed, depth: Depth | None) -> list[Behavior]:
        heading = self.reckoner.heading
        turning = self.phase in self.ON_THE_SPOT or self.phase == "turning-aside"
        turn = self.turn.step(heading) if turning else Behavior(0.0)
        follow = self._down_the_leg(s, depth, heading)
        appr = (approach(self.approach_role, self.trackers, self.geometry, self.approach_config)
                if self.approach_role is not None else Behavior(0.0))
        self._now = s.t
        appr = self.approach_hold.hold(appr, self.follow, depth, s.sonar, s.t)
        wants = max(follow.motor.translation if follow.active else 0.0,
                    appr.motor.translation if appr.active else 0.0)
        room_l = depth.left if depth is not None else 0.0
        room_r = depth.right if depth is not None else 0.0
        unwedge = self.unwedge.step(s.t, wants, s.velocity[0], room_l, room_r)
        return [self.give_way.behavior(self.phase), unwedge, turn, appr, follow]

    def _down_the_leg(self, s: Sensed, depth: Depth | None, heading: float) -> Behavior:
        """Follow-corridor on a leg; centring, the drive to the centre at its pace."""
        if self.phase not in self.ON_A_LEG:
            return Behavior(0.0)
        err = math.remainder(heading - math.radians(self.leg.heading), 2 * math.pi)
        follow = self.follow.step(depth, s.sonar, err)
        winner = self.follow.arbiter.winner
        if self.phase != "centring" or winner == "avoid-side-impact":
            return follow
        limit = follow.motor.translation if winner == "pass-obstacle" \
            else braking_speed(self.follow, depth, s.sonar, self.config.follow.max_speed)
        return self.centring.drive(self.leg, self.reckoner.displacement, heading, limit)


class GotoLandmarkRun:
    """``goto-landmark(L)`` as a generic-action method run: done on arrival at L."""

    def __init__(self, pilot: Pilot, landmark: Any) -> None:
        self.pilot = pilot
        self.landmark = pilot.map.index[landmark] if isinstance(landmark, str) else landmark
        pilot.goto(self.landmark)

    def step(self, now: float) -> MethodStep:
        p = self.pilot
        if p.destination != self.landmark:
            p.goto(self.landmark)
        v, w = p.command
        return MethodStep(behavior(True, w, v), done=p.arrived and p.current == self.landmark)
