"""``hil bench faults``: seeded runs of a scenario with one robot crashed and rebooted.

Each run picks (from its seed) a robot, a crash time and a reboot delay, runs
the scenario in lockstep, and measures from the robots' own logs (which share
the run's sim time line):

* ``dead_detect_s``: crash -> the moment each teammate marks the robot dead
  (the bound is the dead timeout plus one broadcast period);
* ``rejoin_s``: the rebooted robot's first datagram -> each teammate taking it
  back (the bound is one period);
* what the rebooted robot was told (``--reboot-pose``: ``landmark``, the default, the
  nearest landmark's name; ``unknown``, nothing; ``exact``, the ground truth) and, told
  less than all, when it localized (``localize_s`` from its reboot) and whether the
  landmark it claimed was right by the ground truth (``hil.run.judges.judge_fix``).

``--worlds generated:N`` puts run i on generated world i mod N (``hil world generate``'s
families in turn, from ``--seed``) instead of the scenario's own, with the scenario's
placement (``worlds/scenarios/capture-reboot.toml``: random).

``success_rate`` is the judge's (runs whose scenario has no judge count as
successes when they complete); the scenario's own faults are dropped for the
bench's one crash. The runs are a campaign (``hil.campaign``), each in a process of its own
on a Dask worker (``--scheduler``, or an embedded cluster); the scenario and its world travel
with each run. ``leftovers`` counts what the runs left behind: processes of a run still
going, and shared-memory segments whose testbed is gone. Each run's ``rerun`` is the command
that makes it again, and only it (``--run K``): its crash is drawn from its seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import random
import re
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

from hil.campaign.cell import Cell, realism_data, realism_of_data, world_file
from hil.campaign.report import perception_figures
from hil.reality.spec import Realism
from hil.run.faults import DEFAULT_REBOOT_POSE
from hil.run.options import camera_size, camera_text, realism, world_error
from hil.testing.leaks import orphaned_segments, processes_naming, shm_segments
from hil.world.geometry import REBOOT_POSES
from hivemind.benchmarks import conditions, distribution
from hivemind.command_line import CommandError, count, for_people


def _times(happened: list[dict[str, Any]], kind: str, **match: object) -> list[float]:
    """When the robot emitted a ``kind`` event whose fields include ``match``."""
    return [float(e["t"]) for e in happened if e["event"] == kind
            and all(e.get(k) == v for k, v in match.items())]


def crash_run(cell: Cell, root: Path) -> dict[str, Any]:
    """A campaign cell's side: the scenario (its world beside it) written here, then run."""
    world = world_file(cell, root)
    text = re.sub(r'(?m)^(\s*world\s*=\s*)"[^"]*"', rf'\g<1>"{world.name}"',
                  cell.params["scenario_text"])
    scenario = root / "scenario.toml"
    scenario.write_text(text)
    window = cell.params.get("window")
    return one_run(str(scenario), cell.seed, root, cell.camera,
                   (float(window[0]), float(window[1])) if window else None,
                   realism_of_data(cell.realism),
                   str(cell.params.get("reboot_pose", DEFAULT_REBOOT_POSE)))


def one_run(scenario_path: str, seed: int, runs_root: Path, camera: str,
            window: tuple[float, float] | None = None, realism: Realism | None = None,
            reboot_pose: str = DEFAULT_REBOOT_POSE) -> dict[str, Any]:
    from hil.campaign.cell import perception_of
    from hil.run.options import parse_camera_size
    from hil.run.scenario import load_scenario, reseeded
    from hil.run.testbed import RunConfig, Testbed

    scenario = load_scenario(scenario_path)
    # The bench's crash replaces the scenario's own faults: one fault at a time is measured
    # (a blackout of a teammate would delay its rejoin, say, and blur the figure).
    scenario = reseeded(dataclasses.replace(scenario, faults=[]), seed)
    rng = random.Random(seed)
    victim = rng.randint(1, scenario.robots)
    # An operating system's reboot outlasts the dead timeout (10 s): teammates first mark
    # the robot dead, then take it back.
    reboot_after = round(rng.uniform(12.0, 16.0), 2)
    lo, hi = window if window is not None else (5.0, scenario.duration - reboot_after - 10.0)
    crash_at = round(rng.uniform(lo, max(lo + 1.0, hi)), 2)
    config = RunConfig.from_scenario(scenario, render_workers=0, seed=seed,
                                     runs_root=runs_root, camera=parse_camera_size(camera),
                                     realism=realism)
    config.speed = None
    timeout, period = 10.0, 1.0
    with Testbed(config) as tb:
        tb.start()
        tb.faults.apply({"do": "crash", "robot": victim, "at": crash_at,
                         "reboot_after": reboot_after, "reboot_pose": reboot_pose})
        summary = tb.run()
        happened = {rid: tb.run_dir.robot_events(rid) for rid in range(1, scenario.robots + 1)}
        fixes = [f for f in tb.relocalizations if f["robot"] == victim]
    detect, rejoin = [], []
    firsts = _times(happened[victim], "first_broadcast")
    reboot_first = next((t for t in firsts if t > crash_at), None)
    for rid, seen in happened.items():
        if rid == victim:
            continue
        dead = [t for t in _times(seen, "teammate", teammate=victim, state="dead")
                if t > crash_at]
        back = _times(seen, "teammate", teammate=victim, state="rejoined", rebooted=True)
        if dead:
            detect.append(round(dead[0] - crash_at, 3))
        if back and reboot_first is not None:
            rejoin.append(round(back[0] - reboot_first, 3))
    verdict = summary.verdict
    fix = fixes[0] if fixes else None
    rebooted = crash_at + reboot_after
    return {"seed": seed, "world": Path(scenario.world).stem, "victim": victim,
            "crash_at": crash_at, "reboot_after": reboot_after, "reboot_pose": reboot_pose,
            "localized": fix, "localize_s": round(fix["t"] - rebooted, 2) if fix else None,
            "success": verdict.success if verdict else True,
            "outcome": verdict.outcome if verdict else "completed",
            "dead_detect_s": detect, "rejoin_s": rejoin,
            "detected_by_all": len(detect) == scenario.robots - 1,
            "rejoined_by_all": len(rejoin) == scenario.robots - 1,
            "bounds": {"dead_detect_s": timeout + period, "rejoin_s": period},
            "realism": summary.realism.name, **perception_of(summary)}


