"""Giving way: a leg blocked before the robot has left its landmark, with no way round.

The robot backs off a little (``backing``), or with a wall close behind steps aside
(``turning-aside``, ``stepping-aside``); then it tries the leg again. Blocked while off the
landmark's centre across the leg (it stepped aside, or gave way to a passerby who then
stood there), it first steps back to the centre the same way: the corridor's mouth is
where the map puts it, not ahead of a robot beside it (a comb's spur, seen at seed's
people: a robot 1.4 m beside it faced the main corridor's wall for 280 s). Two robots nose to
nose at a junction, each wanting the other's side, both back off; from there each sees
the other far enough ahead for pass-obstacle to steer it by (they wedged before).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .. import events
from ..control import Behavior, behavior
from ._basic import TurnTo
from ._follow import front_distance
from ._leg import Leg
from ._position import Position
from ._route import Route
from ._sensed import Sensed
from ._sides import SIDE_SONARS

FloatArray = npt.NDArray[np.float64]

BLOCKED_HOLD_S = 15.0  # a leg found blocked: the route goes round it (where it can) this long
GIVE_WAY_S = 3.0  # blocked with no way round: back off this long, then try again ...
GIVE_WAY_SPEED = 0.25  # m/s ... this fast (room for pass-obstacle to steer by) ...
GIVE_WAY_REAR_M = 0.45  # ... unless something is this near behind (the rear sonars)
REAR_SONARS = (2, 3, 4)  # 202.5, 180, 157.5 degrees
ASIDE_M = 0.8  # m: blocked with no way round and no room behind, step this far aside ...
ASIDE_S = 5.0  # ... taking no longer than this, to the side with more room
HOME_OFF_M = 0.35  # blocked this far off the landmark's centre across the leg: back to it


class GiveWay:
    """How long the robot gives way, and where a step aside began."""

    def __init__(self, route: Route, position: Position, turn: TurnTo) -> None:
        self.route = route
        self.position = position
        self.turn = turn
        self._until = -math.inf
        self._aside_from: FloatArray = np.zeros(2)
        self._aside_m = ASIDE_M
        self.homing = True  # step back to the centre when blocked off it (tests: off)

    def leg_blocked(self, s: Sensed, leg: Leg, dest: int, now: float) -> str | None:
        """Something the map does not have (a teammate) stands in the way out of the
        landmark: the route goes round that corridor for a while, and the robot goes on
        (the phase: "arrived", for the next leg); with no way round it gives way
        ("backing", "turning-aside"). None: the leg leads nowhere to block."""
        nxt = leg.far_end()
        if nxt is None:
            return None
        self.route.block(frozenset((leg.start, nxt)), s.t + BLOCKED_HOLD_S)
        current, tmap = self.position.current, self.position.map
        way = self.route.heading(current, dest, now)
        round_it = way is not None and tmap.neighbour_towards(current, way) != nxt
        events.emit("leg_blocked", at=tmap.names[leg.start], towards=tmap.names[nxt],
                    way_round=round_it)
        if round_it:
            return "arrived"
        k = self.position.reckoner.displacement
        if self.homing and abs(leg.across(k)) > HOME_OFF_M:
            return self._step(s, math.degrees(math.atan2(-k[1], -k[0])), float(np.hypot(*k)))
        if self.rear_blocked(s):
            return self._step(s, leg.heading + self.roomier_side(s), ASIDE_M)
        self._until = s.t + GIVE_WAY_S
        return "backing"

    def home(self, s: Sensed, leg: Leg) -> str:
        """Doubted twice where it stands, with no way on (``ArrivalWatch.stuck_doubting``):
        back to the last trusted landmark, the one place dead reckoning is sure of, with the
        leg held off the route a while; the leg again from there."""
        nxt = leg.far_end()
        if nxt is not None:
            self.route.block(frozenset((leg.start, nxt)), s.t + BLOCKED_HOLD_S)
        k = self.position.reckoner.displacement
        events.emit("doubt_home", at=self.position.map.names[leg.start],
                    metres=round(float(np.hypot(*k)), 2))
        return self._step(s, math.degrees(math.atan2(-k[1], -k[0])), float(np.hypot(*k)))

    def _step(self, s: Sensed, heading: float, metres: float) -> str:
        """Turn to ``heading`` (deg) and drive ``metres`` (``ASIDE_S`` at most)."""
        self.turn.start(self.position.goal_radians(heading))
        self._aside_from = self.position.reckoner.displacement.copy()
        self._aside_m = metres
        self._until = s.t + max(ASIDE_S, metres / GIVE_WAY_SPEED + 1.0)
        return "turning-aside"

    def back_off(self, s: Sensed) -> str | None:
        """Give way to an obstacle down the leg: "backing" (then the leg again), or None
        with something close behind (then the robot waits on where it is)."""
        if self.rear_blocked(s):
            return None
        self._until = s.t + GIVE_WAY_S
        return "backing"

    @staticmethod
    def rear_blocked(s: Sensed) -> bool:
        return any(s.sonar[k] < GIVE_WAY_REAR_M for k in REAR_SONARS if not math.isnan(s.sonar[k]))

    def done(self, phase: str, s: Sensed) -> bool:
        """Backed off (``backing``) or stepped aside (``stepping-aside``): the leg again."""
        return self._backed_off(s) if phase == "backing" else self._stepped_aside(s)

    def _backed_off(self, s: Sensed) -> bool:
        return s.t >= self._until or self.rear_blocked(s)

    @staticmethod
    def roomier_side(s: Sensed) -> float:
        """The side sonar with more room: its bearing (deg) from the leg's heading. A
        teammate that centred on the landmark beside a guard standing at it, each a hand's
        breadth from the other, turns that way and drives a little way along it; from
        there the leg's heading clears the one in the way, or shows it far enough ahead
        for pass-obstacle."""
        left, right = (s.sonar[k] if not math.isnan(s.sonar[k]) else math.inf
                       for k in SIDE_SONARS)
        return 90.0 if left >= right else -90.0

    def _stepped_aside(self, s: Sensed) -> bool:
        moved = float(np.hypot(*(self.position.reckoner.displacement - self._aside_from)))
        return moved >= self._aside_m or s.t >= self._until \
            or front_distance(s.sonar) < GIVE_WAY_REAR_M

    @staticmethod
    def behavior(phase: str) -> Behavior:
        """Back off while ``backing``, drive on while ``stepping-aside``."""
        if phase == "backing":
            return behavior(True, 0.0, -GIVE_WAY_SPEED)
        if phase == "stepping-aside":
            return behavior(True, 0.0, GIVE_WAY_SPEED)
        return Behavior(0.0)
