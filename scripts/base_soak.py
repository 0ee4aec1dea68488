#!/usr/bin/env python3
"""Soak: the robot-side base driver commanding an emulated base over a real pty.

A world with one robot and its emulated rFLEX base runs in real time
(``hil.devices.rflex_base.BaseServer``); in the same loop ``hivemind.drivers.rflex_base.RflexBase``
sends a new velocity command every 100 ms (a slow back-and-forth, turning, so
the robot stays near its start) and reads the odometry, sonar and status
reports. At the end it prints the emulator's counters, the driver's and the
pty host's as one JSON object, and exits 1 if any bad frame or resync was seen.

    python scripts/base_soak.py --minutes 10
"""
# test-args: --minutes 0.02

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from firmware_emu.controller import BaseConfig
from hil.devices.rflex_base import BaseServer, open_bases
from hil.world.pybullet_world import World
from hivemind.drivers.rflex_base import RflexBase
from hivemind.worldfile import load_world


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--world", default="worlds/nu-3west.toml")
    parser.add_argument("--command-hz", type=float, default=10.0)
    args = parser.parse_args()

    seconds = args.minutes * 60
    with World(load_world(args.world), 1, physics_hz=240, control_hz=240) as world:
        world.teleport(1, 2.0, 0.0, 0.0)  # mid-corridor
        (base,) = open_bases(world, None, BaseConfig())
        driver = RflexBase(base.path)
        try:
            server = BaseServer(world, [base])
            driver.start()
            period = 1.0 / args.command_hz
            t0 = time.monotonic()
            state = {"next": t0, "commands": 0}

            def on_step(now: float) -> None:
                driver.update()
                if now >= state["next"]:
                    t = now - t0
                    driver.set_velocity(0.3 * math.sin(2 * math.pi * t / 6.0),
                                        0.6 * math.sin(2 * math.pi * t / 9.0))
                    state["commands"] += 1
                    state["next"] += period

            server.on_step = on_step
            server.run(lambda: False, duration=seconds)
            driver.stop()
            driver.update()
            elapsed = time.monotonic() - t0
            emu = base.counters
            drv = driver.stats
            report = {
                "minutes": round(elapsed / 60, 3),
                "velocity_commands": state["commands"],
                "emulator": emu.asdict(),
                "driver": drv.__dict__,
                "pty_host": {"bytes_written": base.host.bytes_written,
                             "termios_repairs": base.host.termios_repairs,
                             "overflow_flushes": base.host.overflow_flushes,
                             "dropped_bytes": base.host.dropped_bytes},
                "world": {"steps": server.stats.steps, "late_steps": server.stats.late_steps,
                          "schedule_resyncs": server.stats.resyncs},
                "driver_odometry": driver.odometry.pose,
                "battery_v": driver.battery_voltage,
            }
        finally:
            driver.close()
            base.close()
    print(json.dumps(report, indent=2))
    clean = (emu.bad_frames == 0 and emu.resyncs == 0 and emu.unknown_opcodes == 0
             and drv.bad_frames == 0 and drv.resyncs == 0 and emu.watchdog_stops == 0)
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
