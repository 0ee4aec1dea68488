"""Follow-corridor and its four subordinate behaviors (seed 7.5.4, Figure 7.15).

In priority order, highest first:

``avoid-side-impact``
    Active when something is too close beside the robot (the side sonars:
    the camera cannot see there); turns away from it, overriding the rest.
``pass-obstacle``
    Not one of the seed's: active when something narrow stands in the
    corridor ahead (a ball on its centre line, with room beside it; a wall
    across the corridor is not narrow), it steers into the wider lane beside
    it, slowly, then holds that course for ``pass_hold`` cycles after the
    object has left the camera's view (a "thing" narrower than ``pass_min_width``
    is a few noisy columns, not one), so that the robot gets past instead of
    stopping in front of it for ever. Needs the robot's heading relative to
    the corridor (the pilot's heading filter).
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
sonar's (the camera cannot see the last metre). When the two disagree the way
a failing camera does -- the depth map's centre is the bottom row (the floor
right ahead not recognised: a dim stretch of corridor at seed, its floor dark
and its chroma noise) while the front sonar hears nothing within
``unsure_clear`` -- vision is unsure, and the robot goes by the sonar (seed
7.5.4: the front sonars where vision fails), no faster than ``pass_speed``: a
robot believing the camera crept at 0.1 m/s down such a stretch for minutes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control import Behavior, PriorityArbiter, behavior
from ..perception import CameraGeometry, Depth, DepthConfig, narrow_run

SONAR_RING_RADIUS = 0.2
ROBOT_RADIUS = 0.184  # m, the Magellan's
LEFT_SONARS = (7, 8)  # +90, +67.5 degrees
RIGHT_SONARS = (15, 14)  # -90, -67.5 degrees
FRONT_SONAR = 11
# The depth map's centre is this quantile of its centre third's columns: more of them blocked
# and the centre reads the bottom row.
BLOCKED_SHARE = DepthConfig.region_order


def _sonar_bearing(k: int) -> float:
    return math.radians(247.5 - 22.5 * k)


@dataclass(frozen=True)
class FollowConfig:
    max_speed: float = 0.7  # m/s
    alpha_t: float = 0.6  # 1/s, translational gain
    d_stop: float = 0.75  # m, stopping distance from the base's centre
    side_clearance: float = 0.35  # m from the base's centre: avoid-side-impact below this
    avoid_rotation: float = 0.8  # rad/s
    alpha1: float = 0.5  # follow-wall: weight of the freespace term
    alpha2: float = 2.0  # follow-wall: rad/s per rad of vanishing point heading error
    alpha_freespace: float = 0.5  # rad/s per m of d_left - d_right
    freespace_cap: float = 2.0  # m
    heading_hold: float = 1.5  # rad/s per rad of heading error (freespace-follower)
    max_rotation: float = 1.2  # rad/s
    half_width: float = 0.9  # m, the corridor's (pass-obstacle's lanes)
    pass_lookahead: float = 2.2  # m: obstacles nearer than this are passed
    pass_max_width: float = 0.8  # m: wider than this is a wall, not an obstacle
    pass_min_width: float = 0.1  # m: narrower than this is the camera's noise, not a thing
    # (half the narrowest thing a corridor holds, a ball 0.2 m across; at seed one frame in
    # ten held a "thing" 0-7 cm wide a metre ahead, and each began pass_hold's 2.5 s at
    # pass_speed: the town crier drove at 0.35 m/s for half its run)
    pass_clearance: float = 0.45  # m from the obstacle's edge to the robot's centre
    pass_speed: float = 0.35  # m/s
    pass_hold: int = 25  # cycles of holding the lane once the obstacle is out of view
    unsure_clear: float = 2.0  # m: the front sonar's range beyond which a blocked bottom row
    # is the camera's failure, not a thing (twice the bottom row's 0.94 m)
    sonar_when_unsure: bool = True  # (tests: off)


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

    NAMES = ("avoid-side-impact", "pass-obstacle", "follow-left-wall", "follow-right-wall",
             "freespace-follower")

    def __init__(self, geometry: CameraGeometry, config: FollowConfig | None = None) -> None:
        self.geometry = geometry
        self.config = config or FollowConfig()
        self.arbiter = PriorityArbiter(self.NAMES)
        self._hold = 0  # pass-obstacle: cycles left of holding the lane
        self._side = 0  # pass-obstacle: +1 passing on the left, -1 on the right
        w = geometry.width
        self._thirds_centre = slice(w // 3, w - w // 3)  # the depth map's centre third
        self._centre_cols = np.abs(np.array(
            [geometry.bearing_of_column(c) for c in range(geometry.width)])) <= math.radians(10)

    def reset(self) -> None:
        """Forget a pass in progress (the robot has turned: that obstacle is elsewhere)."""
        self._hold = 0
        self._side = 0

    @property
    def passing(self) -> bool:
        """Whether pass-obstacle has the robot off the centre line (steering or holding)."""
        return self._hold > 0

    def room(self, depth: Depth | None, sonar: Sequence[float]) -> float:
        """Metres the robot may still drive ahead: ``d_center`` past ``d_stop`` (0 blind)."""
        c = self.config
        ahead = front_distance(sonar)
        if self.vision_unsure(depth, ahead):
            return min(ahead - c.d_stop, c.pass_speed / c.alpha_t)
        d_center = min(depth.centre if depth is not None else math.inf, ahead)
        if math.isinf(d_center):
            return 0.0  # blind: do not move
        return max(d_center - c.d_stop, 0.0)

    def vision_unsure(self, depth: Depth | None, ahead: float) -> bool:
        """The depth map's centre reads the bottom row (its columns blocked: the floor right
        ahead is not floor to the camera) while the front sonar hears nothing within
        ``unsure_clear``."""
        c = self.config
        if depth is None or not c.sonar_when_unsure or ahead <= c.unsure_clear:
            return False
        centre = depth.blocked[self._thirds_centre]
        return bool(centre.size) and float(np.mean(centre)) > BLOCKED_SHARE

    def translation(self, depth: Depth | None, sonar: Sequence[float]) -> float:
        c = self.config
        return min(c.max_speed, c.alpha_t * self.room(depth, sonar))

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
        passing = self._pass(depth, heading_error, vt)
        return self.arbiter(avoid, passing, left, right, free).behavior

    def obstacle(self, depth: Depth, heading_error: float
                 ) -> tuple[float, float, float, float, float] | None:
        """Something narrow in the robot's path ahead: (distance, lateral min, lateral max,
        room on its left, room on its right), lateral measured in the corridor's direction
        from the robot; None if the path is clear or what blocks it is wide (a wall)."""
        c = self.config
        cos_d, sin_d = math.cos(heading_error), math.sin(heading_error)
        x = depth.x * cos_d - depth.y * sin_d
        y = depth.x * sin_d + depth.y * cos_d
        ok = np.isfinite(x) & ~depth.blocked
        path = ok & (np.abs(y) < ROBOT_RADIUS + 0.15) & (x < c.pass_lookahead)
        if int(path.sum()) < 2:
            return None
        j0 = int(np.argmin(np.where(path, x, np.inf)))
        d0 = float(x[j0])
        run = narrow_run(x, y, depth.blocked, j0, c.pass_max_width)
        if run is None:
            return None
        a, b = run
        ys = y[a:b + 1]
        lo, hi = float(ys.min()), float(ys.max())
        if hi - lo < c.pass_min_width:
            return None
        # Room beside it: up to the nearest thing on that side around the same range.
        side = ok & (x >= d0 - 0.6) & (x <= d0 + 0.8)
        left = y[side & (y > hi + 0.05)]
        right = y[side & (y < lo - 0.05)]
        room_left = (float(left.min()) if len(left) else c.half_width) - hi
        room_right = lo - (float(right.max()) if len(right) else -c.half_width)
        return (d0, lo, hi, room_left, room_right)

    def _pass(self, depth: Depth | None, heading_error: float | None, vt: float) -> Behavior:
        c = self.config
        if heading_error is None:
            self._hold = 0
            return behavior(False)
        found = self.obstacle(depth, heading_error) if depth is not None else None
        if found is None:
            if self._hold <= 0:
                return behavior(False)
            self._hold -= 1  # out of view beside the robot: keep the lane, parallel
            return behavior(True, self._clip(-2.0 * heading_error), min(c.pass_speed, vt))
        d0, lo, hi, room_left, room_right = found
        need = 2 * ROBOT_RADIUS + 0.1
        if max(room_left, room_right) < need:
            self._hold = 0
            return behavior(False)  # no way past: follow-corridor stops in front of it
        # Choose a side once, and keep it while passing (the lanes are often equal).
        keep = self._hold > 0 and (room_left if self._side > 0 else room_right) >= need
        if not keep:
            self._side = 1 if room_left >= room_right else -1
        if self._side > 0:
            lane = hi + min(c.pass_clearance, room_left / 2)
        else:
            lane = lo - min(c.pass_clearance, room_right / 2)
        want = math.atan2(lane, max(d0 - 0.6, 0.3))  # be beside it by the time it is reached
        want = max(-math.radians(35), min(math.radians(35), want))
        self._hold = c.pass_hold
        # Speed from what is beyond the obstacle, not the obstacle itself.
        beyond = depth.range[self._centre_cols & ~(depth.x < d0 + 0.35)] if depth is not None \
            else np.array([])
        far = float(np.min(beyond)) if len(beyond) else c.pass_lookahead
        v = min(c.pass_speed, max(c.alpha_t * (far - c.d_stop), 0.0))
        return behavior(True, self._clip(2.0 * (want - heading_error)), v)

    def _clip(self, w: float) -> float:
        m = self.config.max_rotation
        return max(-m, min(m, w))
