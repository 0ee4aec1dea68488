"""Waiting at an obstacle: a person may move; what does not is given way to, not arrived at.

Stopped down a leg at something the camera sees past (``ArrivalWatch.obstacle_ahead``):
a passerby who has not seen the robot, one who has and is stepping aside, a ball or a
bin too close to a wall to pass. The robot waits ``WAIT_S`` (a person who sees a robot
in the way steps to the wall and, if it still does not fit past, turns back within a few
seconds), then backs off (``GiveWay.back_off``): from there pass-obstacle sees the thing
whole and steers round it on its free side; if it still does not fit, the robot stops
there and waits again. It never takes the thing for the corridor's end, so it never
commits to a landmark there. Each wait and each give-way is an ``obstacle`` event.
"""

from __future__ import annotations

from .. import events

WAIT_S = 6.0  # s stopped at an obstacle before giving way to it


class ObstacleWait:
    """Since when the robot has stood at an obstacle, and how often it gave way to one."""

    def __init__(self) -> None:
        self.since: float | None = None
        self.given_way = 0

    def waited(self, t: float, ahead_m: float) -> bool:
        """Stopped at an obstacle now: True once that has lasted ``WAIT_S``."""
        if self.since is None:
            self.since = t
            events.emit("obstacle", state="waiting", ahead_m=round(ahead_m, 2))
        if t - self.since < WAIT_S:
            return False
        self.since = None
        self.given_way += 1
        events.emit("obstacle", state="giving-way", ahead_m=round(ahead_m, 2))
        return True

    def clear(self) -> None:
        """Not at an obstacle (it moved, or the robot is past it)."""
        if self.since is not None:
            events.emit("obstacle", state="gone")
        self.since = None
