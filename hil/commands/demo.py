"""``hil demo``: the default scenario until team runs exist -- build nu-3west, let two robots
wander on their sonar with cameras running, and write a map, a viewer page and camera frames."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from hil.commands.world import summary
from hil.run.options import MAX_ROBOTS, load_checked_world, output_folder, seconds
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.command_line import count


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "demo", help="build the default world, let robots wander, write map/viewer/frames",
        description="Build WORLD (default nu-3west) with its robots, let them wander on sonar "
                    "for --seconds of simulated time as fast as the machine allows (cameras at "
                    "10 Hz, sonar at the Magellan's rate), then write OUT/map.png, "
                    "OUT/scene.html (meshcat, self-contained) and OUT/camera-N.png, and print a "
                    "summary.")
    parser.add_argument("world", nargs="?", default=shipped(DEFAULT_WORLD))
    parser.add_argument("--robots", type=count(1, MAX_ROBOTS, "--robots"), default=None)
    parser.add_argument("--seconds", type=seconds(False, "--seconds"), default=30.0)
    parser.add_argument("--out", default="out/demo", type=output_folder("--out"),
                        help="output folder (default: out/demo)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-viewer", action="store_true", help="skip the meshcat page")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from hil.view.map_png import render_map
    from hil.world.pybullet_world import World
    from hil.world.wander import SonarSweeper, wander_all

    spec = load_checked_world(args.world)
    print(summary(spec))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    render_map(spec, out / "map.png")
    with World(spec, args.robots, seed=args.seed) as world:
        ids = [r.robot_id for r in world.robots]
        sweeper = SonarSweeper(ids)
        travelled = dict.fromkeys(ids, 0.0)
        bumps = dict.fromkeys(ids, 0)
        last = {r.robot_id: r.pose() for r in world.robots}
        frame_every = round(world.control_hz / 10)
        started = time.perf_counter()
        next_report = 5.0
        while world.time < args.seconds:
            wander_all(world.robots, sweeper)
            world.step()
            sweeper.sweep(world, world.time)
            if world.steps % frame_every == 0:
                for rid in ids:
                    world.render_camera(rid)
                    bumps[rid] += int(world.bumpers(rid).any())
            for robot in world.robots:
                pose = robot.pose()
                travelled[robot.robot_id] += float(np.hypot(pose[0] - last[robot.robot_id][0],
                                                            pose[1] - last[robot.robot_id][1]))
                last[robot.robot_id] = pose
            if world.time >= next_report:
                print(f"  t={world.time:5.1f} s  " + "  ".join(
                    f"robot{rid}: {travelled[rid]:5.1f} m" for rid in ids), file=sys.stderr)
                next_report += 5.0
        wall = time.perf_counter() - started
        for rid in ids:
            frame = world.render_camera(rid)
            cv2.imwrite(str(out / f"camera-{rid}.png"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        if not args.no_viewer:
            from hil.view.meshcat_viewer import Viewer

            with Viewer() as viewer:
                viewer.draw(world)
                (out / "scene.html").write_text(viewer.static_html())
        result = {
            "world": spec.name,
            "sim_seconds": round(world.time, 2),
            "wall_seconds": round(wall, 2),
            "realtime_factor": round(world.time / wall, 2),
            "robots": [{"id": rid, "travelled_m": round(travelled[rid], 2),
                        "bumper_frames": bumps[rid],
                        "final_pose": [round(v, 3) for v in world.robot(rid).pose()]}
                       for rid in ids],
            "outputs": sorted(str(p) for p in out.iterdir()),
        }
    print(json.dumps(result, indent=2))
    return 0
