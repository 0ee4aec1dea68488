"""Heading correction: down a corridor, its vanishing point says which way the robot faces.

The corridor's direction comes from the map (the leg's heading); the depth map's
vanishing point gives the robot's offset from it: where the two walls' lines cross, or,
with one wall in view, where its line meets the horizon, a measurement of twice the
error (the horizon row moves with the camera's pitch). One wall is what a robot close to
the other sees: at seed a town crier drifted to a wall 10 degrees off the corridor, its
filter never corrected (the far wall out of its wall rule) while its one wall said so for
45 s, and it crept along the wall, committed 2 m past a landmark and missed two
(comb-14-s1190035708, seed 11908).
"""

from __future__ import annotations

import math

from ..perception import CameraGeometry, Depth
from ..places import DeadReckoner

LOST_GATE = math.radians(35.0)  # lost, the corridor it is in defines its frame: a wider gate
ONE_WALL_SCALE = 2.0  # one wall's vanishing point: twice the two walls' error (1.5 deg: 3)


def correct_heading(reckoner: DeadReckoner, depth: Depth, geometry: CameraGeometry,
                    leg_radians: float, lost: bool = False, one_wall: bool = True) -> None:
    """Correct the heading filter by the vanishing point: of two walls, or (``one_wall``)
    of the one in view. A lost robot's frame is the corridor it drives down (``_lost``): its
    gate is wider, so the frame comes to the corridor it is in however far off it woke; it
    takes two walls."""
    offset = depth.heading_offset(geometry)
    both = depth.left_wall.wall and depth.right_wall.wall
    if offset is None or not (both or (one_wall and not lost)):
        return
    reckoner.filter.correct(leg_radians + offset, LOST_GATE if lost else None,
                            1.0 if both else ONE_WALL_SCALE)
