"""Arrivals: what starts one on a leg, what refuses it, and the record of one committed.

An arrival starts when ``landmark?`` rises (once the robot has left the last landmark and
``landmark?`` has been false since, so a long opening is one arrival), when the robot has
dead-reckoned the length of a corridor whose next landmark cannot be seen from this
direction, or when the robot has stopped at a wall. One the localizer finds implausible
(no landmark ahead near where the robot is) is refused: an obstacle it cannot pass is no
wall. A refused ``landmark?`` that never falls arms the arrival once a landmark is
plausible ahead (the opening ran on into it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..perception import Depth, Features
from ..places import Walls
from ._follow import FollowCorridor
from ._sensed import Sensed

WALL_GIVE_UP_S = 3.0  # arrivals at a wall refused this long: take the likeliest landmark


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


class WallStop:
    """How long follow-corridor has held the robot stopped at what is ahead."""

    def __init__(self) -> None:
        self.since: float | None = None

    def held(self, follow: FollowCorridor, depth: Depth | None, s: Sensed, hold: float) -> bool:
        """Stopped (by follow-corridor, and in fact) for ``hold`` seconds now."""
        blocked = follow.translation(depth, s.sonar) < 0.02 and abs(s.velocity[0]) < 0.02
        if not blocked:
            self.since = None
            return False
        if self.since is None:
            self.since = s.t
        return s.t - self.since >= hold

    def stuck(self, t: float, wall_stop_time: float) -> bool:
        """Held at a wall where no landmark should be for ``WALL_GIVE_UP_S`` past the wall
        stop (a refusal leaves the stop's clock running): dead reckoning has drifted past
        one; take the likeliest rather than push at the wall for ever."""
        return self.since is not None and t - self.since >= wall_stop_time + WALL_GIVE_UP_S


class ArrivalTrigger:
    """Whether ``landmark?`` may start an arrival (armed), and the arrivals refused."""

    def __init__(self) -> None:
        self.armed = False
        self.refused = 0
        self._refused_opening = False  # landmark? refused as too early and not fallen since

    def new_leg(self) -> None:
        self._refused_opening = False

    def watch(self, landmark: bool, opening_ran_on: Callable[[], bool]) -> None:
        """Arm once ``landmark?`` is false; or, while a refused one stays true, once
        ``opening_ran_on`` says the opening has run on into a plausible landmark."""
        if not landmark or self._refused_opening and opening_ran_on():
            self.armed = True
        if self.armed:
            self._refused_opening = False

    def refuse(self, cause: str) -> None:
        self.refused += 1
        self.armed = False
        self._refused_opening = cause == "landmark?"


def seen_walls(f: Features) -> Walls:
    """The walls the delayed detectors (and the front sonar) saw where the robot is."""
    d = f.delayed
    return Walls(ahead=bool(d.ahead) or f.sonar_ahead,
                 left=d.left is not False, right=d.right is not False)
