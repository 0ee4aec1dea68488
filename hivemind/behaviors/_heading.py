"""Heading correction: down a corridor, its vanishing point says which way the robot faces.

The corridor's direction comes from the map (the leg's heading); the depth map's
vanishing point, seen only between two walls, gives the robot's offset from it.
"""

from __future__ import annotations

from ..perception import CameraGeometry, Depth
from ..places import DeadReckoner


def correct_heading(reckoner: DeadReckoner, depth: Depth, geometry: CameraGeometry,
                    leg_radians: float) -> None:
    """Correct the heading filter by the vanishing point, with a wall on either side."""
    offset = depth.heading_offset(geometry)
    if offset is not None and (depth.left_wall.wall and depth.right_wall.wall):
        reckoner.filter.correct(leg_radians + offset)
