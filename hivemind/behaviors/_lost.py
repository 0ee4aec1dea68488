"""Lost: a robot switched on not knowing its heading (and perhaps its landmark) finds both.

Theory of operation
===================

Switched on (``waking``) it listens to its sonar ring for ``WAKE_S`` (the ring sweeps at
2 Hz), takes the building's axes from it (``corridor_axis``: the nearest echo lies along a
wall's normal) and makes the way along them with the most room heading 0 of its *working
frame*. While the team's task wants it to stand (``stand``, set by the team program from
``Activity.lost_stands``: the sentry's exit not yet held by a placed teammate) it stays
waking, listening, where it stands. Then it drives legs as the pilot always does, on the
working frame, and every arrival it commits goes to the ``GlobalLocalizer``
(``hivemind.places``), which holds the joint belief over (frame offset, landmark).

After each arrival the pilot adopts the likeliest hypothesis (its heading filter is turned
by the change of offset, its landmark set), so it plans its next leg on the map as that
hypothesis has it: a way out of the landmark the map gives there, if the walls seen agree
with the map's at it, else the opening seen (ahead, left, right, or back). Legs while lost
never end by dead reckoning or the map's corridor lengths, and are never refused as
implausible: those are the map's words for where the robot is, which it does not know.
When the belief has converged the robot is ``localized``: it emits the event (landmark, p)
and the team program takes it back.

A lost robot has no map position to refuse a false ``landmark?`` with, and at ``seed`` the
camera gives plenty: a person or the intruder standing down the corridor reads as a wall
ahead, and a side wall the detectors miss as an opening (U-9-s1020030604: three stops in
8 m of plain corridor behind the intruder, each read as a T's end, and the robot localized
6 m wrong). So the sonar ring checks what the camera saw where the robot stands
(``sonar_checked``): a side whose sonar reads a wall, and found no opening over the stretch
the detectors' reading came from (``CHECKED_STRETCH_M``: the robot stops a metre past an
opening's edge, and may be past a narrow one), is a wall (an echo is a wall; its absence
may be a dropout or a specular miss, and says nothing), and a wall ahead
needs an echo within ``AHEAD_ECHO_M`` (square ahead, where no specular miss happens). A stop
that comes out a plain corridor is no arrival: the robot drives on down its leg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .. import events
from ..places import GlobalLocalizer, Hypothesis, RelocalizeConfig, TopoMap, Walls, angle_diff
from ..places._relocalize import rotate

FloatArray = npt.NDArray[np.float64]

WAKE_S = 1.2  # s of sonar listened to before the corridor's axis is taken
FAR_M = 5.0  # what a sonar that heard no echo counts as
AHEAD_ROOM_M = 1.5  # far pairs: this much room ahead and behind, the robot faces down the corridor
# m from the ring's centre: a wall ahead at a lost stop is this near (centred half a corridor
# short of it: 0.9-1 m; the detectors' wall ahead is within 1.35 m), and a little over
AHEAD_ECHO_M = 2.0
# m of the leg behind a lost stop that its side walls are checked on: the detectors' delay
# (their window's middle, 2.5 m) and the metre the robot drives on past an opening's edge
CHECKED_STRETCH_M = 3.5


def seen_text(seen: Walls) -> str:
    """Walls as the events write them: ahead, left, right; "w" a wall, "-" open."""
    return "".join("w" if wall else "-" for wall in seen.as_tuple())


def sonar_checked(seen: Walls, walled: tuple[bool, bool], front_m: float) -> Walls:
    """The camera's walls at a lost stop, checked by the sonar ring: a side the side sonar
    reads a wall on (``walled``: and no opening on the stretch checked) is a wall, and a
    wall ahead needs the front sonar's echo within ``AHEAD_ECHO_M`` (``front_m``: inf for
    none)."""
    return Walls(ahead=seen.ahead and front_m <= AHEAD_ECHO_M,
                 left=seen.left or walled[0], right=seen.right or walled[1])


def sonar_bearing(k: int) -> float:
    """Sonar k's bearing from straight ahead, degrees counter-clockwise."""
    return 247.5 - 22.5 * k


