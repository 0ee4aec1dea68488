"""Emulated Magellan bases wired to the world: each robot's rFLEX on its own pty.

``EmulatedBase`` is one robot's base: a ``firmware_emu.BaseController`` whose
``Hardware`` is the robot's body in the ``World`` (``WorldHardware``: motor
setpoints in as velocity targets; wheel odometry with the body's noise model,
sonar, bumpers and battery out), served on a ``PtyHost``.

``BaseServer`` runs a world and its bases in real time in one thread: it
sleeps in ``select`` on the ptys until the next physics step or the next
output a base owes, services every base whenever a client writes (so a command
reaches the body before the next step), and steps the world on schedule. For
lockstep runs (tests, simulated time) see ``hil.testing.rflex.Lockstep``.
"""

from __future__ import annotations

import logging
import math
import select
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from firmware_emu.controller import BaseConfig, BaseController, Counters
from firmware_emu.pty_host import PtyHost
from hil.world.pybullet_world import World

log = logging.getLogger(__name__)


def physics_rate(control_hz: int, at_least: int = 240) -> int:
    """The smallest multiple of ``control_hz`` that is >= ``at_least`` (the world
    needs an integer number of physics steps per control step)."""
    return control_hz * max(1, -(-at_least // control_hz))


class WorldHardware:
    """``firmware_emu.Hardware`` backed by one robot of a ``World``."""

    def __init__(self, world: World, robot_id: int) -> None:
        self.world = world
        self.robot_id = robot_id
        self.body = world.robot(robot_id)
        self._target = (math.nan, math.nan)

    def run(self, v_mps: float, w_radps: float, dt: float) -> None:
        if (v_mps, w_radps) != self._target:
            self._target = (v_mps, w_radps)
            self.body.set_velocity_targets(v_mps, w_radps)

    def odometry(self) -> tuple[float, float]:
        return self.body.odometry()

    def velocity(self) -> tuple[float, float]:
        return self.body.measured_velocity()

    def sonar(self, indices: Sequence[int]) -> Sequence[float]:
        return [float(r) for r in self.world.sonar(self.robot_id, list(indices))]

    def bumpers(self) -> Sequence[bool]:
        return [bool(b) for b in self.world.bumpers(self.robot_id)]

    def battery_voltage(self) -> float:
        return self.body.battery_voltage()


class EmulatedBase:
    """One robot's emulated rFLEX base on a pty."""

    def __init__(self, world: World, robot_id: int, *, link: str | Path | None = None,
                 config: BaseConfig | None = None) -> None:
        self.robot_id = robot_id
        self.hardware = WorldHardware(world, robot_id)
        self.controller = BaseController(config, self.hardware)
        self.host = PtyHost(self.controller, link=link, name=f"robot{robot_id}")

    @property
    def path(self) -> str:
        return self.host.path

    @property
    def link(self) -> Path | None:
        return self.host.link

    @property
    def bytes_received(self) -> int:
        return self.controller.bytes_received

    @property
    def counters(self) -> Counters:
        return self.controller.counters

    def service(self, now: float) -> int:
        return self.host.service(now)

    def info(self) -> dict[str, Any]:
        c = self.controller.config
        return {"robot": self.robot_id, "tty": self.path,
                "link": str(self.link) if self.link else None, "baud": c.baud,
                "output_mode": c.output_mode.value,
                "brake_at_power_on": "engaged" if c.brake_at_power_on else "released",
                "watchdog_s": c.watchdog_s, "bumper_style": c.bumper_style,
                "units": {"trans_per_m": c.trans_units_per_m, "rot_per_rad": c.rot_units_per_rad,
                          "sonar_per_m": c.sonar_units_per_m}}

    def close(self) -> None:
        self.host.close()


def open_bases(world: World, run_dir: Path | None, config: BaseConfig | None = None
               ) -> list[EmulatedBase]:
    """An ``EmulatedBase`` per robot of the world, linked as ``RUN/robotN.tty``."""
    bases: list[EmulatedBase] = []
    try:
        for body in world.robots:
            link = run_dir / f"robot{body.robot_id}.tty" if run_dir is not None else None
            bases.append(EmulatedBase(world, body.robot_id, link=link, config=config))
    except BaseException:
        for b in bases:
            b.close()
        raise
    return bases


@dataclass
class ServeStats:
    steps: int = 0
    late_steps: int = 0  # steps that started more than one period late
    resyncs: int = 0  # times the schedule was reset after falling far behind
    services: int = 0
    lost_s: float = 0.0  # real time the world skipped at resyncs: sim time drivers never saw
    wall_s: float = 0.0  # real time served so far
    sim_s: float = 0.0  # the world's time: wall_s less what was lost, less any lag

    def asdict(self) -> dict[str, float]:
        return {"wall_s": round(self.wall_s, 3), "sim_s": round(self.sim_s, 3),
                "lost_s": round(self.lost_s, 3), "steps": self.steps,
                "late_steps": self.late_steps, "resyncs": self.resyncs}


LOST_WARN_S = 0.25  # a resync that skips this much real time is worth a warning


class BaseServer:
    """Run a world and its bases in real time (see the module docstring)."""

    def __init__(self, world: World, bases: list[EmulatedBase], *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.world = world
        self.bases = bases
        self.clock = clock
        self.stats = ServeStats()
        self.on_step: Callable[[float], None] | None = None  # called after each world step
        self.warn: Callable[[str], None] | None = None  # told when sim time is lost

    def run(self, should_stop: Callable[[], bool], *, duration: float | None = None) -> None:
        dt = self.world.control_dt
        start = self.clock()
        next_step = start + dt
        fds = [b.host.fileno() for b in self.bases]
        for b in self.bases:
            b.service(start)
        while not should_stop():
            now = self.clock()
            if duration is not None and now - start >= duration:
                break
            deadlines = [next_step] + [d for b in self.bases
                                       if (d := b.host.next_deadline()) is not None]
            timeout = min(deadlines) - now
            if timeout > 0:
                select.select(fds, [], [], min(timeout, 0.1))
                now = self.clock()
            for b in self.bases:
                b.service(now)
            self.stats.services += 1
            if now >= next_step:
                if now - next_step > dt:
                    self.stats.late_steps += 1
                self.world.step()
                self.stats.steps += 1
                next_step += dt
                if now - next_step > 0.25:  # far behind (machine stalled): do not race
                    self._resync(now - next_step)
                    next_step = now + dt
                self.stats.wall_s, self.stats.sim_s = now - start, self.world.time
                if self.on_step is not None:
                    self.on_step(now)

    def _resync(self, skipped: float) -> None:
        """Give up ``skipped`` seconds of real time: the world jumps, drivers see its clock
        and odometry pause. Counted, and said, so that a loaded machine is never silent."""
        self.stats.resyncs += 1
        self.stats.lost_s += skipped
        if self.warn is not None and skipped >= LOST_WARN_S:
            self.warn(f"warning: the world fell {skipped:.2f} s behind real time (the machine "
                      f"is busy); {self.stats.lost_s:.2f} s lost so far, in "
                      f"{self.stats.resyncs} jump{'s' if self.stats.resyncs > 1 else ''}")