def _seconds(per_teammate: list[float]) -> str:
    return ", ".join(f"{t:.2f}" for t in per_teammate) + " s" if per_teammate else "--"


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "faults", help="crash-and-reboot runs of a scenario: detection, rejoin, leftovers",
        description=for_people(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="worlds/scenarios/wander-crash.toml")
    parser.add_argument("--runs", type=count(1, 10_000, "--runs"), default=10)
    parser.add_argument("--seed", type=int, default=0, help="first seed (runs use seed+i)")
    parser.add_argument("--reboot-pose", choices=REBOOT_POSES, default=DEFAULT_REBOOT_POSE,
                        help="what the rebooted robot is told: landmark (the default: the "
                             "nearest landmark's name), unknown (nothing) or exact (all)")
    parser.add_argument("--worlds", default=None, metavar="generated:N", type=_generated,
                        help="run i on generated world i mod N instead of the scenario's")
    parser.add_argument("--camera", default="160x120", type=camera_size,
                        help="camera size (160x120: what the robots' perception is tuned for)")
    parser.add_argument("--crash-window", default=None, metavar="A,B", type=_window,
                        help="sim seconds the crash is drawn from (default 5 to the duration "
                             "less the reboot and 10 s; for a task, while it runs: capture "
                             "traps in about 20 s, so 5,18)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="a Dask scheduler to run on (default: an embedded cluster)")
    parser.add_argument("--realism", type=realism, default=Realism(), metavar="PRESET|FILE",
                        help="the hardware and building every run has: ideal (default), seed, "
                             "harsh, PRESET:KNOB or a realism file (docs/realism.md)")
    parser.add_argument("--run", type=count(1, 10_000, "--run"), default=None, metavar="K",
                        help="only run K (1 to --runs) of the runs --runs and --seed make: "
                             "what each run's rerun command says")
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(func=main)


def rerun_command(args: argparse.Namespace, camera: str, k: int) -> str:
    """The command that makes run ``k`` (1-based) of this bench again, and only it."""
    from hil.campaign.cell import realism_option

    words = ["hil", "bench", "faults", "--scenario", args.scenario, "--runs", str(args.runs),
             "--seed", str(args.seed), "--reboot-pose", args.reboot_pose, "--camera", camera]
    if args.worlds is not None:
        words += ["--worlds", f"generated:{args.worlds}"]
    if args.crash_window is not None:
        words += ["--crash-window", "{:g},{:g}".format(*args.crash_window)]
    option = None if args.realism.is_ideal else realism_option(args.realism.name)
    if option is not None:
        words += ["--realism", option]
    return shlex.join([*words, "--run", str(k)])


def _window(text: str) -> tuple[float, float]:
    """``--crash-window A,B``: sim seconds, A before B."""
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--crash-window wants A,B (sim seconds), got "
                                         f"{text!r}") from None
    if not 0 <= lo < hi < float("inf"):
        raise argparse.ArgumentTypeError(f"--crash-window wants 0 <= A < B, got {text}")
    return lo, hi


def _generated(text: str) -> int:
    """``--worlds generated:N``: N, 1 to 1000."""
    head, _, count = text.partition(":")
    if head != "generated" or not count.isdigit() or not 1 <= int(count) <= 1000:
        raise argparse.ArgumentTypeError(f"--worlds wants generated:N (N 1 to 1000), got "
                                         f"{text!r}")
    return int(count)


