#!/usr/bin/env python3
"""Example: build a world, drive robot 1 along its corridor, and print what it senses.

Shows the testbed's world API without any robot software: velocity targets in,
ground truth, wheel odometry, sonar and camera out.

    python scripts/drive_and_sense.py --world worlds/nu-3west.toml --seconds 4
"""
# test-args: --seconds 1 --out {tmp}

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from hil.world.pybullet_world import World
from hivemind.worldfile import load_world


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="worlds/nu-3west.toml")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--speed", type=float, default=0.5, help="m/s")
    parser.add_argument("--out", default="out", help="folder for the last camera frame")
    args = parser.parse_args()

    spec = load_world(args.world)
    with World(spec, 1) as world:
        robot = world.robot(1)
        # Face along a corridor from the start landmark: turn towards its first neighbour.
        start = spec.robots[0] if spec.robots else None
        if start and start.landmark:
            target = spec.landmarks[spec.neighbours(start.landmark)[0]]
            heading = np.arctan2(target.y - start.y, target.x - start.x)
            for _ in range(world.control_hz * 10):
                error = float(np.angle(np.exp(1j * (heading - robot.pose()[2]))))
                if abs(error) < 0.01 and abs(robot.velocity()[1]) < 0.05:
                    break
                robot.set_velocity_targets(0.0, float(np.clip(3.0 * error, -1.5, 1.5)))
                world.step()
        robot.set_velocity_targets(args.speed, 0.0)
        for second in range(int(args.seconds)):
            world.step_for(1.0)
            x, y, yaw = robot.pose()
            dist, rot = robot.odometry()
            ranges = world.sonar(1)
            print(json.dumps({
                "t": round(world.time, 2),
                "truth": [round(x, 3), round(y, 3), round(float(np.degrees(yaw)), 1)],
                "odometry_m_rad": [round(dist, 3), round(rot, 3)],
                "sonar_front_m": [None if np.isnan(r) else round(float(r), 2)
                                  for r in ranges[[10, 11, 12]]],
                "bumpers": int(world.bumpers(1).sum()),
                "step": second,
            }))
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        frame = world.render_camera(1)
        cv2.imwrite(str(out / "drive_and_sense.png"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        print(f"camera frame: {out / 'drive_and_sense.png'}")


if __name__ == "__main__":
    main()
