"""Where the status display draws things: robots on the map, and the target's colour.

Theory of operation. A robot shares four values for the console only (seed
7.7): its *source node* (the landmark behind it), its *destination
node* (the one it is heading for) and its base odometry ``base_x``, ``base_y``
(mm, in whatever frame its odometry has). The console does not assume the
odometry frame: it keeps, per robot, an *anchor* (the odometry reading when the
source node last changed, or when it first heard the robot, taken to be at its
source then), and the distance travelled since the anchor is the robot's
progress along the straight line from source to destination, clamped to the
line's length. The heading drawn is the direction from source to destination;
a robot with no destination (or one equal to its source) is drawn at its
source node without a heading. Headings are the world's: degrees
counter-clockwise from west (0 west, 90 south).

The target's corridor (the two landmarks nearest the object, from
``role_locations``) is coloured as in seed 7.6.2: green once the team knows
where the object of ``find`` is; for ``sentry``, blue while some of the live
robots see the intruder and red when all of them do, grey (its last known
place) while none does.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

from hivemind.places import TopoMap


@dataclass(frozen=True)
class Placement:
    x: float
    y: float
    heading: float | None  # degrees, world convention; None when unknown
    how: str  # "corridor" (between two nodes) or "node" (at its source)


def heading_between(ax: float, ay: float, bx: float, by: float) -> float:
    """World heading from (ax, ay) to (bx, by): degrees counter-clockwise from west."""
    return math.degrees(math.atan2(by - ay, bx - ax)) % 360.0


def travelled_m(anchor: tuple[int, int] | None, odom: tuple[int, int] | None) -> float:
    """Metres between two odometry readings in mm (0 when either is unknown)."""
    if anchor is None or odom is None:
        return 0.0
    return math.hypot(odom[0] - anchor[0], odom[1] - anchor[1]) / 1000.0


def place(m: TopoMap, source: int | None, dest: int | None, travelled: float) -> Placement | None:
    """The believed position of a robot, or None if the map does not have its source."""
    src = m.landmark(source)
    if src is None:
        return None
    dst = m.landmark(dest)
    if dst is None or dest == source:
        return Placement(src.x, src.y, None, "node")
    length = math.dist((src.x, src.y), (dst.x, dst.y))
    f = min(max(travelled, 0.0) / length, 1.0) if length > 0 else 0.0
    return Placement(
        src.x + f * (dst.x - src.x),
        src.y + f * (dst.y - src.y),
        heading_between(src.x, src.y, dst.x, dst.y),
        "corridor",
    )


@dataclass(frozen=True)
class TargetLook:
    colour: str  # "green", "blue", "red" or "grey"
    state: str  # "found", "some", "all", "remembered"


def target_look(activity: str | None, seers: Collection[int],
                alive: Collection[int]) -> TargetLook | None:
    """How to draw the target's corridor, or None to leave it undrawn."""
    live_seers = [r for r in seers if r in alive]
    if activity == "sentry":
        if live_seers and len(live_seers) == len(alive):
            return TargetLook("red", "all")
        if live_seers:
            return TargetLook("blue", "some")
        return TargetLook("grey", "remembered")
    if activity == "find":
        return TargetLook("green", "found")
    return None
