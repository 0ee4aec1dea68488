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
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hil.run.options import cameras, world_file
from hil.world.sensors import CameraConfig
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import count, for_people, number
from hivemind.worldfile import load_world

if TYPE_CHECKING:  # the testbed loads when a bench runs, not for ``hil --help``
    from hil.run.in_process import InProcessRobot
    from hivemind.behaviors import Pilot
    from hivemind.places import TopoMap


@dataclass
class _Score:
    """The tour's verdicts on each committed arrival, and the landmarks passed unseen."""

    tolerance: float
    seen: int = 0
    correct: int = 0
    false_positives: int = 0
    missed: int = 0
    timeouts: int = 0
    confusion: dict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    commit_errors: list[float] = field(default_factory=list)
    causes: Counter[str] = field(default_factory=Counter)
    visit: int | None = None  # the landmark whose centre the robot is passing through
    visit_committed: bool = True

    def passing(self, dist: npt.NDArray[np.float64], near: int) -> None:
        """Into a landmark's middle (within 0.7 m) and out again (1.2 m): missed if the robot
        committed to nothing on the way."""
        if self.visit is None and dist[near] < 0.7:
            self.visit, self.visit_committed = near, False
        elif self.visit is not None and dist[self.visit] > 1.2:
            self.missed += not self.visit_committed
            self.visit = None

    def arrival(self, names: Sequence[str], landmark: int, cause: str,
                dist: npt.NDArray[np.float64], near: int) -> None:
        """A committed arrival against the truth: the landmark nearest the robot, if within
        the tolerance, else none (a false positive)."""
        self.seen += 1
        self.causes[cause] += 1
        if dist[near] > self.tolerance:
            self.false_positives += 1
            self.confusion["none"][names[landmark]] += 1
            return
        self.confusion[names[near]][names[landmark]] += 1
        self.commit_errors.append(float(dist[landmark]))
        self.correct += near == landmark
        if self.visit is not None:
            self.visit_committed = True


def _tour_pilot(tmap: TopoMap, size: tuple[int, int], start: str, heading: float) -> Pilot:
    """A pilot with a tracker on every colour of the pool: the cycle cost counts the whole
    of perception."""
    from hivemind.behaviors import Pilot
    from hivemind.perception import CameraGeometry
    from hivemind.roles import Role, roleset

    pilot = Pilot(tmap, CameraGeometry.of(*size), start, heading)
    for r, model in zip((Role.OBJECT, Role.TARGET, Role.INTRUDER), pilot.colours.items,
                        strict=False):
        pilot.colours.bind_item(model, roleset(r))
        pilot.trackers.track(r)
    return pilot


def _drive_to(robot: InProcessRobot, tmap: TopoMap, score: _Score, arrivals: int,
              deadline: float) -> float:
    """Cycle until the pilot arrives (or the deadline, or enough arrivals), scoring every
    commit on the way; return the testbed's own seconds (rendering and physics)."""
    pilot, world, body = robot.pilot, robot.world, robot.body
    testbed_s = 0.0
    while not pilot.arrived and score.seen < arrivals:
        if world.time > deadline:
            score.timeouts += 1
            break
        t0 = time.perf_counter()
        robot.cycle()
        testbed_s += time.perf_counter() - t0 - robot.log.pilot_seconds[-1]
        x, y, _ = body.pose()
        dist = np.hypot(tmap.xy[:, 0] - x, tmap.xy[:, 1] - y)
        near = int(np.argmin(dist))
        score.passing(dist, near)
        while score.seen < len(pilot.arrivals) and score.seen < arrivals:
            arrival = pilot.arrivals[score.seen]
            score.arrival(tmap.names, arrival.landmark, arrival.cause, dist, near)
    return testbed_s