def corridor_axis(sonar: Sequence[float], nearest_echo: bool = True) -> float:
    """The bearing (deg from ahead) of a way along the building's axes with room down it.

    The axes come from the nearest echo: the shortest range in the ring lies along the
    nearest wall's normal, and the corridors run along that normal or across it (the
    working frame need only be one of the map's 45-degree offsets). The ring's far pairs
    are no axis: a beam at a wall off its normal by more than the critical angle hears
    nothing (specular, ``seed`` realism's smooth walls), so the pair of far readings the
    robot once took for the corridor it stood in was two oblique beams 22.5 degrees off
    it (office-10-s750022500: it drove into the wall and never localized). Of the four
    ways along the axes the one with the most room is taken, the nearest ahead among
    equals. Robots at random poses on nu-3west, frame off the map's axes by more than 15
    degrees: at ``seed`` 48 of 60 with the far pairs, 9 with the nearest echo; at
    ``ideal`` 26 and 13. ``nearest_echo=False``: the far pairs (the tests' baseline)."""
    n = len(sonar)
    if n < 2:
        return 0.0
    far = [FAR_M if not math.isfinite(r) else r for r in sonar]
    if not nearest_echo:
        return _far_pair_axis(far)
    nearest = min(range(n), key=lambda k: far[k])
    if far[nearest] >= FAR_M:
        return 0.0  # nothing heard: no axis to take
    normal = sonar_bearing(nearest)

    def room(way: float) -> tuple[float, float]:
        k = min(range(n), key=lambda i: abs(angle_diff(sonar_bearing(i), way)))
        return (far[k], -abs(angle_diff(way, 0.0)))

    return angle_diff(max((normal + 90.0 * q for q in range(4)), key=room), 0.0)


def _far_pair_axis(far: list[float]) -> float:
    """The bearing (deg, within 90 of ahead) along which the ring reads room both ways."""
    n, half = len(far), len(far) // 2

    def room(k: int) -> tuple[float, float]:
        return (min(far[k], far[(k + half) % n]), -abs(angle_diff(sonar_bearing(k), 0.0)))

    if room(n * 11 // 16)[0] >= AHEAD_ROOM_M:
        return 0.0
    bearing = angle_diff(sonar_bearing(max(range(n), key=room)), 0.0)
    return angle_diff(bearing, 180.0) if abs(bearing) > 90.0 else bearing


class Lost:
    """A lost robot's state: its global belief and the frame offset it has adopted."""

    def __init__(self, tmap: TopoMap, told: int | None, config: RelocalizeConfig,
                 since: float | None = None) -> None:
        self.map = tmap
        self.belief = GlobalLocalizer(tmap, told, config)
        self.frame = 0.0  # deg: the offset adopted (the likeliest), working -> pilot frame
        self.since = since  # when it woke (its first cycle)
        self.told = told
        # The team's task may want it to stand where it woke for now (``Activity.lost_stands``):
        # it stays ``waking``, listening, and takes the axes once it may go.
        self.stand = False
        self.sonar_checks = True  # the ring checks the camera's walls at a stop (tests: off)

    def woken(self, t: float) -> bool:
        """Whether it has listened long enough to take the axes, and may go."""
        if self.since is None:
            self.since = t
        return t - self.since >= WAKE_S and not self.stand

    def arrive(self, k: FloatArray, heading: float, seen: Walls) -> tuple[Hypothesis, float]:
        """An arrival measured in the pilot's frame; the likeliest hypothesis after it and the
        turn (deg) the pilot's frame takes to be that hypothesis's."""
        early, late = self.belief.early, self.belief.late
        best = self.belief.arrive(rotate(k, -self.frame), heading - self.frame, seen)
        turn = angle_diff(best.offset, self.frame)
        self.frame = best.offset
        doubt = self.belief.doubt  # why a likely hypothesis is not yet a fix, if it is not
        events.emit("relocalizing", at=self.map.names[best.landmark],
                    p=round(best.probability, 3), arrivals=self.belief.arrivals,
                    heading=round((heading + turn) % 360.0, 1),
                    seen=seen_text(seen),
                    residual_m=doubt.residual_m if doubt else None,
                    limit_m=doubt.limit_m if doubt else None,
                    doubted=doubt.doubted if doubt else None,
                    early_stop=self.belief.early > early,  # the last arrival taken back
                    late_stop=self.belief.late > late,  # the one after the landmark dropped
                    fork=self.belief.fork is not None)  # two close stops: both readings held
        return best, turn

    def next_heading(self, at: int, heading: float, seen: Walls) -> float:
        """A way on from landmark ``at`` arrived at on ``heading`` (the pilot's frame)."""
        expected = self.map.expected_walls(at, heading)
        if expected == seen:
            back = (heading + 180.0) % 360.0
            ways = [o for o in self.map.outlets(at)[:len(self.map.neighbours(at))]
                    if abs(angle_diff(o, back)) > 22.5]
            if ways:
                return min(ways, key=lambda o: abs(angle_diff(o, heading)))
        for opening, turn in ((seen.ahead, 0.0), (seen.left, 90.0), (seen.right, -90.0)):
            if not opening:
                return (heading + turn) % 360.0
        return (heading + 180.0) % 360.0
