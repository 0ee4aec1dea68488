"""``hil bench team``: whole runs -- robot processes on the testbed -- and how fast they go.

Per condition (robots x camera size) a full ``hil run`` executes for S sim
seconds: the world, an emulated base per robot on a pty, camera streams, the
radio relay, the clock, and N ``hivemind robot`` processes at 10 Hz. With
``--speed max`` the run is in lockstep, so ``loop_overruns`` (robot cycles that
ended after their deadline, in sim time) should be 0 whatever the load;
``sim_speed`` is sim seconds per wall second; ``cpu_per_robot`` is a robot
process's CPU seconds per sim second (robot processes only; the console and the testbed
have their own figures), ``rss_mb_per_robot`` its resident memory at the end (``uss``: the
part no other process shares, what one more robot costs; ``pss``: its share). A camera
size of ``none`` runs robots without cameras (bases, sonar, bumpers, radio, clock): the
whole robot program, blind, for large comms-and-navigation teams.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from hil.testing.leaks import cpu_seconds, memory_mb
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions
from hivemind.command_line import for_people


def run_condition(world: str, robots: int, size: tuple[int, int] | None, seconds: float,
                  speed: float | None, seed: int) -> dict[str, Any]:
    from hil.run.testbed import RunConfig, Testbed
    from hil.world.sensors import CameraConfig

    with tempfile.TemporaryDirectory(prefix="hil-bench-team-") as runs:
        config = RunConfig(world=world, robots=robots, speed=speed, duration=seconds,
                           seed=seed, camera=CameraConfig(*size) if size else None,
                           runs_root=Path(runs))
        with Testbed(config) as tb:
            tb.start()
            summary = tb.run()
            children = tb.supervisor.children
            robot_pids = [c.pid for name, c in children.items() if name.startswith("robot")]
            cpu = [cpu_seconds(pid) for pid in robot_pids]
            memory = [memory_mb(pid) for pid in robot_pids]
            others = {name: cpu_seconds(c.pid) for name, c in children.items()
                      if not name.startswith("robot")}
            run_dir = tb.run_dir.path
            testbed_cpu = cpu_seconds(os.getpid())
        overruns = 0
        cycles = 0
        for rid in range(1, robots + 1):
            for line in (run_dir / "logs" / f"robot{rid}.log").read_text().splitlines():
                if line.startswith('{"event": "stopped"'):
                    event = json.loads(line)
                    overruns += int(event["overruns"])
                    cycles += int(event["cycles"])
    sim = summary["sim_seconds"]
    return {
        "robots": robots,
        "camera": f"{size[0]}x{size[1]}" if size else "none",
        "sim_speed": summary["sim_speed"],
        "loop_overruns": overruns,
        "robot_cycles": cycles,
        "cpu_per_robot": round(sum(cpu) / max(len(cpu), 1) / sim, 4),
        "cpu_s_per_sim_s": {"robots": round(sum(cpu) / sim, 3),
                            **{name: round(c / sim, 3) for name, c in others.items()}},
        **{f"{kind}_mb_per_robot": _mean_max([m[kind] for m in memory])
           for kind in ("rss", "uss", "pss")},
        "testbed_cpu_s_total": round(testbed_cpu, 2),
        "sim_seconds": sim,
        "wall_seconds": summary["wall_seconds"],
        "deaths": len(summary["deaths"]),
    }


def _mean_max(values: list[float]) -> dict[str, float]:
    return {"mean": round(sum(values) / max(len(values), 1), 1),
            "max": round(max(values, default=0.0), 1)}


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "team", help="speed of whole runs with N robot processes",
        description=for_people(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default=shipped(DEFAULT_WORLD))
    parser.add_argument("--robots", default="1,2,5,10",
                        type=lambda s: [int(v) for v in s.split(",") if v])
    parser.add_argument("--camera", default="160x120",
                        help="comma-separated camera sizes, 'none' for robots without "
                             "cameras (default 160x120)")
    parser.add_argument("--speed", default="max", help="'max' (lockstep) or a number")
    parser.add_argument("--seconds", type=float, default=60.0, help="sim seconds per run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print only the JSON")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from hil.world.sensors import CameraConfig

    speed = None if args.speed == "max" else float(args.speed)
    sizes = [None if s == "none" else CameraConfig.parse_size(s)
             for s in args.camera.split(",") if s]
    results = []
    for size in sizes:
        for n in args.robots:
            result = run_condition(args.world, n, size, args.seconds, speed, args.seed)
            results.append(result)
            print(f"  {n:3d} robots @ {result['camera']:>8}: x{result['sim_speed']:.2f}, "
                  f"{result['loop_overruns']} overruns, {result['cpu_per_robot']:.3f} CPU s "
                  "per sim s per robot", file=sys.stderr)
    report = {
        "conditions": conditions(world=args.world, speed=args.speed, sim_seconds=args.seconds,
                                 robot_hz=10, camera_hz=10),
        "results": results,
    }
    print(json.dumps(report, indent=None if args.json else 2))
    return 0
