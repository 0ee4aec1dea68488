"""The pilot: perception, localization and landmark-to-landmark driving in one cycle.

Theory of operation
===================

Each control cycle (10 Hz) the pilot takes what the devices gave it
(``Sensed``: a camera frame, the base's odometry pose and measured velocity,
the sonar ranges) and returns the motor command. In order:

1. dead reckoning: the odometry increment drives the heading filter and the
   displacement since the last landmark;
2. perception: the Polly depth map, the colour trackers;
3. while driving down a corridor, the vanishing point corrects the heading
   (the corridor's direction comes from the map);
4. the landmark signals (delayed wall detectors, ``corridor?``, ``landmark?``);
5. the trip (``goto-landmark``), a small state machine:

   ``turning``
       turn-to the lookup table's heading for (current landmark, destination);
       then the detectors' delay lines are cleared and the robot drives.
   ``driving``
       follow-corridor. An *arrival* starts when ``landmark?`` rises (once the
       robot has left the last landmark and ``landmark?`` has been false since,
       so a long opening is one arrival), when the robot has dead-reckoned the length of a corridor
       whose next landmark cannot be seen from this direction (it looks like a
       corridor: the map says so), or when the robot has stopped at a wall.
       An arrival that the localizer finds implausible (no landmark ahead near
       where the robot is) is refused: an obstacle it cannot pass is no wall. A
       refused ``landmark?`` that never falls arms the arrival once a landmark is
       plausible ahead (the opening ran on into it).
   ``backing``, ``turning-aside``, ``stepping-aside``
       giving way: a leg blocked before the robot has left its landmark, with no
       way round, backs off a little, or with a wall close behind steps aside;
       then the leg again.
   ``centring``
       the detectors fire a little before the landmark's centre (a diagonal
       corridor opens the wall 2 m early); the robot drives on to where the
       motion model puts the centre (or, with a wall ahead, to where the front
       sonar puts it), then localizes: ``b = eta (b M') V`` with the delayed
       detectors' readings there, and commits to the most probable landmark.
       It brakes for that point at a steady ``CENTRING_DECEL`` (for a wall or a
       teammate ahead too, to follow-corridor's stopping distance), not at a speed
       in proportion to the way left, which crept the last half metre.
       Dead reckoning restarts from it; the next heading comes from the table.

6. behaviors under priority arbitration: unwedge > turn-to > approach >
   follow-corridor (Figure 7.14's order as this implementation reads it: the
   escape reflex first, a ballistic turn never interrupted by driving).

The pilot reads no clock: ``Sensed.t`` is the cycle's time.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import events
from ..control import STOP, Behavior, MethodStep, PriorityArbiter, behavior
from ..perception import (
    DEFAULT_COLOURS,
    DEFAULT_FLOOR,
    CameraGeometry,
    ColourModel,
    Depth,
    DepthSensor,
    FeatureConfig,
    Features,
    FloorModel,
    LandmarkSignals,
    TrackerPool,
    colour_pool,
    floor_fits,
    learn_floor,
)
from ..places import (
    DeadReckoner,
    LocalizerConfig,
    LookupTable,
    MarkovLocalizer,
    TopoMap,
    Walls,
    angle_diff,
    lookup_vector,
)
from ..roles import PoolRegistry, RoleLike
from ..worldfile import point_segment_distance
from ._basic import ApproachConfig, TurnTo, Unwedge, approach
from ._follow import SONAR_RING_RADIUS, FollowConfig, FollowCorridor, front_distance

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Sensed:
    """One cycle's sensor readings, as the drivers give them."""

    t: float
    image: npt.NDArray[np.uint8] | None  # (H, W, 3) RGB, or None without a new frame
    odometry: tuple[float, float, float]  # the base's integrated pose (its own frame)
    velocity: tuple[float, float]  # measured (v m/s, w rad/s)
    sonar: Sequence[float]  # 16 ranges, m, NaN = no echo
    bumpers: Sequence[bool] = ()
    # When each range was measured, on the clock of ``t`` (the base sweeps its ring at
    # about 2 Hz, so a range may be half a second old); empty, or NaN: at ``t``.
    sonar_t: Sequence[float] = ()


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


