"""Approach, turn-to and unwedge (seed 7.5.1-7.5.3).

``approach(role)``
    Keeps the target bound to ``role`` centred: ``v_rot = alpha_r (f_width/2 -
    r_x)`` and ``v_trans = max(alpha_t (y_stop - r_y), 0)``, never backing off.
    The seed stops the target at the image's middle row (``f_height / 2``);
    with the testbed's low, tilted camera that is 2.3 m away, so ``y_stop`` is
    the tracker's near-object row instead (the target's centre at
    ``near_distance``) plus a few pixels, and the robot stops just after
    ``near-object?`` turns true.
``turn-to(heading)``
    A ballistic turn in place to an absolute heading: no translation, rotation
    towards the goal (proportional, within a minimum and a maximum rate), done
    when the heading is within ``tolerance``.
``unwedge``
    ``stuck? = true-time(vel_t < vel_min) > t_stuck``, counted only while some
    behavior asks to drive forward (a robot turning in place or waiting at a
    wall is not stuck); then an open-loop turn for ``turn_time`` towards the
    side with more room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..control import INACTIVE, Behavior, TrueTime, behavior
from ..perception import CameraGeometry, TrackerPool
from ..roles import RoleLike, role


@dataclass(frozen=True)
class ApproachConfig:
    alpha_r: float = 0.012  # rad/s per pixel (at 160 px wide)
    alpha_t: float = 0.02  # m/s per pixel (at 120 px high)
    max_speed: float = 0.5
    stop_margin_px: float = 3.0  # aim this far below the near row (at 120 px high), so the
    # proportional approach gets there instead of creeping up to it for ever


def approach(r: RoleLike, trackers: TrackerPool, geometry: CameraGeometry,
             config: ApproachConfig | None = None) -> Behavior:
    """The approach behavior on role ``r``; inactive unless its target is seen."""
    c = config or ApproachConfig()
    rr = role(r)
    if not trackers.see_object() & rr.bit:
        return INACTIVE
    tracker = trackers.pool.lookup(rr)
    if tracker is None or tracker.cluster is None:
        return INACTIVE
    x, y = tracker.cluster.mean[0], tracker.cluster.mean[1]
    w_scale = 160.0 / geometry.width
    h_scale = 120.0 / geometry.height
    rot = c.alpha_r * w_scale * (geometry.cx - x)
    y_stop = tracker.near_row + c.stop_margin_px / h_scale
    trans = min(c.max_speed, max(c.alpha_t * h_scale * (y_stop - y), 0.0))
    return behavior(True, rot, trans)


@dataclass(frozen=True)
class TurnConfig:
    gain: float = 3.0  # rad/s per rad
    min_rate: float = 0.25  # rad/s
    max_rate: float = 1.5
    tolerance: float = math.radians(2.0)


class TurnTo:
    def __init__(self, config: TurnConfig | None = None) -> None:
        self.config = config or TurnConfig()
        self.goal: float | None = None
        self.done = True

    def start(self, heading: float) -> None:
        """Turn to ``heading`` (rad, absolute)."""
        self.goal = heading
        self.done = False

    def step(self, heading: float) -> Behavior:
        if self.goal is None or self.done:
            return INACTIVE
        c = self.config
        err = math.remainder(self.goal - heading, 2 * math.pi)
        if abs(err) <= c.tolerance:
            self.done = True
            return INACTIVE
        rate = min(c.max_rate, max(c.min_rate, c.gain * abs(err)))
        return behavior(True, math.copysign(rate, err), 0.0)


@dataclass(frozen=True)
class UnwedgeConfig:
    vel_min: float = 0.03  # m/s
    t_stuck: float = 1.5  # s
    wants: float = 0.05  # m/s: a commanded speed above this is "asking to drive"
    turn_rate: float = 1.0  # rad/s
    turn_time: float = 1.2  # s


class Unwedge:
    def __init__(self, config: UnwedgeConfig | None = None) -> None:
        self.config = config or UnwedgeConfig()
        self._stuck_time = TrueTime()
        self._until = -math.inf
        self._direction = 1.0
        self.count = 0

    def stuck(self, now: float, commanded_v: float, measured_v: float) -> bool:
        c = self.config
        slow = commanded_v > c.wants and abs(measured_v) < c.vel_min
        return self._stuck_time.update(now, slow) > c.t_stuck

    def step(self, now: float, commanded_v: float, measured_v: float, room_left: float,
             room_right: float) -> Behavior:
        c = self.config
        if now < self._until:
            return behavior(True, self._direction * c.turn_rate, 0.0)
        if self.stuck(now, commanded_v, measured_v):
            self._direction = 1.0 if room_left >= room_right else -1.0
            self._until = now + c.turn_time
            self._stuck_time.reset()
            self.count += 1
            return behavior(True, self._direction * c.turn_rate, 0.0)
        return INACTIVE
