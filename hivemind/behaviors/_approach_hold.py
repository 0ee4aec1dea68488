"""Holding an approach back: close in on a target, but stop short as follow-corridor would.

A person the robot drove into would be pushed along, and a teammate behind it shoved.
An approach that something ahead holds back for long has stalled (a corner between the
robot and a target round a bend, a teammate in front): the way to the target is along
the corridors, not straight at it.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..control import Behavior, behavior
from ..perception import Depth
from ._follow import FollowCorridor

APPROACH_WANTS = 0.1  # m/s: an approach this eager ...
APPROACH_HELD = 0.03  # ... held to this by what is ahead ...
APPROACH_STALL_S = 3.0  # ... this long has stalled (``Pilot.approach_stalled``)


class ApproachHold:
    """Since when an eager approach has been held back by what is ahead."""

    def __init__(self) -> None:
        self.since: float | None = None

    def hold(self, appr: Behavior, follow: FollowCorridor, depth: Depth | None,
             sonar: Sequence[float], now: float) -> Behavior:
        """``appr`` no faster than follow-corridor would drive towards what is ahead."""
        if not appr.active:
            self.since = None
            return appr
        room = follow.translation(depth, sonar)
        held = appr.motor.translation > APPROACH_WANTS and room < APPROACH_HELD
        self.since = (self.since if self.since is not None else now) if held else None
        return behavior(True, appr.motor.rotation, min(appr.motor.translation, room))

    def stalled(self, now: float) -> bool:
        return self.since is not None and now - self.since >= APPROACH_STALL_S
