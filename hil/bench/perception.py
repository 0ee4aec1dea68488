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

``--realism ideal,seed,harsh`` tours once a realism (``hil.reality``: presets, PRESET:KNOB
or a file), each robot seeing its camera, sonar and floor as that realism makes them, and
judges perception against the truth (``hil.run.truth``): each result carries its
``realism`` and ``landmark_false_positives_per_100m`` (commits where no landmark is, per
100 m truly driven), ``landmark_miss_rate`` (landmarks passed through the middle of without a
commit, over those passed) and ``false_sightings_per_min`` (tracker sightings with no target
of that colour in view, per minute). ``--ablation`` adds, for each realism, each of its
knobs alone (``Realism.only``): which knob causes which failure. Each result has the
frame statistics its realism produces (per-channel noise, the spread of the robots' colour
responses: ``hil.reality.camera.frame_statistics`` on one view from four robots), where
this testbed has the camera model.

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

from hil.reality.spec import Realism, knobs
from hil.run.options import cameras, realisms, world_file
from hil.world.sensors import CameraConfig
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import count, for_people, number
from hivemind.worldfile import load_world

if TYPE_CHECKING:  # the testbed loads when a bench runs, not for ``hil --help``
    from hil.run.in_process import InProcessRobot
    from hil.run.truth import PerceptionJudge, Target
    from hil.world.pybullet_world import World
    from hivemind.behaviors import Pilot
    from hivemind.perception import Sightings
    from hivemind.places import TopoMap
    from hivemind.worldfile import WorldSpec


@dataclass
class _Score:
    """The tour's verdicts on each committed arrival (the misses and sightings are the
    truth judge's, ``hil.run.truth``)."""

    tolerance: float
    seen: int = 0
    correct: int = 0
    false_positives: int = 0
    timeouts: int = 0
    confusion: dict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    commit_errors: list[float] = field(default_factory=list)
    causes: Counter[str] = field(default_factory=Counter)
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


@dataclass
class _Truth:
    """The tour's truth judge and what it needs each cycle: the robot's sightings (as the
    robot program reports them) and the targets a tracker is meant to see."""

    judge: PerceptionJudge
    sightings: Sightings
    targets: list[Target]
    doubts_seen: int = 0  # the pilot's doubted commits judged so far

    def cycle(self, robot: InProcessRobot, tmap: TopoMap, new_arrivals: list[int]) -> None:
        from hil.run.truth import in_view

        world = robot.world
        x, y, _ = robot.body.pose()
        self.judge.observe(world.time, {robot.robot_id: (x, y)}, in_view(world, self.targets))
        for landmark in new_arrivals:
            self.judge.committed(world.time, robot.robot_id, tmap.names[landmark])
        for _, landmark in robot.pilot.arrival.doubts[self.doubts_seen:]:
            self.judge.doubted(world.time, robot.robot_id, tmap.names[landmark])
        self.doubts_seen = len(robot.pilot.arrival.doubts)
        for s in self.sightings.update(world.time, robot.pilot.trackers):
            if s["state"] == "begins":
                bearing = s.get("bearing")
                self.judge.sighted(world.time, robot.robot_id, str(s["colour"]),
                                   float(bearing) if isinstance(bearing, float) else None)


def _drive_to(robot: InProcessRobot, tmap: TopoMap, score: _Score, truth: _Truth,
              arrivals: int, deadline: float) -> float:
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
        new = []
        while score.seen < len(pilot.arrivals) and score.seen < arrivals:
            arrival = pilot.arrivals[score.seen]
            score.arrival(tmap.names, arrival.landmark, arrival.cause, dist, near)
            new.append(arrival.landmark)
        truth.cycle(robot, tmap, new)
    return testbed_s


def _tour_world(spec: WorldSpec, size: tuple[int, int], seed: int, noise_scale: float,
                slip: float, realism: Realism | None) -> World:
    from hil.world.magellan import OdometryNoise
    from hil.world.pybullet_world import World

    base = OdometryNoise()
    noise = OdometryNoise(base.trans_sigma * noise_scale, base.rot_sigma * noise_scale,
                          slip, -slip, base.velocity_sigma * noise_scale)
    return World(spec, 1, camera=CameraConfig(width=size[0], height=size[1]), seed=seed,
                 odometry=noise, realism=realism)


