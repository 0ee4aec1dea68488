"""The side sonars down a leg: where the walls beside the robot open.

Dead reckoning says where a landmark's centre is; an arrival once taken 2.4 m short of
it (a wall stop that was the intruder) kept every later one 2.4 m short, the robot
turning into walls at each (3 of 13 capture failures on office floors). Where the
landmark opens square to one side, the side sonar finds the opening's near edge, half
the side corridor's width before the centre, and that corrects the error for good
(``Centring`` uses it).

An opening is two readings in a row past the wall, not one. A single far reading or none
is what a missed echo (a dropout, an absorbent target) or a crosstalk ping gives. At
``seed`` every false commit of a crier bench (7200-7202) followed a recentring 1.9-2.5 m
short of the landmark, which the doubt caught and the leg's second commit re-admitted;
with this rule an office floor's seven such recentrings went (a comb's two of three
stayed: those were no single reading). A real side opening is a corridor's width, 1.1 m
at least; the ring reads each side every 0.5 s and the robot brakes for the centre (about
0.7 m/s at a 1.1 m opening's near edge), so a real one is read twice before the far wall.
The edge is still placed between the last wall reading and the first past it.

A smooth wall echoes only near its normal: past about 15 deg off it the ping glances away
and comes back late or not at all (the Polaroid ring's 30 deg beam, Murphy, Introduction
to AI Robotics 6.5; Holland, Designing Autonomous Mobile Robots ch. 12). So a far reading
or none, taken while the robot is yawed more than ``SPECULAR_YAW_DEG`` off the leg, says
nothing about an opening; a near one is still a wall. At ``seed`` a robot steering for a
landmark's centre yawed 19 deg, both side sonars went silent a metre before the side
corridor, and those two "openings" (one where the map has none) put the centre where dead
reckoning had it, 1 m short after four legs of carpet slip: the real opening, which would
have moved it, was never looked for (L-21-s1190035733, four false commits in a row).
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Callable

from ..places import TopoMap, angle_diff
from ._follow import SONAR_RING_RADIUS
from ._sensed import Sensed

SIDE_SONARS = (7, 15)  # 90 (left) and 270 (right) degrees
SIDES = (90.0, -90.0)  # ... their bearings from the leg's heading
TRACK_S = 2.0  # s of the leg's track kept, to place side readings where they were taken
OPENING_BEYOND_M = 0.6  # a side echo this far past the corridor's wall (or none): an opening
SPECULAR_YAW_DEG = 12.0  # yawed further off the leg, a far side reading is no opening


class SideSonars:
    """The openings each side sonar has found on this leg: (side, m along the leg)."""

    def __init__(self) -> None:
        self._walled = [False, False]  # each side sonar sees a wall now ...
        self.openings: list[tuple[int, float]] = []  # ... (side, m along the leg) it opened
        self._walled_t = [-math.inf, -math.inf]  # when each side last read a wall ...
        self._side_t = [-math.inf, -math.inf]  # ... and its latest reading's time
        self._track: deque[tuple[float, float]] = deque()  # (t, m along the leg), recent cycles
        self._pending: list[float | None] = [None, None]  # an edge read past once, per side
        self.confirm = True  # an opening needs a second reading past the wall (tests: off)
        self.specular_yaw = math.radians(SPECULAR_YAW_DEG)  # (tests: math.inf, off)

    def walled_since(self, along: float) -> tuple[bool, bool]:
        """Whether each side sonar (left, right) reads a wall now and has found no opening
        on this leg since ``along`` metres along it."""
        return tuple(self._walled[i] and not any(side == i and at >= along
                                                 for side, at in self.openings)
                     for i in (0, 1))  # type: ignore[return-value]

    def new_leg(self) -> None:
        self._walled = [False, False]
        self.openings = []
        self._pending = [None, None]
        self._track.clear()

    def watch(self, s: Sensed, along: float, half_width: float, yaw_off: float,
              on_opening: Callable[[], None]) -> None:
        """Note where along the leg each side sonar went from a wall to an opening: between
        its last reading of a wall and its first of the opening, each placed where the robot
        was when it was measured (``on_opening`` is told of each). (The ring sweeps at 2 Hz:
        taken where the robot is when the opening is read, at 1 m/s an edge came out 0.5 m
        late, and robots centred that far past junctions, turned into walls and went round:
        4 of 7 office capture failures.) ``yaw_off`` (rad) is the robot's heading off the
        leg's: past ``specular_yaw`` a far reading is skipped, neither wall nor opening."""
        self._track.append((s.t, along))
        while self._track[0][0] < s.t - TRACK_S:
            self._track.popleft()
        for i, k in enumerate(SIDE_SONARS):
            stamp = s.sonar_t[k] if k < len(s.sonar_t) and math.isfinite(s.sonar_t[k]) else s.t
            if stamp <= self._side_t[i]:
                continue  # the same reading as last cycle
            self._side_t[i] = stamp
            r = s.sonar[k] if k < len(s.sonar) else math.nan
            opening = math.isnan(r) or r + SONAR_RING_RADIUS > half_width + OPENING_BEYOND_M
            if opening and abs(yaw_off) > self.specular_yaw:
                continue  # glanced off the wall, perhaps: no evidence either way
            if opening and self._walled[i]:  # the first reading past the wall: the edge
                self._pending[i] = (self._along_at(self._walled_t[i]) + self._along_at(stamp)) / 2
            edge = self._pending[i]
            if opening and edge is not None and (not self.confirm or not self._walled[i]):
                self.openings.append((i, edge))
                self._pending[i] = None
                on_opening()
            if not opening:
                self._walled_t[i] = stamp
                self._pending[i] = None  # one reading past the wall: a missed echo
            self._walled[i] = not opening

    def _along_at(self, t: float) -> float:
        """Metres along the leg at time ``t``, from the recent cycles (clamped to them)."""
        track = self._track
        if t <= track[0][0]:
            return track[0][1]
        for (t0, a0), (t1, a1) in itertools.pairwise(track):
            if t <= t1:
                return a0 + (a1 - a0) * (t - t0) / (t1 - t0) if t1 > t0 else a1
        return track[-1][1]


def side_openings(tmap: TopoMap, j: int, heading: float) -> list[tuple[int, float]]:
    """(side, width) for each side on which landmark j opens square to a leg on ``heading``,
    by one corridor and nothing else (a diagonal or a door beside it opens the wall
    earlier)."""
    out = []
    for i, side in enumerate(SIDES):
        want = heading + side
        on_side = [o for o in tmap.outlets(j) if abs(angle_diff(o, want)) < 67.5]
        n = tmap.neighbour_towards(j, want)
        corridor = tmap.corridor(j, n) if n is not None else None
        if len(on_side) == 1 and abs(angle_diff(on_side[0], want)) < 1.0 \
                and corridor is not None:
            out.append((i, corridor.width))
    return out
