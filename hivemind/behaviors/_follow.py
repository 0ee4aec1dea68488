"""Follow-corridor and its four subordinate behaviors (seed 7.5.4, Figure 7.15).

In priority order, highest first:

``avoid-side-impact``
    Active when something is too close beside the robot (the side sonars:
    the camera cannot see there); turns away from it, overriding the rest.
``follow-left-wall``, ``follow-right-wall``
    Active when the depth map's wall rule finds that wall; rotation
    ``alpha1 * v_freespace + alpha2 * (vp_desired - vp_current)``, the
    vanishing point's offset taken as the heading error it means
    (``atan((vp - cx) / f)``), so the robot lines up with the corridor.
``freespace-follower``
    The default: ``alpha * (d_left - d_right)``, towards the side with more
    room. Distances are capped at ``freespace_cap`` (an opening beside the
    robot would otherwise pull it in), and when the robot knows the heading
    of the corridor it is in (its navigator does) a heading-hold term is added
    (an addition to the seed: through a junction neither wall is in view).

All four share the translational velocity
``max(alpha_t * (d_center - d_stop), 0)``, capped at ``max_speed``;
``d_center`` is the nearer of the depth map's centre distance and the front
sonar's (the camera cannot see the last metre).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..control import Behavior, PriorityArbiter, behavior
from ..perception import CameraGeometry, Depth

SONAR_RING_RADIUS = 0.2
LEFT_SONARS = (7, 8)  # +90, +67.5 degrees
RIGHT_SONARS = (15, 14)  # -90, -67.5 degrees
FRONT_SONAR = 11


def _sonar_bearing(k: int) -> float:
    return math.radians(247.5 - 22.5 * k)


@dataclass(frozen=True)
class FollowConfig:
    max_speed: float = 0.7  # m/s
    alpha_t: float = 0.6  # 1/s, translational gain
    d_stop: float = 0.75  # m, stopping distance from the base's centre
    side_clearance: float = 0.45  # m from the base's centre: avoid-side-impact below this
    avoid_rotation: float = 0.8  # rad/s
    alpha1: float = 0.5  # follow-wall: weight of the freespace term
    alpha2: float = 2.0  # follow-wall: rad/s per rad of vanishing point heading error
    alpha_freespace: float = 0.5  # rad/s per m of d_left - d_right
    freespace_cap: float = 2.0  # m
    heading_hold: float = 1.5  # rad/s per rad of heading error (freespace-follower)
    max_rotation: float = 1.2  # rad/s


def side_clearance(sonar: Sequence[float], indices: Sequence[int]) -> float:
    """Nearest lateral distance (m from the base's centre) seen by the given sonars."""
    best = math.inf
    for k in indices:
        if k < len(sonar) and not math.isnan(sonar[k]):
            best = min(best, (sonar[k] + SONAR_RING_RADIUS) * abs(math.sin(_sonar_bearing(k))))
    return best


def front_distance(sonar: Sequence[float]) -> float:
    if len(sonar) > FRONT_SONAR and not math.isnan(sonar[FRONT_SONAR]):
        return sonar[FRONT_SONAR] + SONAR_RING_RADIUS
    return math.inf


class FollowCorridor:
    """The follow-corridor behavior: four sub-behaviors under priority arbitration."""

    NAMES = ("avoid-side-impact", "follow-left-wall", "follow-right-wall", "freespace-follower")

    def __init__(self, geometry: CameraGeometry, config: FollowConfig | None = None) -> None:
        self.geometry = geometry
        self.config = config or FollowConfig()
        self.arbiter = PriorityArbiter(self.NAMES)

    def translation(self, depth: Depth | None, sonar: Sequence[float]) -> float:
        c = self.config
        d_center = min(depth.centre if depth is not None else math.inf, front_distance(sonar))
        if math.isinf(d_center):
            d_center = c.d_stop  # blind: do not move
        return min(c.max_speed, max(c.alpha_t * (d_center - c.d_stop), 0.0))

    def freespace(self, depth: Depth | None) -> float:
        if depth is None:
            return 0.0
        c = self.config
        return c.alpha_freespace * (min(depth.left, c.freespace_cap)
                                    - min(depth.right, c.freespace_cap))

    def step(self, depth: Depth | None, sonar: Sequence[float],
             heading_error: float | None = None) -> Behavior:
        """``heading_error``: robot heading minus the corridor's (rad), when known."""
        c = self.config
        vt = self.translation(depth, sonar)
        left_gap = side_clearance(sonar, LEFT_SONARS)
        right_gap = side_clearance(sonar, RIGHT_SONARS)
        too_close = min(left_gap, right_gap) < c.side_clearance
        away = -c.avoid_rotation if left_gap < right_gap else c.avoid_rotation
        avoid = behavior(too_close, away, vt)
        v_free = self.freespace(depth)
        offset = depth.heading_offset(self.geometry) if depth is not None else None
        wall_turn = (c.alpha1 * v_free - c.alpha2 * offset) if offset is not None else 0.0
        left = behavior(depth is not None and depth.left_wall.wall and offset is not None,
                        self._clip(wall_turn), vt)
        right = behavior(depth is not None and depth.right_wall.wall and offset is not None,
                         self._clip(wall_turn), vt)
        hold = -c.heading_hold * heading_error if heading_error is not None else 0.0
        free = behavior(True, self._clip(v_free + hold), vt)
        return self.arbiter(avoid, left, right, free).behavior

    def _clip(self, w: float) -> float:
        m = self.config.max_rotation
        return max(-m, min(m, w))