def run_tour(world_file: str, arrivals: int, size: tuple[int, int], seed: int = 0,
             tolerance: float = 1.0, keep_objects: bool = False,
             max_goto_s: float = 120.0, noise_scale: float = 1.0, slip: float = 0.0,
             realism: Realism | None = None) -> dict[str, Any]:
    from hil.run.in_process import InProcessRobot
    from hil.run.truth import Landmarks, PerceptionJudge, targets_of
    from hivemind.perception import Sightings
    from hivemind.places import TopoMap

    spec = load_world(world_file)
    if not keep_objects:
        spec = dataclasses.replace(spec, objects=[])
    tmap = TopoMap.from_world(spec)
    start = spec.robots[0] if spec.robots else None
    start_name = start.landmark if start is not None else (spec.exit or tmap.names[0])
    heading = start.heading_deg if start is not None else 0.0
    rng = np.random.default_rng(seed)
    score = _Score(tolerance)
    t_wall = time.perf_counter()
    testbed_s = 0.0
    with _tour_world(spec, size, seed, noise_scale, slip, realism) as world:
        lm = tmap.xy[tmap.index[start_name]]
        world.teleport(1, float(lm[0]), float(lm[1]), math.radians(heading))
        world.step()
        robot = InProcessRobot(world, 1, _tour_pilot(tmap, size, start_name, heading))
        truth = _Truth(PerceptionJudge(Landmarks.of(spec), tolerance), Sightings(),
                       targets_of(world, None))
        # A robot that stops committing (a bad enough realism) would tour for ever: the tour
        # ends after as many timed-out gotos as arrivals asked for (ideal has none).
        while score.seen < arrivals and score.timeouts < max(arrivals, 5):
            choices = [i for i in range(len(tmap)) if i != robot.pilot.current]
            robot.pilot.goto(int(rng.choice(choices)))
            testbed_s += _drive_to(robot, tmap, score, truth, arrivals,
                                   world.time + max_goto_s)
        truth.judge.settle()
        return _tour_result(score, truth.judge, robot, size, testbed_s,
                            time.perf_counter() - t_wall)


