"""Run hivemind's pilot in-process against a ``World``: no robot processes, fully deterministic.

The robot side sees only what its drivers would give it (``hivemind.behaviors.Sensed``):
the camera frame, the wheel odometry integrated into a pose the way the base driver does
(midpoint rule), the measured velocity, the 16 sonar ranges and the bumpers. The testbed side
keeps the ground truth for checking. One cycle is 0.1 s of world time (10 Hz control).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from hil.world import World
from hivemind.behaviors import Pilot, Sensed


@dataclass
class CycleLog:
    cycles: int = 0
    pilot_seconds: list[float] = field(default_factory=list)  # perf_counter per pilot cycle
    bumps: int = 0  # cycles with a bumper pressed


class InProcessRobot:
    def __init__(self, world: World, robot_id: int, pilot: Pilot, cycle_hz: float = 10.0
                 ) -> None:
        self.world = world
        self.robot_id = robot_id
        self.body = world.robot(robot_id)
        self.pilot = pilot
        self.steps_per_cycle = int(round(world.control_hz / cycle_hz))
        self.dt = self.steps_per_cycle / world.control_hz
        self.log = CycleLog()
        self._pose = (0.0, 0.0, 0.0)
        self._last_odo = self.body.odometry()

    def _odometry_pose(self) -> tuple[float, float, float]:
        dist, rot = self.body.odometry()
        d = dist - self._last_odo[0]
        dth = rot - self._last_odo[1]
        self._last_odo = (dist, rot)
        x, y, th = self._pose
        mid = th + dth / 2
        self._pose = (x + d * math.cos(mid), y + d * math.sin(mid), th + dth)
        return self._pose

    def sense(self) -> Sensed:
        w, rid = self.world, self.robot_id
        return Sensed(t=w.time, image=w.render_camera(rid), odometry=self._odometry_pose(),
                      velocity=self.body.measured_velocity(),
                      sonar=tuple(float(v) for v in w.sonar(rid)),
                      bumpers=tuple(bool(b) for b in w.bumpers(rid)))

    def cycle(self) -> tuple[float, float]:
        sensed = self.sense()
        t0 = time.perf_counter()
        v, omega = self.pilot.cycle(sensed)
        self.log.pilot_seconds.append(time.perf_counter() - t0)
        self.body.set_velocity_targets(v, omega)
        for _ in range(self.steps_per_cycle):
            self.world.step()
        self.log.cycles += 1
        if any(sensed.bumpers):
            self.log.bumps += 1
        return (v, omega)
