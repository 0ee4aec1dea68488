"""``hil bench perception``: landmark accuracy of HIVEMind's vision localization on a tour.

One robot drives the world with hivemind's ``Pilot`` run in-process (``hil.run.in_process``:
the camera frame rendered each 10 Hz cycle, wheel odometry with the default noise model,
sonar, bumpers; no robot processes, so the run is deterministic for a seed). It is sent to
one landmark after another, drawn at random (seeded); every landmark it commits to on the
way is compared with the ground truth: the landmark whose centre is nearest the robot's
true position at that moment, if within ``--tolerance`` metres, else none (a false
positive: the robot believed it was at a landmark where there is none). A landmark the
robot passed through the middle of (within 0.7 m) without committing to it is *missed*.
The colour trackers run on every frame (one per colour of the colour pool) so that the
cycle cost counts the whole of perception.

cycle_ms is the robot-side cost of one control cycle (perception + landmark signals +
localization + navigation + behaviors, ``time.perf_counter`` around ``Pilot.cycle``; the
rendering and physics are the testbed's and are reported apart), at each camera size.

Balls in the world are removed by default (``--keep-objects`` keeps them): a ball on a
corridor's centre line blocks the robot, which has no behavior for driving around one
(the seed's robots approached targets; they did not avoid them).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections import Counter, defaultdict
from typing import Any

import numpy as np

from hil.run.options import cameras, world_file
from hil.world.sensors import CameraConfig
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import for_people
from hivemind.worldfile import load_world


def run_tour(world_file: str, arrivals: int, size: tuple[int, int], seed: int = 0,
             tolerance: float = 1.0, keep_objects: bool = False,
             max_goto_s: float = 120.0, noise_scale: float = 1.0, slip: float = 0.0
             ) -> dict[str, Any]:
    from hil.run.in_process import InProcessRobot
    from hil.world.magellan import OdometryNoise
    from hil.world.pybullet_world import World
    from hivemind.behaviors import Pilot
    from hivemind.perception import CameraGeometry
    from hivemind.places import TopoMap
    from hivemind.roles import Role, roleset

    spec = load_world(world_file)
    if not keep_objects:
        spec = dataclasses.replace(spec, objects=[])
    tmap = TopoMap.from_file(world_file)
    start = spec.robots[0] if spec.robots else None
    start_name = start.landmark if start is not None else (spec.exit or tmap.names[0])
    heading = start.heading_deg if start is not None else 0.0
    rng = np.random.default_rng(seed)
    width, height = size
    confusion: dict[str, Counter[str]] = defaultdict(Counter)
    commit_errors: list[float] = []
    false_positives = correct = missed = timeouts = 0
    causes: Counter[str] = Counter()
    t_wall = time.perf_counter()
    render_s = 0.0
    base = OdometryNoise()
    noise = OdometryNoise(base.trans_sigma * noise_scale, base.rot_sigma * noise_scale,
                          slip, -slip, base.velocity_sigma * noise_scale)
    with World(spec, 1, camera=CameraConfig(width=width, height=height), seed=seed,
               odometry=noise) as world:
        lm = tmap.xy[tmap.index[start_name]]
        world.teleport(1, float(lm[0]), float(lm[1]), math.radians(heading))
        world.step()
        pilot = Pilot(tmap, CameraGeometry(width, height), start_name, heading)
        colour_roles = (Role.OBJECT, Role.TARGET, Role.INTRUDER)
        for r, model in zip(colour_roles, pilot.colours.items, strict=False):
            pilot.colours.bind_item(model, roleset(r))
            pilot.trackers.track(r)
        robot = InProcessRobot(world, 1, pilot)
        body = world.robot(1)
        seen = 0
        # The landmark whose centre the robot is passing through (it starts at one it knows).
        visit: int | None = tmap.index[start_name]
        visit_committed = True
        while seen < arrivals:
            choices = [i for i in range(len(tmap)) if i != pilot.current]
            pilot.goto(int(rng.choice(choices)))
            deadline = world.time + max_goto_s
            while not pilot.arrived and seen < arrivals:
                if world.time > deadline:
                    timeouts += 1
                    break
                t0 = time.perf_counter()
                robot.cycle()
                render_s += time.perf_counter() - t0 - robot.log.pilot_seconds[-1]
                x, y, _ = body.pose()
                dist = np.hypot(tmap.xy[:, 0] - x, tmap.xy[:, 1] - y)
                near = int(np.argmin(dist))
                if visit is None and dist[near] < 0.7:
                    visit, visit_committed = near, False
                elif visit is not None and dist[visit] > 1.2:
                    missed += not visit_committed
                    visit = None
                while seen < len(pilot.arrivals) and seen < arrivals:
                    a = pilot.arrivals[seen]
                    seen += 1
                    causes[a.cause] += 1
                    truth = near if dist[near] <= tolerance else None
                    committed = tmap.names[a.landmark]
                    if truth is None:
                        false_positives += 1
                        confusion["none"][committed] += 1
                        continue
                    confusion[tmap.names[truth]][committed] += 1
                    commit_errors.append(float(dist[a.landmark]))
                    if truth == a.landmark:
                        correct += 1
                    if visit is not None:
                        visit_committed = True
        cycles = robot.log.cycles
        ms = np.array(robot.log.pilot_seconds) * 1e3
        bumps = robot.log.bumps
        sim_s = world.time
        corrections = pilot.reckoner.filter.corrections
        refused = pilot.refused
        unwedges = pilot.unwedge.count
    return {
        "camera": f"{width}x{height}",
        "arrivals": seen,
        "correct": correct,
        "landmark_accuracy": round(correct / seen, 4) if seen else 0.0,
        "false_positives": false_positives,
        "missed": missed,
        "refused_arrivals": refused,
        "timeouts": timeouts,
        "arrival_causes": dict(causes),
        "commit_error_m": {"mean": round(float(np.mean(commit_errors)), 3),
                           "max": round(float(np.max(commit_errors)), 3)} if commit_errors
        else None,
        "confusion": {k: dict(v) for k, v in sorted(confusion.items())},
        "cycle_ms": {"mean": round(float(ms.mean()), 3),
                     "p95": percentiles(ms, (95,))["p95"],
                     "max": round(float(ms.max()), 3)},
        "testbed_ms_per_cycle": round(1e3 * render_s / max(cycles, 1), 3),
        "cycles": cycles,
        "sim_seconds": round(sim_s, 1),
        "wall_seconds": round(time.perf_counter() - t_wall, 1),
        "bumper_cycles": bumps,
        "unwedges": unwedges,
        "heading_corrections": corrections,
    }


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "perception",
        help="landmark accuracy and cycle cost of vision localization on a random tour",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--world", default=shipped(DEFAULT_WORLD), type=world_file, help="world file")
    p.add_argument("--arrivals", type=int, default=100, help="committed arrivals to score (100)")
    p.add_argument("--camera", default="160x120,80x60", type=cameras(allow_none=False),
                   help="camera sizes; the first is scored, each is timed (160x120,80x60)")
    p.add_argument("--timing-arrivals", type=int, default=None,
                   help="arrivals at the other sizes (default: as --arrivals)")
    p.add_argument("--tolerance", type=float, default=1.0,
                   help="m from a landmark's centre that counts as being at it (1.0)")
    p.add_argument("--keep-objects", action="store_true", help="leave the balls in the world")
    p.add_argument("--noise-scale", type=float, default=1.0,
                   help="multiply the default odometry noise sigmas by this (1)")
    p.add_argument("--slip", type=float, default=0.0,
                   help="systematic odometry scale error: +S on distance, -S on rotation (0)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    sizes = [(c.width, c.height) for c in args.camera if c is not None]
    runs = []
    for i, size in enumerate(sizes):
        n = args.arrivals if i == 0 or args.timing_arrivals is None else args.timing_arrivals
        if not args.json:
            print(f"touring {args.world} at {size[0]}x{size[1]} for {n} arrivals ...",
                  file=sys.stderr)
        runs.append(run_tour(args.world, n, size, args.seed, args.tolerance, args.keep_objects,
                             noise_scale=args.noise_scale, slip=args.slip))
    main_run = runs[0]
    spec = load_world(args.world)
    result = {
        "world": spec.name,
        "arrivals": main_run["arrivals"],
        "landmark_accuracy": main_run["landmark_accuracy"],
        "false_positives": main_run["false_positives"],
        "confusion": main_run["confusion"],
        "cycle_ms": {r["camera"]: r["cycle_ms"]["mean"] for r in runs},
        "runs": runs,
        "conditions": conditions(**{
            "world_file": args.world,
            "robot": "one robot, hivemind.behaviors.Pilot run in-process (hil.run.in_process), "
                     "10 Hz cycle, one camera frame per cycle",
            "destinations": f"random landmarks, numpy default_rng({args.seed})",
            "odometry_noise": ("testbed default (hil.world.magellan.OdometryNoise())"
                               if args.noise_scale == 1.0 and args.slip == 0.0 else
                               f"default sigmas x {args.noise_scale}, slip +{args.slip} "
                               f"distance / -{args.slip} rotation"),
            "objects": "kept" if args.keep_objects else "removed",
            "truth_tolerance_m": args.tolerance,
            "cycle_ms": "mean of perf_counter around Pilot.cycle (perception, landmark "
                        "signals, localization, navigation, behaviors; 3 colour trackers)",
            "targets": {"landmark_accuracy": ">= 0.99 over >= 100 arrivals",
                        "false_positives": 0, "cycle_ms_160x120": "<= 10"},
        }),
    }
    print(json.dumps(result, indent=None if args.json else 2))
    return 0
