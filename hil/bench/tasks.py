"""``hil bench tasks``: seeded testbed runs of one team task, judged, on one world or many.

Each run is a whole testbed run with real robot processes (emulated bases on ptys, camera
streams, the radio relay, the console as peer 0), in lockstep at ``--speed max`` unless told
otherwise: the console is given the task at 1 s and the judge says when the task is done.
Run ``i`` uses seed ``seed + i`` for every random choice (odometry noise, the intruder's pace
and reactions, and with ``--placement random`` where the robots, the ball and the intruder
start).

``--worlds generated`` runs each on a world of its own, the floor families in turn
(``hil world generate``: office, loop, comb, L, U, random, 4 to 24 landmarks), and a glob
(``--worlds 'worlds/*.toml'``) runs the files in turn. That measures generality; one world
and its one placement (the default) measures repeatability.

Times are sim seconds from the start of the run:

* ``first_sighting``: a robot's own software first reports the target (it broadcasts the
  target's role in ``self_know_location``); ``first_in_view``, the geometric reference: the
  target first in a camera's field of view on a clear ray;
* ``converge_or_trap``: every robot at the ball (find), the intruder shut in a pocket by
  robots whose program runs, held 2 s (sentry);
* ``after_first_sighting``: the second minus the first (the seed's "within another 20-30 s");
* ``total``: the task done (for ``announce``: every landmark announced where it stands).

For find, ``ball_m`` is the driving distance from the robots' start to the ball; the seed's
runs (8.1) had the ball 15-20 m away, and ``seed_conditions`` holds the runs like that.
The JSON has figures for all runs and per world family, and every failure with the commands
that make its world and rerun it. The seed's physical robots (8.1-8.3), to compare with: find
green, first sighting within 30 s and the teammate converging within another 20-30 s;
capture, first sighting in 30-40 s and the trap within 1-2 minutes; town crier, under 5
minutes, 9 of 12 runs complete.
"""

from __future__ import annotations

import argparse
import glob
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions, distribution
from hivemind.command_line import for_people

SEED_FIGURES = {
    "find": {"first_sighting": 30.0, "converge_after_sighting": [20.0, 30.0]},
    "capture": {"first_sighting": [30.0, 40.0], "converge_or_trap": [60.0, 120.0]},
    "announce": {"total": 300.0, "success_rate": 9 / 12},
}
SEED_BALL_M = (15.0, 20.0)  # the seed's find runs: the ball this far from the start (8.1)


@dataclass(frozen=True)
class WorldCase:
    """A world to run on: its file, its family, and how to make it again."""

    path: Path
    family: str
    make: str | None = None  # the command that writes it (generated worlds)


def one_run(task: str, case: WorldCase, robots: int, seed: int, speed: float | None,
            camera: str, runs_root: Path, duration: float, placement: str,
            keep_failed: Path | None = None) -> dict[str, Any]:
    from hil.run.scenario import task_scenario
    from hil.run.testbed import RunConfig, Testbed
    from hil.world.geometry import distance_along_corridors
    from hil.world.sensors import CameraConfig

    scenario = task_scenario(task, str(case.path), robots, seed, duration, placement=placement)
    width, height = CameraConfig.parse_size(camera)
    config = RunConfig.from_scenario(scenario, runs_root=runs_root,
                                     camera=CameraConfig(width=width, height=height))
    config.speed = speed
    t0 = time.monotonic()
    with Testbed(config) as tb:
        spec = tb.spec
        ball_m = None
        if scenario.task == "find" and spec.objects and spec.robots:
            ball = spec.objects[0]
            ball_m = round(distance_along_corridors(spec, spec.robots[0].landmark,
                                                    (ball.x, ball.y)), 2)
        tb.start()
        summary = tb.run()
    verdict = summary["verdict"] or {}
    world_file = case.path.name if case.make else str(case.path)  # a generated one is remade
    rerun = (f"hil run --world {world_file} --task '{task}' --placement {placement} "
             f"--seed {seed} --camera {camera}")
    if keep_failed is not None and not verdict.get("success"):
        kept = keep_failed / f"{Path(summary['run_dir']).name}-seed{seed}"
        shutil.copytree(summary["run_dir"], kept, dirs_exist_ok=True)
        shutil.copy(case.path, kept / case.path.name)
        rerun = rerun.replace(f"--world {world_file} ", f"--world {kept / case.path.name} ")
        print(f"  kept the failed run in {kept}", file=sys.stderr)
    times = verdict.get("times", {})
    done = times.get("converge") or times.get("trap") or times.get("all_announced")
    return {"seed": seed, "world": spec.name, "family": case.family,
            "landmarks": len(spec.landmarks), "corridor_m": round(spec.total_length, 1),
            "outcome": verdict.get("outcome"), "success": bool(verdict.get("success")),
            "first_sighting": times.get("first_sighting"),
            "first_in_view": times.get("first_in_view"),
            "converge_or_trap": times.get("converge") or times.get("trap"),
            "total": done if verdict.get("success") else None, "ball_m": ball_m,
            "sim_s": summary["sim_seconds"], "wall_s": round(time.monotonic() - t0, 1),
            "deaths": len(summary["deaths"]),
            "rerun": ([f"{case.make} -o {world_file}"] if case.make else []) + [rerun]}