def _tour_result(score: _Score, judge: PerceptionJudge, robot: InProcessRobot,
                 size: tuple[int, int], testbed_s: float, wall_s: float) -> dict[str, Any]:
    pilot, log = robot.pilot, robot.log
    ms = np.array(log.pilot_seconds) * 1e3
    errors = score.commit_errors
    truth = judge.summary()
    return {
        "camera": f"{size[0]}x{size[1]}",
        "realism": robot.world.realism.name,
        "arrivals": score.seen,
        "correct": score.correct,
        "landmark_accuracy": round(score.correct / score.seen, 4) if score.seen else 0.0,
        "false_positives": score.false_positives,
        "missed": truth.missed,
        "passes": truth.passes,
        "landmark_false_positives_per_100m": truth.landmark_false_positives_per_100m or 0.0,
        "landmark_miss_rate": truth.landmark_miss_rate or 0.0,
        "false_sightings_per_min": truth.false_sightings_per_min or 0.0,
        "sightings": truth.sightings,
        "false_sightings": truth.false_sightings,
        "doubts": truth.doubts,
        "doubts_of_errors": truth.doubts_of_errors,
        "doubts_of_correct": truth.doubts_of_correct,
        "driven_m": truth.driven_m,
        "first_errors": [dataclasses.asdict(e) for e in truth.first_errors],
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


RESULT_KEYS = ("realism", "camera", "arrivals", "landmark_accuracy", "false_positives",
               "landmark_false_positives_per_100m", "missed", "passes", "landmark_miss_rate",
               "sightings", "false_sightings", "false_sightings_per_min", "refused_arrivals",
               "doubts", "doubts_of_errors", "doubts_of_correct",
               "timeouts", "driven_m", "sim_seconds", "first_errors", "frame_statistics")


def _result_row(run: dict[str, Any]) -> dict[str, Any]:
    """One realism's figures, the table's row."""
    return {k: run.get(k) for k in RESULT_KEYS}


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
    p.add_argument("--realism", type=realisms, default=[Realism()], metavar="R[,R...]",
                   help="tour once a realism: presets (ideal, seed, harsh), PRESET:KNOB or "
                        "realism files, comma-separated (default ideal)")
    p.add_argument("--ablation", action="store_true",
                   help="also tour each knob of each realism alone (PRESET:KNOB): which knob "
                        "causes which failure")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.set_defaults(func=main)


def plan(chosen: Sequence[Realism], ablation: bool) -> list[Realism]:
    """The realisms to tour: each chosen one, then (``ablation``) each of its knobs that it
    sets, alone; each once."""
    out: dict[str, Realism] = {}
    for realism in chosen:
        out.setdefault(realism.name, realism)
        if ablation:
            for knob in knobs():
                if realism.on(knob):
                    alone = realism.only(knob)
                    out.setdefault(alone.name, alone)
    return list(out.values())


FRAME_STATS_ROBOTS = 4  # robots whose colour responses are compared
FRAME_STATS_FRAMES = 6  # frames of the one view each ...
FRAME_STATS_WARM_UP = 20  # ... after this many, while the auto-exposure settles on the view


def frame_statistics_of(spec: WorldSpec, realism: Realism, size: tuple[int, int],
                        seed: int = 0) -> dict[str, Any] | None:
    """The frame statistics a realism produces, where this testbed has the camera model's
    ``hil.reality.camera.frame_statistics`` (None where it does not): one view (the tour's
    start) from ``FRAME_STATS_ROBOTS`` robots in turn, the others parked far away, each
    frame a camera period after the last, once the auto-exposure has settled on the view."""
    try:
        from hil.reality.camera import frame_statistics  # type: ignore[attr-defined,unused-ignore]
    except ImportError:  # the seam: the camera model is not on this branch yet
        return None
    from hil.world.pybullet_world import World

    x, y, yaw = _view_pose(spec)
    frames: dict[int, list[Any]] = {}
    with World(spec, FRAME_STATS_ROBOTS, camera=CameraConfig(width=size[0], height=size[1]),
               seed=seed, realism=realism) as world:
        every = world.control_hz // world.camera.fps
        ids = [r.robot_id for r in world.robots]
        for rid in ids:
            for other in ids:  # out of the building, out of every view
                world.teleport(other, -1000.0 - 10.0 * other, -1000.0, 0.0)
            world.teleport(rid, x, y, yaw)
            frames[rid] = []
            for k in range(FRAME_STATS_WARM_UP + FRAME_STATS_FRAMES):
                for _ in range(every):
                    world.step()
                frame = world.render_camera(rid)  # each moves the exposure on
                if k >= FRAME_STATS_WARM_UP:
                    frames[rid].append(frame)
    stats = frame_statistics(frames)
    return {k: ([round(float(v), 3) for v in value] if isinstance(value, tuple) else value)
            for k, value in dataclasses.asdict(stats).items()}


def _view_pose(spec: WorldSpec) -> tuple[float, float, float]:
    start = spec.robots[0] if spec.robots else None
    name = start.landmark if start is not None else (spec.exit or next(iter(spec.landmarks)))
    lm = spec.landmarks[name]
    return lm.x, lm.y, math.radians(start.heading_deg if start is not None else 0.0)


def main(args: argparse.Namespace) -> int:
    sizes = [(c.width, c.height) for c in args.camera if c is not None]
    tours = plan(args.realism, args.ablation)

    def tour(size: tuple[int, int], n: int, realism: Realism) -> dict[str, Any]:
        if not args.json:
            print(f"touring {args.world} at {size[0]}x{size[1]} for {n} arrivals, realism "
                  f"{realism.name} ...", file=sys.stderr)
        return run_tour(args.world, n, size, args.seed, args.tolerance, args.keep_objects,
                        noise_scale=args.noise_scale, slip=args.slip, realism=realism)

    # The first realism at every size (the cycle cost); the others at the scored size.
    runs = [tour(size, args.arrivals if i == 0 or args.timing_arrivals is None
                 else args.timing_arrivals, tours[0]) for i, size in enumerate(sizes)]
    results = [runs[0]] + [tour(sizes[0], args.arrivals, r) for r in tours[1:]]
    spec = load_world(args.world)
    for result, realism in zip(results, tours, strict=True):
        result["frame_statistics"] = frame_statistics_of(spec, realism, sizes[0], args.seed)
    main_run = runs[0]
    result = {
        "world": spec.name,
        "arrivals": main_run["arrivals"],
        "landmark_accuracy": main_run["landmark_accuracy"],
        "false_positives": main_run["false_positives"],
        "confusion": main_run["confusion"],
        "cycle_ms": {r["camera"]: r["cycle_ms"]["mean"] for r in runs},
        "runs": runs,
        "results": [_result_row(r) for r in results],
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
            "realism": [r.name for r in tours],
            "truth": "hil.run.truth: commits against the nearest landmark within the "
                     "tolerance; passes within 0.7 m of a centre and out past 1.2 m; "
                     "sightings against the targets in view (10 deg), per robot-minute",
            "cycle_ms": "mean of perf_counter around Pilot.cycle (perception, landmark "
                        "signals, localization, navigation, behaviors; 3 colour trackers)",
            "targets": {"landmark_accuracy": ">= 0.99 over >= 100 arrivals",
                        "false_positives": 0, "cycle_ms_160x120": "<= 10"},
        }),
    }
    if not args.json:
        print(_table(result["results"]), file=sys.stderr)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def _table(rows: list[dict[str, Any]]) -> str:
    """The results for people: one line a realism."""
    lines = [f"{'realism':28} accuracy  FP/100m  miss rate  false sightings/min"]
    for r in rows:
        lines.append(f"{str(r['realism'])[-28:]:28} {r['landmark_accuracy']:8.3f} "
                     f"{r['landmark_false_positives_per_100m']:8.2f} "
                     f"{r['landmark_miss_rate']:10.3f} {r['false_sightings_per_min']:20.2f}")
    return "\n".join(lines)