def _worlds(args: argparse.Namespace, own: Path) -> list[tuple[str, str, str, str | None]]:
    """(name, text, family, path) of the worlds the runs take in turn."""
    if args.worlds is None:
        return [(own.stem, own.read_text(), own.stem, str(own.resolve()))]
    from hil.world.generate import generated
    return [(g.name, g.text, g.family, None) for g in generated(args.worlds, seed=args.seed)]


def _fixes(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Told less than all: how many rebooted robots localized, right or wrong, and how soon."""
    fixes = [r["localized"] for r in results if r.get("localized")]
    return {"localized": len(fixes), "right": sum(bool(f["right"]) for f in fixes),
            "wrong": sum(not f["right"] for f in fixes),
            "never": sum(1 for r in results if "victim" in r and not r.get("localized")),
            "localize_s": distribution([r["localize_s"] for r in results
                                        if r.get("localize_s") is not None], digits=2)}


def main(args: argparse.Namespace) -> int:
    from hil.campaign.db import CampaignDB
    from hil.campaign.runner import bench_results
    from hil.run.scenario import load_scenario
    from hivemind.worldfile import WorldError

    window = args.crash_window
    try:
        scenario = load_scenario(args.scenario)
    except WorldError as exc:
        raise world_error(exc, args.scenario) from None
    camera = camera_text(args.camera)
    worlds = _worlds(args, Path(scenario.world))
    tag = f"faults{os.getpid()}"
    cells = [Cell(task=f"scenario {scenario.name}", world_name=name,
                  world_text=text, family=family, placement=scenario.placement,
                  seed=args.seed + i, plan=f"one crash, reboot told {args.reboot_pose}",
                  world_path=path, camera=camera, runner="hil.bench.faults:crash_run",
                  params={"scenario_text": Path(args.scenario).read_text(),
                          "window": list(window) if window else None, "tag": tag,
                          "reboot_pose": args.reboot_pose},
                  realism=realism_data(args.realism))
             for i, (name, text, family, path) in
             ((i, worlds[i % len(worlds)]) for i in range(args.runs))]
    if args.run is not None:
        if args.run > len(cells):
            raise CommandError(f"--run {args.run}: the bench has {len(cells)} runs (--runs)")
        cells = cells[args.run - 1:args.run]
    shm_before = shm_segments()
    with tempfile.TemporaryDirectory(prefix="hil-bench-faults-") as root, \
            CampaignDB(Path(root) / "bench.sqlite") as db:
        results = bench_results(cells, db, scheduler=args.scheduler, quiet=args.json)
    for i, r in enumerate(results):
        if not args.json and "victim" in r:
            fix = r.get("localized")
            where = "" if fix is None else (
                f", localized at {fix['at']} after {r['localize_s']:g} s "
                f"({'right' if fix['right'] else 'WRONG: ' + fix['truth']})")
            print(f"  run {i + 1}/{len(results)} ({r.get('world')}): robot {r['victim']} "
                  f"crashed at {r['crash_at']} s, detected after "
                  f"{_seconds(r['dead_detect_s'])}, rejoined after "
                  f"{_seconds(r['rejoin_s'])}{where}: {r['outcome']}", file=sys.stderr)
    orphans = [s for s in orphaned_segments(shm_before) if s.startswith("hil-")]
    leftovers = len(processes_naming(f"hil-cell-{tag}-")) + len(orphans)
    first = args.run or 1
    for k, r in enumerate(results, start=first):
        r["rerun"] = [rerun_command(args, camera, k)]
    for r in results:  # a run that timed out or failed to start measured nothing
        r.setdefault("dead_detect_s", [])
        r.setdefault("rejoin_s", [])
        r.setdefault("detected_by_all", False)
        r.setdefault("rejoined_by_all", False)
    detect = [t for r in results for t in r["dead_detect_s"]]
    rejoin = [t for r in results for t in r["rejoin_s"]]
    report = {
        "conditions": conditions(
            scenario=args.scenario, first_seed=args.seed, camera=camera,
            crash_window_s=window, reboot_after_s=[12.0, 16.0], speed="max (lockstep)",
            dead_timeout_s=10.0, period_s=1.0, realism=args.realism.name,
            reboot_pose=args.reboot_pose,
            worlds=f"generated:{args.worlds}" if args.worlds else str(scenario.world),
            placement=scenario.placement),
        "runs": len(results),
        "success_rate": round(sum(r["success"] for r in results) / max(len(results), 1), 3),
        "dead_detect_s": distribution(detect, digits=3),
        "rejoin_s": distribution(rejoin, digits=3),
        "all_detected": all(r["detected_by_all"] for r in results),
        "all_rejoined": all(r["rejoined_by_all"] for r in results),
        "relocalized": _fixes(results),
        "leftovers": leftovers,
        "perception": perception_figures(results),
        "per_run": results,
    }
    print(json.dumps(report, indent=None if args.json else 2))
    return 0