def _seconds(t: float | None) -> str:
    return "--" if t is None else f"{t:.2f} s"


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "tasks", help="seeded runs of a team task: success rate and times, on one world or many",
        description=for_people(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="find green",
                        help='the console command: "find green", "sentry green" or '
                             '"announce <text>" (default "find green")')
    parser.add_argument("--world", default=shipped(DEFAULT_WORLD),
                        help="the one world to run on (default nu-3west)")
    parser.add_argument("--worlds", default=None, metavar="generated|GLOB",
                        help="run i on world i: 'generated' (a generated floor each, the "
                             "families in turn) or a glob of world files, cycled")
    parser.add_argument("--placement", choices=["world", "random"], default="world",
                        help="the world file's start poses and ball (default), or drawn from "
                             "each run's seed")
    parser.add_argument("--robots", type=int, default=2)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="first seed (run i uses seed+i)")
    parser.add_argument("--speed", default="max",
                        help="sim seconds per wall second, or max (lockstep; default)")
    parser.add_argument("--camera", default="160x120")
    parser.add_argument("--duration", type=float, default=300.0,
                        help="sim seconds a run may take before it counts as a failure (300)")
    parser.add_argument("--keep-failed", default="runs/bench-failed", metavar="DIR",
                        help="copy the run directory (logs, record, world) of each failed run "
                             "here (default runs/bench-failed; '' to keep none)")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="also write the JSON here, rewritten after every run (a long "
                             "bench that is stopped keeps what it measured)")
    parser.add_argument("--json", action="store_true", help="print the JSON object only")
    parser.set_defaults(func=main)


def cases(args: argparse.Namespace, folder: Path) -> Iterator[WorldCase]:
    """The world of each run, in turn."""
    if args.worlds == "generated":
        from hil.world.generate import generated

        for k, g in enumerate(generated(args.runs, seed=args.seed)):
            path = folder / f"{k:03d}-{g.name}.toml"
            path.write_text(g.text)
            yield WorldCase(path, g.family, g.command)
        return
    paths = sorted(glob.glob(args.worlds)) if args.worlds else [args.world]
    if not paths:
        raise ValueError(f"no world files match {args.worlds!r}")
    for k in range(args.runs):
        path = Path(paths[k % len(paths)])
        yield WorldCase(path, path.stem)


def main(args: argparse.Namespace) -> int:
    from hil.run.scenario import task_scenario
    from hivemind.worldfile import WorldError

    speed = None if args.speed == "max" else float(args.speed)
    results: list[dict[str, Any]] = []
    task = None
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="hil-bench-tasks-") as root:
        worlds = Path(root) / "worlds"
        worlds.mkdir()
        try:
            plan = list(cases(args, worlds))
            task = task_scenario(args.task, str(plan[0].path), args.robots, args.seed,
                                 args.duration, placement=args.placement).task
        except (ValueError, OSError, WorldError) as exc:
            print(f"hil bench tasks: {exc}", file=sys.stderr)
            return 2
        for i, case in enumerate(plan):
            try:
                r = one_run(args.task, case, args.robots, args.seed + i, speed, args.camera,
                            Path(root), args.duration, args.placement,
                            Path(args.keep_failed) if args.keep_failed else None)
            except (ValueError, WorldError) as exc:  # a world that cannot host the task
                r = {"seed": args.seed + i, "world": case.path.stem, "family": case.family,
                     "outcome": "refused", "success": False, "error": str(exc),
                     "rerun": [case.make or ""]}
            results.append(r)
            eta = (time.monotonic() - t0) / (i + 1) * (len(plan) - i - 1)
            print(f"  run {i + 1}/{len(plan)} ({r['world']}, seed {r['seed']}): {r['outcome']}, "
                  f"first sighting {_seconds(r.get('first_sighting'))}, done "
                  f"{_seconds(r.get('total'))} sim ({r.get('wall_s', 0)} s wall; "
                  f"{sum(x['success'] for x in results)}/{len(results)} ok, "
                  f"about {eta / 60:.0f} min left)", file=sys.stderr, flush=True)
            if args.out:
                Path(args.out).write_text(json.dumps(report(args, task, results), indent=1))
    out = report(args, task, results)
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=None if args.json else 2))
    return 0


def figures(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate and the time distributions of some runs."""
    def times(key: str) -> list[float]:
        return [float(r[key]) for r in results if r.get(key) is not None]

    return {
        "runs": len(results),
        "success_rate": round(sum(r["success"] for r in results) / max(len(results), 1), 3),
        "first_sighting": distribution(times("first_sighting"), digits=2),
        "first_in_view": distribution(times("first_in_view"), digits=2),
        "converge_or_trap": distribution(times("converge_or_trap"), digits=2),
        "after_first_sighting": distribution(
            [r["converge_or_trap"] - r["first_sighting"] for r in results
             if r.get("converge_or_trap") is not None and r.get("first_sighting") is not None],
            digits=2),
        "total": distribution(times("total"), digits=2),
    }


def report(args: argparse.Namespace, task: str | None, results: list[dict[str, Any]]
           ) -> dict[str, Any]:
    families = sorted({r["family"] for r in results})
    lo, hi = SEED_BALL_M
    seed_like = [r for r in results if r.get("ball_m") is not None and lo <= r["ball_m"] <= hi]
    return {
        "task": args.task,
        **figures(results),
        "by_family": {f: figures([r for r in results if r["family"] == f]) for f in families},
        "seed_conditions": ({"ball_m": list(SEED_BALL_M), **figures(seed_like)}
                            if task == "find" else None),
        "failures": [{k: r.get(k) for k in ("world", "family", "seed", "outcome", "error",
                                            "rerun")} for r in results if not r["success"]],
        "seed_figures": SEED_FIGURES.get(task or ""),
        "conditions": conditions(
            worlds=args.worlds or args.world, placement=args.placement, robots=args.robots,
            first_seed=args.seed, speed=args.speed, camera=args.camera, cruise_m_s=1.0,
            duration_limit_s=args.duration,
            wall_s=round(sum(r.get("wall_s", 0.0) for r in results), 1)),
        "per_run": results,
    }