def run_tour(world_file: str, arrivals: int, size: tuple[int, int], seed: int = 0,
             tolerance: float = 1.0, keep_objects: bool = False,
             max_goto_s: float = 120.0, noise_scale: float = 1.0, slip: float = 0.0
             ) -> dict[str, Any]:
    from hil.run.in_process import InProcessRobot
    from hil.world.magellan import OdometryNoise
    from hil.world.pybullet_world import World
    from hivemind.places import TopoMap

    spec = load_world(world_file)
    if not keep_objects:
        spec = dataclasses.replace(spec, objects=[])
    tmap = TopoMap.from_world(spec)
    start = spec.robots[0] if spec.robots else None
    start_name = start.landmark if start is not None else (spec.exit or tmap.names[0])
    heading = start.heading_deg if start is not None else 0.0
    rng = np.random.default_rng(seed)
    score = _Score(tolerance, visit=tmap.index[start_name])  # it starts at one it knows
    t_wall = time.perf_counter()
    testbed_s = 0.0
    base = OdometryNoise()
    noise = OdometryNoise(base.trans_sigma * noise_scale, base.rot_sigma * noise_scale,
                          slip, -slip, base.velocity_sigma * noise_scale)
    with World(spec, 1, camera=CameraConfig(width=size[0], height=size[1]), seed=seed,
               odometry=noise) as world:
        lm = tmap.xy[tmap.index[start_name]]
        world.teleport(1, float(lm[0]), float(lm[1]), math.radians(heading))
        world.step()
        robot = InProcessRobot(world, 1, _tour_pilot(tmap, size, start_name, heading))
        while score.seen < arrivals:
            choices = [i for i in range(len(tmap)) if i != robot.pilot.current]
            robot.pilot.goto(int(rng.choice(choices)))
            testbed_s += _drive_to(robot, tmap, score, arrivals, world.time + max_goto_s)
        return _tour_result(score, robot, size, testbed_s, time.perf_counter() - t_wall)


def _tour_result(score: _Score, robot: InProcessRobot, size: tuple[int, int],
                 testbed_s: float, wall_s: float) -> dict[str, Any]:
    pilot, log = robot.pilot, robot.log
    ms = np.array(log.pilot_seconds) * 1e3
    errors = score.commit_errors
    return {
        "camera": f"{size[0]}x{size[1]}",
        "arrivals": score.seen,
        "correct": score.correct,
        "landmark_accuracy": round(score.correct / score.seen, 4) if score.seen else 0.0,
        "false_positives": score.false_positives,
        "missed": score.missed,
        "refused_arrivals": pilot.refused,
        "timeouts": score.timeouts,
        "arrival_causes": dict(score.causes),
        "commit_error_m": {"mean": round(float(np.mean(errors)), 3),
                           "max": round(float(np.max(errors)), 3)} if errors else None,
        "confusion": {k: dict(v) for k, v in sorted(score.confusion.items())},
        "cycle_ms": {"mean": round(float(ms.mean()), 3),
                     "p95": percentiles(ms, (95,))["p95"],
                     "max": round(float(ms.max()), 3)},
        "testbed_ms_per_cycle": round(1e3 * testbed_s / max(log.cycles, 1), 3),
        "cycles": log.cycles,
        "sim_seconds": round(robot.world.time, 1),
        "wall_seconds": round(wall_s, 1),
        "bumper_cycles": log.bumps,
        "unwedges": pilot.unwedge.count,
        "heading_corrections": pilot.reckoner.filter.corrections,
    }


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "perception",
        help="landmark accuracy and cycle cost of vision localization on a random tour",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--world", default=shipped(DEFAULT_WORLD), type=world_file, help="world file")
    p.add_argument("--arrivals", type=count(1, 1_000_000, "--arrivals"), default=100,
                   help="committed arrivals to score (100)")
    p.add_argument("--camera", default="160x120,80x60", type=cameras(allow_none=False),
                   help="camera sizes; the first is scored, each is timed (160x120,80x60)")
    p.add_argument("--timing-arrivals", type=count(1, 1_000_000, "--timing-arrivals"), default=None,
                   help="arrivals at the other sizes (default: as --arrivals)")
    p.add_argument("--tolerance", type=number("--tolerance", above=0), default=1.0,
                   help="m from a landmark's centre that counts as being at it (1.0)")
    p.add_argument("--keep-objects", action="store_true", help="leave the balls in the world")
    p.add_argument("--noise-scale", type=number("--noise-scale", lo=0), default=1.0,
                   help="multiply the default odometry noise sigmas by this (1)")
    p.add_argument("--slip", type=number("--slip", lo=0, hi=1), default=0.0,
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
