#!/usr/bin/env python3
"""Example: drive a robot 1 m with the real base driver over an emulated base's pty.

The testbed side (world + emulated rFLEX base on a pty) and the robot side
(``hivemind.drivers.rflex_base.RflexBase`` opened on the pty path) run in one loop in
real time. While the robot drives forward it prints the driver's odometry, the
body's ground truth and a few sonar ranges.

    python scripts/base_drive.py --distance 1.0
"""
# test-args: --distance 0.2

from __future__ import annotations

import argparse
import math
import sys

from hil.devices.rflex_base import BaseServer, open_bases
from hil.world.pybullet_world import World
from hivemind.drivers.rflex_base import RflexBase
from hivemind.worldfile import load_world

SHOW = {"right": 15, "front-right": 13, "front": 11, "front-left": 9, "left": 7}


def _m(r: float) -> str:
    return " n/e " if math.isnan(r) else f"{r:5.2f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="worlds/nu-3west.toml")
    parser.add_argument("--distance", type=float, default=1.0, help="metres to drive")
    parser.add_argument("--speed", type=float, default=0.3, help="m/s")
    args = parser.parse_args()

    with World(load_world(args.world), 1, physics_hz=240, control_hz=240) as world:
        world.teleport(1, 1.5, 0.0, 0.0)  # the long corridor, facing along it
        (base,) = open_bases(world, None)
        body = world.robot(1)
        print(f"emulated base on {base.path}")
        driver = RflexBase(base.path)
        try:
            server = BaseServer(world, [base])
            driver.start()
            state = {"phase": "starting", "x0": 0.0, "next_print": 0.0, "t0": 0.0}
            truth0 = body.pose()

            def on_step(now: float) -> None:
                driver.update()
                o = driver.odometry
                if state["phase"] == "starting" and driver.ready:
                    state.update(phase="driving", x0=o.x, t0=now, next_print=now)
                    driver.set_velocity(args.speed, 0.0)
                    print("   t   odo x     y    th  |  true dx  |  sonar " +
                          " ".join(f"{k:>5}"[:5] for k in SHOW))
                if state["phase"] == "driving" and now >= state["next_print"]:
                    state["next_print"] += 0.5
                    tx = math.dist(body.pose()[:2], truth0[:2])
                    ranges = driver.sonar.ranges
                    print(f"{now - state['t0']:4.1f}  {o.x:5.3f} {o.y:6.3f} {o.theta:5.3f} |"
                          f"  {tx:6.3f}   |        " +
                          " ".join(_m(ranges[k]) for k in SHOW.values()), flush=True)
                if state["phase"] == "driving" and o.x - state["x0"] >= args.distance:
                    driver.stop()
                    state["phase"] = "stopping"
                    state["t0"] = now
                if state["phase"] == "stopping" and now - state["t0"] > 1.0:
                    state["phase"] = "done"

            server.on_step = on_step
            server.run(lambda: state["phase"] == "done", duration=30.0 + 3 * args.distance)
            o = driver.odometry
            x, y, _ = body.pose()
            print(f"stopped: odometry ({o.x:.3f}, {o.y:.3f}, {o.theta:.3f}); truth moved "
                  f"{math.dist((x, y), truth0[:2]):.3f} m; battery {driver.battery_voltage} V; "
                  f"emulator {base.counters.frames_ok} frames in, "
                  f"{base.counters.frames_sent} out, {base.counters.bad_frames} bad")
            ok = state["phase"] == "done"
        finally:
            driver.close()
            base.close()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