@dataclass
class PilotConfig:
    features: FeatureConfig = field(default_factory=FeatureConfig)
    follow: FollowConfig = field(default_factory=FollowConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    leave_distance: float = 1.0  # m from the last landmark before an arrival can start
    centring_speed: float = 0.4  # m/s
    max_centring: float = 2.6  # m an arrival may still have to go to the centre
    wall_stop_time: float = 1.0  # s stopped at a wall before it counts as an arrival
    straight_through_deg: float = 10.0  # turns smaller than this do not stop the robot
    vp_correction: bool = True


log = logging.getLogger(__name__)

CORRIDOR_CHECK_M = 3.0  # m driven on a leg when its track is compared with its heading:
CORRIDOR_OFF_DEG = 25.0  # ... this far off it ...
CORRIDOR_MATCH_DEG = 20.0  # ... and this close to another corridor's: that is the one taken
CENTRING_DECEL = 0.5  # m/s^2 the robot brakes at for a landmark's centre (the base: 1.0)
APPROACH_WANTS = 0.1  # m/s: an approach this eager ...
APPROACH_HELD = 0.03  # ... held to this by what is ahead ...
APPROACH_STALL_S = 3.0  # ... this long has stalled (``Pilot.approach_stalled``)
LEG_BLOCKED_S = 3.0  # stopped this long before it has left its landmark: the way is blocked,
BLOCKED_HOLD_S = 15.0  # and the route goes round that corridor (where it can) this long
GIVE_WAY_S = 3.0  # blocked with no way round: back off this long, then try again ...
GIVE_WAY_SPEED = 0.25  # m/s ... this fast (room for pass-obstacle to steer by) ...
GIVE_WAY_REAR_M = 0.45  # ... unless something is this near behind (the rear sonars)
REAR_SONARS = (2, 3, 4)  # 202.5, 180, 157.5 degrees
ASIDE_M = 0.8  # m: blocked with no way round and no room behind, step this far aside ...
ASIDE_S = 5.0  # ... taking no longer than this, to the side with more room
SIDE_SONARS = (7, 15)  # 90 (left) and 270 (right) degrees
SIDES = (90.0, -90.0)  # ... their bearings from the leg's heading
TRACK_S = 2.0  # s of the leg's track kept, to place side readings where they were taken
OPENING_BEYOND_M = 0.6  # a side echo this far past the corridor's wall (or none): an opening
RECENTRE_M = 0.6  # the side sonars move a landmark's centre only when they disagree more
EXTEND_M = 0.3  # no side opening yet where one should be: centre on this much further ...
MAX_EXTEND_M = 2.6  # ... up to this far past the dead-reckoned centre
WALL_GIVE_UP_S = 3.0  # arrivals at a wall refused this long: take the likeliest landmark
FLOOR_LOOKS = 10  # start-up frames on which the floor model is checked (learn_floor) ...
FLOOR_CLEAR_M = 1.5  # ... each with nothing on the front sonar this near: floor ahead,
FLOOR_AFTER_S = 1.0  # ... once the sonar ring has swept (2 Hz) and said so
TURN_BACK_M = 3.0  # a new destination this much nearer back the way it came: turn round now,
TURN_BACK_FROM_M = 2.0  # once this far down the leg (nearer, it turned on the spot in the
# mouth of a diagonal corridor, took itself for at the landmark, and drove into the wall)


class Pilot:
    BEHAVIORS = ("give-way", "unwedge", "turn-to", "approach", "follow-corridor")
    ON_THE_SPOT = ("turning", "facing")  # phases turning in place at a landmark
    AT_LANDMARK = ("idle", "arrived", *ON_THE_SPOT)  # phases at a landmark, not on a leg

    def __init__(self, tmap: TopoMap, geometry: CameraGeometry, start: int | str,
                 heading_deg: float, config: PilotConfig | None = None,
                 registry: PoolRegistry | None = None, *, floor: FloorModel = DEFAULT_FLOOR,
                 colours: Iterable[ColourModel] = DEFAULT_COLOURS,
                 offset: tuple[float, float] = (0.0, 0.0)) -> None:
        self.map = tmap
        self.geometry = geometry
        self.config = config or PilotConfig()
        c = self.config
        self.table = LookupTable.build(tmap)
        self.localizer = MarkovLocalizer(tmap, c.localizer)
        self.current = tmap.index[start] if isinstance(start, str) else int(start)
        self.localizer.start_at(self.current)
        self.reckoner = DeadReckoner(math.radians(heading_deg))
        if offset != (0.0, 0.0):  # switched on down a corridor from ``start`` (a reboot)
            self.reckoner.displacement = np.array(offset, dtype=np.float64)
            self.reckoner.since_anchor = float(np.hypot(*offset))
        self.depth_sensor = DepthSensor(geometry, floor)
        self._floor_looks_left = FLOOR_LOOKS  # start-up frames to check the floor model on
        self._started_at: float | None = None
        self.registry = registry or PoolRegistry()
        self.colours = colour_pool(colours, registry=self.registry)
        self.trackers = TrackerPool(geometry, self.colours, registry=self.registry)
        self.signals = LandmarkSignals(geometry, c.features)
        self.follow = FollowCorridor(geometry, c.follow)
        self.turn = TurnTo()
        self.unwedge = Unwedge()
        self.arbiter = PriorityArbiter(self.BEHAVIORS)
        self.destination: int | None = None
        self.avoid: frozenset[int] = frozenset()
        self._vector: tuple[int, ...] | None = None  # the 7.3.4 lookup vector, when avoiding
        self.approach_role: RoleLike | None = None
        # The seed's approach law (7.5.1) has no cap but the base's; ours is the cruise speed.
        # 0.5 m/s pushed an intruder down a 150 m chain for longer than the run, and took a
        # find robot 10 s over its last 5 m to the ball (it stops short of it all the same).
        self.approach_config = ApproachConfig(max_speed=c.follow.max_speed)
        # Turn round down a leg for a destination behind (``goto``): find's converging robot
        # does. Off by default: a sentry's guard and stalker, whose goals move with every
        # sighting, turned round after them and let the intruder out (4 escapes in 40 runs).
        self.turn_back = False
        # An approach that something ahead holds back (a corner between the robot and a
        # target round a bend, a teammate in front) since this time; ``approach_stalled``.
        self._held_since: float | None = None
        self._now = 0.0
        self.phase = "idle"
        self.leg_heading = heading_deg % 360.0
        self.leg_start = self.current
        self.arrivals: list[Arrival] = []
        self.refused = 0
        self.depth: Depth | None = None
        self.features: Features | None = None
        self._armed = False
        self._refused_opening = False  # landmark? refused as too early and not fallen since
        self._leg_origin: FloatArray = self.reckoner.displacement.copy()  # where the leg began
        self._corridor_checked = False  # whether this leg's track has been compared
        self._target: FloatArray = np.zeros(2)
        self._cand: int | None = None  # the landmark an arrival is centring on
        self._extended = 0.0  # m the centre has been moved on for want of a side opening
        self._side_walled = [False, False]  # each side sonar sees a wall now ...
        self._openings: list[tuple[int, float]] = []  # ... (side, m along the leg) it opened
        self._walled_t = [-math.inf, -math.inf]  # when each side last read a wall ...
        self._side_t = [-math.inf, -math.inf]  # ... and its latest reading's time
        self._track: deque[tuple[float, float]] = deque()  # (t, m along the leg), recent cycles
        self._reckoned = 0.0  # m along the leg to the centre, by dead reckoning
        self._aside_from: FloatArray = np.zeros(2)  # where a step aside began
        self._centring_deadline = math.inf
        self._cause = ""
        self._stopped_since: float | None = None
        self._command = (0.0, 0.0)
        self._keep_clear: frozenset[int] = frozenset()  # see ``keep_clear``
        self._blocked: dict[frozenset[int], float] = {}  # corridor -> until when it is blocked
        self._standing = "idle"  # the phase a ``face`` turn returns to
        self._give_way_until = -math.inf

    # -- goals --------------------------------------------------------------------------------
    def goto(self, landmark: int | str | None,
             avoid: Iterable[int | str] = ()) -> None:
        """Drive to ``landmark`` (None: stop where it is), not through the ``avoid`` ones.

        A new destination takes effect at once while the robot is still at its landmark
        (idle, arrived, turning); on the way down a corridor, at the next landmark, unless
        ``turn_back`` is set and the way back is ``TURN_BACK_M`` shorter: then it turns round
        where it is (a find robot told where the ball is drove on 11 m to the end of its
        corridor and back, 24 s of the 57 it took to converge). With ``avoid`` (a
        teammate's landmark, 7.3.4) the route is a lookup vector from the robot's landmark
        around them, replanned from wherever the robot finds itself off it; if there is no
        way around, the ordinary route is taken.
        """
        dest = self.map.index[landmark] if isinstance(landmark, str) else landmark
        blocked = frozenset(self.map.index[a] if isinstance(a, str) else a for a in avoid)
        if dest == self.destination and blocked == self.avoid:
            return
        self.destination = dest
        self.avoid = blocked
        self._vector = None
        if dest is None:
            self.phase = "idle"
        elif self.phase in self.AT_LANDMARK:
            self._next_leg()
        elif self.phase in ("driving", "centring") and self._back_is_shorter(dest):
            self.phase = "idle"  # a leg from where it stands (``_rejoin``)
            self._next_leg()

    def _back_is_shorter(self, dest: int) -> bool:
        """``TURN_BACK_FROM_M`` down a leg, the way to ``dest`` back through the leg's start
        is ``TURN_BACK_M`` shorter than on through its far end."""
        ahead = self.map.neighbour_towards(self.leg_start, self.leg_heading)
        if not self.turn_back or ahead is None or dest == ahead \
                or float(np.hypot(*self.reckoner.displacement)) < TURN_BACK_FROM_M:
            return False
        return self._way(self.leg_start, dest) + TURN_BACK_M < self._way(ahead, dest)

    def _way(self, end: int, dest: int) -> float:
        """Metres from where the robot is to ``dest`` by landmark ``end``: straight to it (a
        corridor end), then the table's route."""
        here = self.map.xy[self.current] + self.reckoner.displacement
        route = self.table.path(end, dest)
        return float(np.hypot(*(self.map.xy[end] - here))) + sum(
            self.map.distance(a, b) for a, b in zip(route, route[1:], strict=False))

    def face(self, heading_deg: float) -> None:
        """Standing at its landmark (idle or arrived), turn on the spot to ``heading_deg``
        and stand again: a guard looking down each of its corridors in turn."""
        if self.phase not in ("idle", "arrived"):
            return
        self._standing = self.phase
        self.turn.start(self._goal_radians(heading_deg))
        self.phase = "facing"

    def keep_clear(self, landmarks: Iterable[int]) -> None:
        """Route round these landmarks wherever there is another way (a teammate stands
        there: the exit's guard), unless one is where the robot is or is going."""
        clear = frozenset(landmarks)
        if clear != self._keep_clear:
            self._keep_clear = clear
            self._vector = None

    @property
    def command(self) -> tuple[float, float]:
        """The last cycle's (v, w)."""
        return self._command

    @property
    def arrived(self) -> bool:
        return self.destination is not None and self.phase == "arrived"

    def whereabouts(self) -> tuple[int, int]:
        """(source, destination) landmarks for the team: the corridor the robot is in and
        the end it is making for, or (L, L) at landmark L. Driving a leg, the leg's ends.
        Off its landmark otherwise (closing in on a target, switched on down a corridor)
        the corridor nearest its dead-reckoned position, the end farther from where it last
        arrived second: a robot that ran past landmarks after a ball it saw down a straight
        corridor is placed where it is, not where it last arrived, and so is one that chased
        the intruder round a loop of an office grid (walked along the map from its last
        landmark by the displacement's bearing, that one was put in the corridor at right
        angles to the one it stood in, drove into its wall, and was lost for 30 s)."""
        if self.phase in ("driving", "centring"):
            ahead = self.map.neighbour_towards(self.leg_start, self.leg_heading)
            return self.current, ahead if ahead is not None else self.current
        origin = self.map.xy[self.current]
        here = origin + np.asarray(self.reckoner.displacement, dtype=np.float64)
        gaps = np.hypot(*(self.map.xy - here).T)
        nearest = int(np.argmin(gaps))
        if gaps[nearest] < self.config.leave_distance or not self.map.corridors:
            return nearest, nearest
        corridor = min(self.map.corridors, key=lambda c: (point_segment_distance(
            (float(here[0]), float(here[1])), tuple(self.map.xy[c.a]), tuple(self.map.xy[c.b])),
            c.a, c.b))
        a, b = sorted((corridor.a, corridor.b),
                      key=lambda e: float(np.hypot(*(self.map.xy[e] - origin))))
        return a, b

    def goto_landmark(self, landmark: Any) -> GotoLandmarkRun:
        """A ``goto-landmark`` run for ``hivemind.control.make_goto``'s place methods."""
        return GotoLandmarkRun(self, landmark)

    # -- the cycle ----------------------------------------------------------------------------
    @property
    def approach_stalled(self) -> bool:
        """An approach has wanted to close in for ``APPROACH_STALL_S`` but something ahead
        held it back: the target is round a bend or behind a teammate, and the way to it is
        along the corridors, not straight at it."""
        return self._held_since is not None and self._now - self._held_since >= APPROACH_STALL_S

    def forget_stall(self) -> None:
        """The stalled approach is being dealt with (a detour): start timing afresh."""
        self._held_since = None

    def _check_floor(self, image: npt.NDArray[np.uint8]) -> None:
        """At start-up, while nothing stands right ahead (a wall ahead would be taken for the
        floor): does the floor model fit the floor in front? If not, learn it."""
        self._floor_looks_left -= 1
        learned = learn_floor(image, self.depth_sensor.floor)
        if learned is not None:
            log.info("floor: the configured floor does not match what the camera sees; "
                     "learnt Y %.1f NU %.1f NV %.1f from the floor in front",
                     learned.y, learned.nu, learned.nv)
            self.depth_sensor = DepthSensor(self.geometry, learned, self.depth_sensor.config)
            self._floor_looks_left = 0
        elif floor_fits(image, self.depth_sensor.floor):
            self._floor_looks_left = 0

    def cycle(self, s: Sensed) -> tuple[float, float]:
        """One control cycle: sensor readings in, (v m/s, w rad/s) out."""
        c = self.config
        self.reckoner.update(s.odometry)
        depth = None
        if s.image is not None:
            if self._started_at is None:
                self._started_at = s.t
            if self._floor_looks_left and s.t - self._started_at >= FLOOR_AFTER_S \
                    and front_distance(s.sonar) >= FLOOR_CLEAR_M:
                self._check_floor(s.image)
            depth = self.depth_sensor.measure(s.image)
            self.trackers.update(s.image)
            self.depth = depth
        elif self.phase in self.ON_THE_SPOT:
            self.depth = None  # a frame from before the turn says nothing now
        heading = self.reckoner.heading
        leg = math.radians(self.leg_heading)
        moving_leg = self.phase in ("driving", "centring")
        if moving_leg and depth is not None and c.vp_correction:
            offset = depth.heading_offset(self.geometry)
            if offset is not None and (depth.left_wall.wall and depth.right_wall.wall):
                self.reckoner.filter.correct(leg + offset)
                heading = self.reckoner.heading
        yaw_offset = math.remainder(heading - leg, 2 * math.pi)
        self.features = self.signals.update(
            s.t, self.reckoner.odometer, depth if moving_leg else None, self._half_width(),
            yaw_offset, s.sonar)
        self._trip(s)
        behaviors = self._behaviors(s, self.depth)  # the latest frame's, if none came now
        result = self.arbiter(*behaviors)
        motor = result.motor if result.activation > 0 else STOP
        self._command = (motor.translation, motor.rotation)
        return self._command

    # -- the trip -----------------------------------------------------------------------------
    def _half_width(self) -> float:
        nxt = self.map.neighbour_towards(self.leg_start, self.leg_heading)
        corridor = self.map.corridor(self.leg_start, nxt) if nxt is not None else None
        return (corridor.width if corridor is not None else 1.8) / 2

    def _along(self) -> float:
        h = math.radians(self.leg_heading)
        k = self.reckoner.displacement
        return float(k[0] * math.cos(h) + k[1] * math.sin(h))

    def _next_leg(self) -> None:
        dest = self.destination
        if dest is None:
            self.phase = "idle"
            return
        # Off its landmark (it closed in on a target), even one it is sent back to: a guard
        # that had closed in 4 m down a corridor took itself for at its post again, and the
        # intruder walked out past it.
        if self.phase in ("idle", "arrived") and self._rejoin(dest):
            return
        if dest == self.current:
            self.phase = "arrived"
            return
        heading = self.table.direction(self.current, self._next_hop(dest))
        if heading is None:
            self.phase = "arrived"
            return
        self._start_leg(heading)

    def _rejoin(self, dest: int) -> bool:
        """Off its landmark (it closed in on a target, or stopped halfway down a leg), the
        robot starts from the corridor it stands in: to whichever end serves the trip
        better, as a leg from the other end. False when it stands at a landmark (it is
        re-anchored there if that is not the one it last arrived at)."""
        if float(np.hypot(*self.reckoner.displacement)) < self.config.leave_distance:
            return False
        node, ahead = self.whereabouts()
        if node == ahead:
            if node != self.current:
                self._reanchor(node)
            return False
        end = min((node, ahead), key=lambda e: (self._way(e, dest), e))
        start = ahead if end == node else node
        self._reanchor(start)
        events.emit("rejoined", corridor=[self.map.names[start], self.map.names[end]])
        self._start_leg(self.map.heading(start, end))
        return True

    def _reanchor(self, landmark: int) -> None:
        """Dead reckoning from ``landmark`` instead of the last arrival (the same point)."""
        offset = self.map.xy[landmark] - self.map.xy[self.current]
        self.reckoner.displacement = self.reckoner.displacement - offset
        self.current = landmark
        self.localizer.start_at(landmark)

    def _start_leg(self, heading: float) -> None:
        self.leg_start = self.current
        turn = abs(angle_diff(heading, math.degrees(self.reckoner.heading)))
        self.leg_heading = heading
        self._leg_origin = self.reckoner.displacement.copy()
        self._corridor_checked = False
        self._refused_opening = False
        self._side_walled = [False, False]
        self._openings = []
        self._track.clear()
        if turn < self.config.straight_through_deg:
            if self.phase == "turning":  # re-planned in mid-turn: what was seen is stale
                self.signals.reset()
            self.phase = "driving"
            self._armed = False  # still inside this landmark's opening
        else:
            self.turn.start(self._goal_radians(heading))
            self.follow.reset()
            self.phase = "turning"

    def _next_hop(self, dest: int) -> int:
        """The landmark to head for next: the table's route, or the lookup vector's."""
        cut = frozenset(k for k, until in self._blocked.items() if until > self._now)
        avoid = (self.avoid | self._keep_clear) - {dest, self.current}
        if not avoid and not cut:
            return dest
        if self._vector is None or self._vector[self.current] == self.current:
            self._vector = lookup_vector(self.map, self.current, dest, avoid, cut)
        nxt = self._vector[self.current]
        return dest if nxt == self.current else nxt  # no way around: the ordinary route

    def _goal_radians(self, heading_deg: float) -> float:
        h = self.reckoner.heading
        return h + math.radians(angle_diff(heading_deg, math.degrees(h)))

    def _trip(self, s: Sensed) -> None:
        c = self.config
        f = self.features
        assert f is not None
        if self.phase == "turning":
            if self.turn.done:
                self.signals.reset()
                self._armed = True
                self.phase = "driving"
            return
        if self.phase == "facing":
            if self.turn.done:
                self.phase = self._standing
            return
        if self.phase == "backing":
            if s.t >= self._give_way_until or self._rear_blocked(s):
                self.phase = "arrived"
                self._next_leg()
            return
        if self.phase == "turning-aside":
            if self.turn.done:
                self.phase = "stepping-aside"
            return
        if self.phase == "stepping-aside":
            moved = float(np.hypot(*(self.reckoner.displacement - self._aside_from)))
            if moved >= ASIDE_M or s.t >= self._give_way_until \
                    or front_distance(s.sonar) < GIVE_WAY_REAR_M:
                self.phase = "arrived"
                self._next_leg()
            return
        if self.phase in ("driving", "centring"):
            self._watch_sides(s)
        if self.phase == "driving":
            self._check_corridor()
            if not f.landmark:
                self._armed = True
            elif (self._refused_opening and self.follow.arbiter.winner != "pass-obstacle"
                  and self.localizer.plausible(self.reckoner.displacement, self.leg_heading)):
                # The opening refused as too early ran on into the landmark the robot is
                # making for (a short leg between two openings, a teammate alongside):
                # without this the robot drove through it, its arrival never armed. Not
                # while passing something: centring would steer back into it.
                self._armed = True
            if self._armed:
                self._refused_opening = False
            away = self.reckoner.since_anchor >= c.leave_distance
            cause = None
            if away and self._armed and f.landmark:
                cause = "landmark?"
            elif away and self._dead_reckoned_arrival():
                cause = "dead-reckoned"
            elif away and self._stopped_at_wall(s):
                cause = "wall"
            if cause is not None:
                self._begin_arrival(cause, s)
            elif not away and self._stopped_at_wall(s, LEG_BLOCKED_S):
                self._leg_blocked(s)
            return
        if self.phase == "centring":
            to_go = self._target - self.reckoner.displacement
            h = math.radians(self.leg_heading)
            along = float(to_go[0] * math.cos(h) + to_go[1] * math.sin(h))
            late = s.t > self._centring_deadline
            if along <= 0.02 and not late and self._extend_for_opening():
                return
            if along <= 0.02 or late or self._stopped_at_wall(s):
                self._commit(s)

    # -- centring by the side sonars ------------------------------------------------------------
    # Dead reckoning says where a landmark's centre is; an arrival once taken 2.4 m short of
    # it (a wall stop that was the intruder) kept every later one 2.4 m short, the robot
    # turning into walls at each (3 of 13 capture failures on office floors). Where the
    # landmark opens square to one side, the side sonar finds the opening's near edge, half
    # the side corridor's width before the centre, and that corrects the error for good.
    def _watch_sides(self, s: Sensed) -> None:
        """Note where along the leg each side sonar went from a wall to an opening: between
        its last reading of a wall and its first of the opening, each placed where the robot
        was when it was measured. (The ring sweeps at 2 Hz: taken where the robot is when
        the opening is read, at 1 m/s an edge came out 0.5 m late, and robots centred that
        far past junctions, turned into walls and went round: 4 of 7 office capture
        failures.)"""
        if self.reckoner.since_anchor < self.config.leave_distance:
            return
        self._track.append((s.t, self._along()))
        while self._track[0][0] < s.t - TRACK_S:
            self._track.popleft()
        half = self._half_width()
        for i, k in enumerate(SIDE_SONARS):
            stamp = s.sonar_t[k] if k < len(s.sonar_t) and math.isfinite(s.sonar_t[k]) else s.t
            if stamp <= self._side_t[i]:
                continue  # the same reading as last cycle
            self._side_t[i] = stamp
            r = s.sonar[k] if k < len(s.sonar) else math.nan
            opening = math.isnan(r) or r + SONAR_RING_RADIUS > half + OPENING_BEYOND_M
            if opening and self._side_walled[i]:
                edge = (self._along_at(self._walled_t[i]) + self._along_at(stamp)) / 2
                self._openings.append((i, edge))
                self._recentre()
            if not opening:
                self._walled_t[i] = stamp
            self._side_walled[i] = not opening

    def _along_at(self, t: float) -> float:
        """Metres along the leg at time ``t``, from the recent cycles (clamped to them)."""
        track = self._track
        if t <= track[0][0]:
            return track[0][1]
        for (t0, a0), (t1, a1) in itertools.pairwise(track):
            if t <= t1:
                return a0 + (a1 - a0) * (t - t0) / (t1 - t0) if t1 > t0 else a1
        return track[-1][1]

    def _side_openings(self, j: int) -> list[tuple[int, float]]:
        """(side, width) for each side on which landmark j opens square to the leg, by one
        corridor and nothing else (a diagonal or a door beside it opens the wall earlier)."""
        out = []
        for i, side in enumerate(SIDES):
            want = self.leg_heading + side
            on_side = [o for o in self.map.outlets(j) if abs(angle_diff(o, want)) < 67.5]
            n = self.map.neighbour_towards(j, want)
            corridor = self.map.corridor(j, n) if n is not None else None
            if len(on_side) == 1 and abs(angle_diff(on_side[0], want)) < 1.0 \
                    and corridor is not None:
                out.append((i, corridor.width))
        return out

    def _sonar_centre(self) -> float | None:
        """Metres along the leg to the centre, by the latest opening on a side where the
        landmark opens (half that corridor's width past its edge), if one is near enough
        to dead reckoning's to be this landmark's; else None."""
        if self._cand is None:
            return None
        widths = dict(self._side_openings(self._cand))
        for side, at in reversed(self._openings):
            if side in widths and abs(at + widths[side] / 2 - self._reckoned) <= MAX_EXTEND_M:
                return at + widths[side] / 2
        return None

    def _recentre(self) -> None:
        """Centring: move the target to the sonars' centre when that is more than
        ``RECENTRE_M`` from where it is."""
        centre = self._sonar_centre() if self.phase == "centring" else None
        if centre is None or self._cand is None:
            return
        h = math.radians(self.leg_heading)
        u = np.array([math.cos(h), math.sin(h)])
        shift = centre - float(self._target @ u)
        if abs(shift) > RECENTRE_M:
            self._target = self._target + shift * u
            events.emit("recentred", at=self.map.names[self._cand], by_m=round(shift, 2))

    def _extend_for_opening(self) -> bool:
        """At the dead-reckoned centre with no side opening seen where the landmark has one:
        the centre is further on (up to ``MAX_EXTEND_M``)."""
        if self._cand is None or self._extended >= MAX_EXTEND_M \
                or not self._side_openings(self._cand) or self._sonar_centre() is not None:
            return False
        h = math.radians(self.leg_heading)
        self._target = self._target + EXTEND_M * np.array([math.cos(h), math.sin(h)])
        self._extended += EXTEND_M
        self._centring_deadline += 2.0
        return True

    def _check_corridor(self) -> None:
        """Leaving a landmark the robot may have gone down a corridor next to the one it
        meant (started off the centre line beside a 45-degree opening, the corridors
        steered it): its track, not its plan, says which. Once it has driven
        ``CORRIDOR_CHECK_M`` the wrong way for the leg and right for another corridor of the
        same landmark, that corridor is the leg; the route is planned again at its end."""
        track = self.reckoner.displacement - self._leg_origin
        if self._corridor_checked or float(np.hypot(*track)) < CORRIDOR_CHECK_M:
            return
        self._corridor_checked = True  # once a leg: the track is settled by then
        bearing = math.degrees(math.atan2(track[1], track[0]))
        if abs(angle_diff(bearing, self.leg_heading)) <= CORRIDOR_OFF_DEG:
            return
        taken = min(self.map.outlets(self.leg_start),
                    key=lambda o: abs(angle_diff(o, bearing)), default=None)
        if taken is None or abs(angle_diff(taken, bearing)) > CORRIDOR_MATCH_DEG \
                or self.map.neighbour_towards(self.leg_start, taken) is None:
            return
        log.info("leaving %s the robot took the corridor at %.0f deg, not %.0f: following it",
                 self.map.names[self.leg_start], taken, self.leg_heading)
        events.emit("corridor_taken", at=self.map.names[self.leg_start], heading=taken,
                    planned=self.leg_heading)
        self.leg_heading = taken
        self._armed = False

    def _dead_reckoned_arrival(self) -> bool:
        nxt = self.map.neighbour_towards(self.leg_start, self.leg_heading)
        if nxt is None or self.map.visible(nxt, self.leg_heading):
            return False
        return self._along() >= self._leg_length_to(nxt) - 0.3

    def _leg_blocked(self, s: Sensed) -> None:
        """Something the map does not have (a teammate) stands in the way out of this
        landmark: plan the route round that corridor for a while, and go on. With no way
        round, give way: back off a little and try again. Two robots nose to nose at a
        junction, each wanting the other's side, both back off; from there each sees the
        other far enough ahead for pass-obstacle to steer it by (they wedged before)."""
        nxt = self.map.neighbour_towards(self.leg_start, self.leg_heading)
        if nxt is None or self.destination is None:
            return
        self._blocked[frozenset((self.leg_start, nxt))] = s.t + BLOCKED_HOLD_S
        self._stopped_since = None
        self._vector = None
        way = self.table.direction(self.current, self._next_hop(self.destination))
        round_it = way is not None and self.map.neighbour_towards(self.current, way) != nxt
        events.emit("leg_blocked", at=self.map.names[self.leg_start],
                    towards=self.map.names[nxt], way_round=round_it)
        if round_it:
            self.phase = "arrived"
            self._next_leg()
            return
        if self._rear_blocked(s):
            self._step_aside(s)
            return
        self._give_way_until = s.t + GIVE_WAY_S
        self.phase = "backing"

    def _step_aside(self, s: Sensed) -> None:
        """Blocked with a wall close behind (a teammate that centred on the landmark beside
        a guard standing at it, each a hand's breadth from the other): turn to the side
        with more room and drive a little way along it; from there the leg's heading
        clears the one in the way, or shows it far enough ahead for pass-obstacle."""
        left, right = (s.sonar[k] if not math.isnan(s.sonar[k]) else math.inf
                       for k in SIDE_SONARS)
        side = 90.0 if left >= right else -90.0
        self.turn.start(self._goal_radians(self.leg_heading + side))
        self._aside_from = self.reckoner.displacement.copy()
        self._give_way_until = s.t + ASIDE_S
        self.phase = "turning-aside"

    @staticmethod
    def _rear_blocked(s: Sensed) -> bool:
        return any(s.sonar[k] < GIVE_WAY_REAR_M for k in REAR_SONARS if not math.isnan(s.sonar[k]))

    def _stopped_at_wall(self, s: Sensed, hold: float | None = None) -> bool:
        blocked = (self.follow.translation(self.depth, s.sonar) < 0.02
                   and abs(s.velocity[0]) < 0.02)
        if not blocked:
            self._stopped_since = None
            return False
        if self._stopped_since is None:
            self._stopped_since = s.t
        return s.t - self._stopped_since >= (self.config.wall_stop_time if hold is None else hold)

    def _begin_arrival(self, cause: str, s: Sensed) -> None:
        k = self.reckoner.displacement
        ahead = self.localizer.ahead(k, self.leg_heading)
        # Held at a wall where no landmark should be for WALL_GIVE_UP_S past the wall stop
        # (a refusal leaves the stop's clock running): dead reckoning has drifted past one;
        # take the likeliest rather than push at the wall for ever.
        stuck = (cause == "wall" and self._stopped_since is not None
                 and s.t - self._stopped_since >= self.config.wall_stop_time + WALL_GIVE_UP_S)
        if ahead is None and cause != "dead-reckoned" and not stuck:
            self.refused += 1
            self._armed = False
            self._refused_opening = cause == "landmark?"
            events.emit("arrival_refused", cause=cause, leg_from=self.map.names[self.leg_start],
                        heading=self.leg_heading)
            return
        cand = ahead if ahead is not None else int(np.argmax(self.localizer.predict(k)))
        # Where the candidate's centre is, in dead-reckoned coordinates from the leg's start;
        # with a wall square ahead the front sonar says how far along it is.
        target = self.map.xy[cand] - self.map.xy[self.leg_start]
        h = math.radians(self.leg_heading)
        u = np.array([math.cos(h), math.sin(h)])
        remaining = float((target - k) @ u)
        if self._square_to(cand) and self.map.expected_walls(cand, self.leg_heading).ahead:
            front = front_distance(s.sonar)
            if front < 3.0:
                by_sonar = front - self.map.width_at(cand) / 2
                if abs(by_sonar - remaining) < 0.8:
                    target = target + (by_sonar - remaining) * u
                    remaining = by_sonar
        if remaining > self.config.max_centring:
            target = target - (remaining - self.config.max_centring) * u
        self._target = target
        self._cand, self._extended = cand, 0.0
        self._reckoned = float(target @ u)
        self._centring_deadline = s.t + 3.0 + max(0.0, remaining) / 0.15
        self._cause = cause
        self._stopped_since = None
        self.phase = "centring"
        self._recentre()  # the opening's edge may be behind it already

    def _square_to(self, j: int) -> bool:
        """Whether every outlet of j is at a multiple of 90 degrees from the leg's heading
        (then a wall ahead is square to it, half the width beyond the centre)."""
        return all(abs(angle_diff(o, self.leg_heading)) % 90.0 < 1.0
                   for o in self.map.outlets(j))

    def _leg_length_to(self, j: int) -> float:
        h = math.radians(self.leg_heading)
        d = self.map.xy[j] - self.map.xy[self.leg_start]
        return float(d[0] * math.cos(h) + d[1] * math.sin(h))

    def _commit(self, s: Sensed) -> None:
        f = self.features
        assert f is not None
        d = f.delayed
        seen = Walls(ahead=bool(d.ahead) or f.sonar_ahead,
                     left=d.left is not False, right=d.right is not False)
        k = self.reckoner.displacement.copy()
        loc = self.localizer.arrive(k, self.leg_heading, seen)
        self.arrivals.append(Arrival(s.t, loc.landmark, loc.probability, self.leg_start,
                                     self.leg_heading, seen, (float(k[0]), float(k[1])),
                                     self._cause))
        self.current = loc.landmark
        events.emit("arrived", at=self.map.names[loc.landmark],
                    p=round(float(loc.probability), 3), cause=self._cause)
        self.reckoner.anchor()
        self._armed = False
        self.phase = "arrived"
        self._next_leg()

    # -- behaviors ----------------------------------------------------------------------------
    def _braking(self, depth: Depth | None, sonar: Sequence[float]) -> float:
        """Follow-corridor's stop for what is ahead (``room``), braked for at a steady
        ``CENTRING_DECEL`` rather than its ``alpha_t`` per metre: the landmark at a dead end
        or a T lies just short of that stop, and the proportional law crept the last half
        metre for 3 s."""
        room = self.follow.room(depth, sonar)
        return min(self.config.follow.max_speed, math.sqrt(2 * CENTRING_DECEL * room))

    def _centre(self, heading: float, limit: float) -> Behavior:
        """Drive to the landmark's centre (dead-reckoned), no faster than follow-corridor."""
        c = self.config
        to_go = self._target - self.reckoner.displacement
        leg = math.radians(self.leg_heading)
        along = float(to_go[0] * math.cos(leg) + to_go[1] * math.sin(leg))
        # Steer for the point, but never more than 25 degrees off the leg's heading: the
        # point is dead-reckoned, the corridor is real.
        bearing = math.remainder(math.atan2(to_go[1], to_go[0]) - leg, 2 * math.pi)
        if along < 0.3:
            bearing = 0.0
        bearing = max(-math.radians(25), min(math.radians(25), bearing))
        err = math.remainder(leg + bearing - heading, 2 * math.pi)
        w = max(-1.0, min(1.0, 2.5 * err))
        # Braking at a steady CENTRING_DECEL: a speed in proportion to the distance left
        # crept the last 0.3 m for 2-3 s at every landmark.
        v = min(c.centring_speed, math.sqrt(2 * CENTRING_DECEL * max(along, 0.0)) + 0.03, limit)
        if abs(err) > math.radians(40):
            v = 0.0
        return behavior(True, w, v)

    def _behaviors(self, s: Sensed, depth: Depth | None) -> list[Behavior]:
        now = s.t
        heading = self.reckoner.heading
        turning = self.phase in self.ON_THE_SPOT or self.phase == "turning-aside"
        turn = self.turn.step(heading) if turning else Behavior(0.0)
        follow = Behavior(0.0)
        if self.phase in ("driving", "centring"):
            err = math.remainder(heading - math.radians(self.leg_heading), 2 * math.pi)
            follow = self.follow.step(depth, s.sonar, err)
            if self.phase == "centring" and self.follow.arbiter.winner != "avoid-side-impact":
                passing = self.follow.arbiter.winner == "pass-obstacle"  # its own pace
                limit = follow.motor.translation if passing else self._braking(depth, s.sonar)
                follow = self._centre(heading, limit)
        appr = (approach(self.approach_role, self.trackers, self.geometry, self.approach_config)
                if self.approach_role is not None else Behavior(0.0))
        self._now = now
        if appr.active:  # close in, but stop short of it as follow-corridor would: a person
            # the robot drove into would be pushed along, and a teammate behind it shoved
            room = self.follow.translation(depth, s.sonar)
            held = appr.motor.translation > APPROACH_WANTS and room < APPROACH_HELD
            self._held_since = (self._held_since if self._held_since is not None else now) \
                if held else None
            appr = behavior(True, appr.motor.rotation, min(appr.motor.translation, room))
        else:
            self._held_since = None
        wants = max(follow.motor.translation if follow.active else 0.0,
                    appr.motor.translation if appr.active else 0.0)
        room_l = depth.left if depth is not None else 0.0
        room_r = depth.right if depth is not None else 0.0
        unwedge = self.unwedge.step(now, wants, s.velocity[0], room_l, room_r)
        give_way = (behavior(True, 0.0, -GIVE_WAY_SPEED) if self.phase == "backing"
                    else behavior(True, 0.0, GIVE_WAY_SPEED) if self.phase == "stepping-aside"
                    else Behavior(0.0))
        return [give_way, unwedge, turn, appr, follow]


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

