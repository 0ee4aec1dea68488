"""``hil bench tasks``: seeded testbed runs of one team task, judged from ground truth.

Each run is a whole testbed run with real robot processes (emulated bases on
ptys, camera streams, the radio relay, the console as peer 0), in lockstep at
``--speed max`` unless told otherwise: the console is given the task at 1 s and
the judge says when the task is done. Run ``i`` uses seed ``seed + i`` for
every random choice (odometry noise, the intruder's pace and reactions).

Times are sim seconds from the start of the run:

* ``first_sighting``: some robot's camera first sees the target (find, sentry);
* ``converge_or_trap``: every robot at the ball (find), the intruder trapped
  between two robots that see it (sentry);
* ``after_first_sighting``: the second minus the first (the seed's "within
  another 20-30 s");
* ``total``: the task done (for ``announce``: every landmark announced).

The seed's physical robots (8.1-8.3), to compare with: find green, first
sighting within 30 s and the teammate converging within another 20-30 s;
capture, first sighting in 30-40 s and the trap within 1-2 minutes; town
crier, under 5 minutes, 9 of 12 runs complete.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hivemind.benchmarks import conditions, distribution

SEED_FIGURES = {
    "find": {"first_sighting": 30.0, "converge_after_sighting": [20.0, 30.0]},
    "capture": {"first_sighting": [30.0, 40.0], "converge_or_trap": [60.0, 120.0]},
    "announce": {"total": 300.0, "success_rate": 9 / 12},
}


def one_run(task: str, world: str, robots: int, seed: int, speed: float | None,
            camera: str, runs_root: Path, duration: float, keep_failed: Path | None = None
            ) -> dict[str, Any]:
    from hil.run.scenario import task_scenario
    from hil.run.testbed import RunConfig, Testbed
    from hil.world.sensors import CameraConfig

    scenario = task_scenario(task, world, robots, seed, duration)
    width, height = CameraConfig.parse_size(camera)
    config = RunConfig.from_scenario(scenario, runs_root=runs_root,
                                     camera=CameraConfig(width=width, height=height))
    config.speed = speed
    t0 = time.monotonic()
    with Testbed(config) as tb:
        tb.start()
        summary = tb.run()
    verdict = summary["verdict"] or {}
    if keep_failed is not None and not verdict.get("success"):
        kept = keep_failed / f"{Path(summary['run_dir']).name}-seed{seed}"
        shutil.copytree(summary["run_dir"], kept, dirs_exist_ok=True)
        print(f"  kept the failed run in {kept}", file=sys.stderr)
    times = verdict.get("times", {})
    done = times.get("converge") or times.get("trap") or times.get("all_announced")
    return {"seed": seed, "outcome": verdict.get("outcome"),
            "success": bool(verdict.get("success")),
            "first_sighting": times.get("first_sighting"),
            "converge_or_trap": times.get("converge") or times.get("trap"),
            "total": done if verdict.get("success") else None,
            "sim_s": summary["sim_seconds"], "wall_s": round(time.monotonic() - t0, 1),
            "deaths": len(summary["deaths"])}


def _seconds(t: float | None) -> str:
    return "--" if t is None else f"{t:.2f} s"


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "tasks", help="seeded runs of a team task: success rate and times to sighting and done",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="find green",
                        help='the console command: "find green", "sentry green" or '
                             '"announce <text>" (default "find green")')
    parser.add_argument("--world", default="worlds/nu-3west.toml")
    parser.add_argument("--robots", type=int, default=2)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="first seed (run i uses seed+i)")
    parser.add_argument("--speed", default="max",
                        help="sim seconds per wall second, or max (lockstep; default)")
    parser.add_argument("--camera", default="160x120")
    parser.add_argument("--duration", type=float, default=300.0,
                        help="sim seconds a run may take before it counts as a failure (300)")
    parser.add_argument("--keep-failed", default="runs/bench-failed", metavar="DIR",
                        help="copy the run directory (logs, record) of each failed run here "
                             "(default runs/bench-failed; '' to keep none)")
    parser.add_argument("--json", action="store_true", help="print the JSON object only")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from hil.run.scenario import task_scenario

    try:
        scenario = task_scenario(args.task, args.world, args.robots, args.seed, args.duration)
    except (ValueError, OSError) as exc:
        print(f"hil bench tasks: {exc}", file=sys.stderr)
        return 2
    speed = None if args.speed == "max" else float(args.speed)
    results = []
    with tempfile.TemporaryDirectory(prefix="hil-bench-tasks-") as root:
        for i in range(args.runs):
            r = one_run(args.task, args.world, args.robots, args.seed + i, speed, args.camera,
                        Path(root), args.duration,
                        Path(args.keep_failed) if args.keep_failed else None)
            results.append(r)
            print(f"  run {i + 1}/{args.runs} (seed {r['seed']}): {r['outcome']}, first "
                  f"sighting {_seconds(r['first_sighting'])}, done {_seconds(r['total'])} sim "
                  f"({r['wall_s']} s wall)", file=sys.stderr, flush=True)

    def times(key: str) -> list[float]:
        return [float(r[key]) for r in results if r[key] is not None]

    report = {
        "task": args.task,
        "runs": len(results),
        "success_rate": round(sum(r["success"] for r in results) / max(len(results), 1), 3),
        "times_s": {"first_sighting": distribution(times("first_sighting"), digits=2),
                    "converge_or_trap": distribution(times("converge_or_trap"), digits=2),
                    "after_first_sighting": distribution(
                        [r["converge_or_trap"] - r["first_sighting"] for r in results
                         if r["converge_or_trap"] is not None
                         and r["first_sighting"] is not None], digits=2),
                    "total": distribution(times("total"), digits=2)},
        "seed_figures": SEED_FIGURES.get(scenario.task),
        "conditions": conditions(
            world=args.world, robots=args.robots, first_seed=args.seed, speed=args.speed,
            camera=args.camera, cruise_m_s=1.0,
            start="the world's start poses (nu-3west: gauntlet)",
            duration_limit_s=args.duration, wall_s=round(sum(r["wall_s"] for r in results), 1)),
        "per_run": results,
    }
    print(json.dumps(report, indent=None if args.json else 2))
    return 0
