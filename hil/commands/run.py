"""``hil run``: run a team of robot processes on the testbed."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
from typing import TYPE_CHECKING, Any

from hil.run.options import (
    MAX_ROBOTS,
    camera,
    camera_fps,
    checked_task,
    non_empty,
    output_folder,
    realism,
    remote_address,
    seconds,
    speed,
    world_error,
    world_file,
)
from hil.run.placement import PLACEMENTS
from hil.world.renderers import RENDERERS
from hil.world.shipped import DEFAULT_SCENARIO, DEFAULT_WORLD, shipped
from hivemind.command_line import CommandError, Terminated, count
from hivemind.exit_codes import STOPPED_BY, ExitCode

if TYPE_CHECKING:
    from hil.run.testbed import RunConfig, Testbed


def _default_scenario() -> str:
    return shipped(DEFAULT_SCENARIO)


PROCESS_FAULTS = ("crash", "hang")  # faults that act on a robot's process, here


def _signal_status(exc: KeyboardInterrupt) -> int:
    return STOPPED_BY["SIGTERM" if isinstance(exc, Terminated) else "SIGINT"]


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "run", help="run N robot processes on the testbed",
        description="Start the testbed (world, emulated bases on ptys, camera streams, radio "
                    "relay, clock) and N 'hivemind robot' processes as supervised children, "
                    "each given its devices by URL. Prints where each device lives, progress "
                    "every 5 s of sim time, and a JSON summary at the end. Ctrl-C stops it "
                    "cleanly. Any --speed other than 1 runs sim time in lockstep with the "
                    "robots, so results do not depend on the machine's load. Exit status: "
                    "0, or 3 when the judge's verdict is a failure; a run stopped early is "
                    "recorded with the verdict 'stopped' and exits 130 after Ctrl-C, 143 "
                    "after SIGTERM.",
        epilog="Examples: hil run  (the default scenario: find green, 2 robots, nu-3west) ; "
               "hil run --task 'sentry green' --viewer ; "
               "hil run worlds/scenarios/capture.toml --seed 4 ; "
               "hil run --robots 3 --duration 60 --speed max (untasked robots)")
    parser.add_argument("scenario", nargs="?", default=None,
                        help="a scenario file (worlds/scenarios/*.toml): world, robots, faults, "
                             "judge, duration and seed; options given here override it "
                             f"(default, with no --task and no --robots/--world/--duration: "
                             f"{DEFAULT_SCENARIO})")
    parser.add_argument("--task", default=None, metavar="COMMAND", type=non_empty("--task"),
                        help='give the team a task through the console and judge it: '
                             '"find green", "sentry green" (an intruder in that colour runs '
                             'for the world\'s exit) or "announce <text>"; the run ends with '
                             'the verdict')
    parser.add_argument("--placement", choices=PLACEMENTS, default=None,
                        help="where the robots, the ball and the intruder start: the world "
                             "file's (default) or drawn from --seed: 'random', robots at any "
                             "landmark, a ball of the task's colour anywhere on a corridor, the "
                             "intruder at any landmark but the exit; 'seed', the same but the "
                             "ball as the seed's find runs had it, 15-20 m from the start and "
                             "not on a corridor there")
    parser.add_argument("--world", default=None, type=world_file,
                        help="world file (default nu-3west)")
    parser.add_argument("--robots", type=count(1, MAX_ROBOTS, "--robots"), default=None,
                        help=f"robots, 1 to {MAX_ROBOTS} (default 2)")
    # Not given (absent from the namespace): the scenario's speed, or real time.
    parser.add_argument("--speed", type=speed, default=argparse.SUPPRESS,
                        help="sim seconds per wall second, or 'max' (lockstep, as fast as the "
                             "machine allows). Default: a scenario's or task's run goes at 'max' "
                             "(real time with --viewer); an untasked run at 1, real time")
    parser.add_argument("--duration", type=seconds(True, "--duration"), default=None,
                        help="sim seconds to run (default: 60; 0 = until Ctrl-C)")
    parser.add_argument("--camera", default="160x120", type=camera,
                        help="camera size WxH, 16x12 to 1280x960 (default 160x120), or 'none': "
                             "robots without cameras (bases, sonar, bumpers, radio, clock), "
                             "for large comms-and-navigation teams")
    parser.add_argument("--camera-fps", type=camera_fps, default=10, metavar="FPS",
                        help="camera frames a second (default 10, the seed's; a divisor of "
                             "the 240 Hz physics that lands on the robots' 10 Hz cycle, e.g. "
                             "24)")
    parser.add_argument("--renderer", choices=RENDERERS, default="tiny",
                        help="what draws the camera frames: 'tiny', pybullet's TinyRenderer "
                             "(default; the same pixels on every machine), or 'egl', OpenGL "
                             "through pybullet's EGL plugin: on the GPU where there is one "
                             "(else Mesa's software OpenGL; no EGL at all: TinyRenderer, said)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed for every random choice (default 0)")
    parser.add_argument("--render-workers", type=count(0, 64, "--render-workers"),
                        default=None, metavar="N",
                        help="processes that draw the camera frames in parallel, each with a "
                             "replica of the world (default: one a core, at most one a robot, "
                             "none on a single core; 0: draw them in the testbed). The frames, "
                             "and so the run, are the same with any number")
    parser.add_argument("--realism", type=realism, default=None, metavar="PRESET|FILE",
                        help="how far from ideal the hardware and the building are: 'ideal' "
                             "(a perfect camera, sonar and floor; the default unless the "
                             "scenario or world file says), 'seed' (the seed's hardware and "
                             "building, every number sourced: docs/realism.md), 'harsh', "
                             "PRESET:KNOB (one knob of a preset alone, e.g. seed:people), or a "
                             "realism file")
    parser.add_argument("--viewer", action="store_true", help="show the run in meshcat")
    parser.add_argument("--runs", default=None, type=output_folder("--runs"),
                        help="folder for run directories (default runs/)")
    _remote_options(parser)
    parser.add_argument("--robot-arg", action="append", default=[], metavar="ARG",
                        help="extra argument for every robot process (repeatable)")
    parser.set_defaults(func=main)


def _remote_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--remote", default=None, type=remote_address, metavar="HOST[:PORT]",
                        help="robots on their own computers: serve every device on this "
                             "address (bases over RFC 2217, cameras as raw frame streams with "
                             "their exposure times, the radio relay, the clock over TCP, in "
                             "lockstep across hosts), print the one command line each robot's "
                             "computer runs, and wait for them. With a PORT P: the clock on P, "
                             "the radio on P+1, the cameras on P+2, robot N's base on P+2+N; "
                             "without: any free ports")
    parser.add_argument("--remote-wait", type=seconds(False, "--remote-wait"), default=120.0,
                        metavar="SECONDS",
                        help="with --remote: wall seconds to wait for every robot to connect "
                             "(default 120); then the run ends, naming who never came")


def main(args: argparse.Namespace) -> int:
    from hil.run.summary import describe
    from hil.run.testbed import Testbed

    try:
        testbed = Testbed(runnable(run_config(args)))
    except ValueError as exc:  # a bad scenario or world, a task the world cannot host
        raise _bad_input(exc, args.scenario or args.world) from None
    with testbed:
        try:
            _start(testbed)
        except KeyboardInterrupt as exc:
            print("interrupted during start-up", file=sys.stderr)
            return _signal_status(exc)
        try:  # from the first line a user (or a test) may wait for: a signal is a stop
            _say_where(testbed)
            summary = testbed.run()
        except KeyboardInterrupt as exc:
            testbed.stop("SIGTERM" if isinstance(exc, Terminated) else "SIGINT")
            summary = testbed.summary()
        if testbed.stopped_by:
            print(f"stopped ({testbed.stopped_by}) at t={summary.sim_seconds:.1f} s",
                  file=sys.stderr)
    print(summary.dumps())
    print(describe(summary), file=sys.stderr)
    if testbed.stopped_by:
        return STOPPED_BY[testbed.stopped_by]
    return ExitCode.OK if summary.success else ExitCode.TEAM_FAILED


def _say_where(testbed: Testbed) -> None:
    print(f"run directory: {testbed.run_dir.path}", file=sys.stderr)
    for rid, dev in testbed.devices()["robots"].items():
        seen = f"{dev['camera']} ({dev['camera_http']})" if dev["camera"] else "none"
        print(f"  robot {rid}: base {dev['base']}  camera {seen}", file=sys.stderr)


def _start(testbed: Testbed) -> None:
    """Start the run; with ``--remote``, a port in use or a robot that never came is one
    line (``CommandError``), not a traceback."""
    from hil.run.supervisor import ChildFailed

    if not testbed.config.remote:
        testbed.start()
        return
    try:
        testbed.start()
    except (OSError, ChildFailed) as exc:
        raise CommandError(f"hil run --remote: {exc}") from None


def runnable(config: RunConfig) -> RunConfig:
    """``config``, or the ``CommandError`` for a run that could only be blamed on the team:
    a console command the run ends before, a task that needs cameras without them, a
    ``--robot-arg`` the robot program refuses (every robot would die at start)."""
    scenario = config.scenario
    if scenario is not None and config.duration:
        late = [c for c in scenario.commands if c.at >= config.duration]
        if late:
            raise CommandError(
                f"the run ends at {config.duration:g} s, before the command {late[0].text!r} "
                f"at {late[0].at:g} s: give a longer --duration")
    if scenario is not None and config.camera is None and scenario.task in ("find", "capture"):
        raise CommandError(f"--camera none: the {scenario.task} task needs the robots' "
                           "cameras (give a size, e.g. --camera 160x120)")
    if config.remote and scenario is not None:
        own = [f["do"] for f in scenario.faults if f.get("do") in PROCESS_FAULTS]
        if own:
            raise CommandError(f"--remote: the scenario's {own[0]} fault acts on a robot's "
                               "process, and with --remote that runs on its own computer")
    if config.robot_args:
        _check_robot_args(config.robot_args)
    return config


def _check_robot_args(extra: list[str]) -> None:
    """Parse ``extra`` as ``hivemind robot`` will, with the options the testbed gives it."""
    import contextlib
    import io

    from hivemind.robot import register

    parser = argparse.ArgumentParser(prog="hivemind")
    register(parser.add_subparsers())
    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said):
            parser.parse_args(["robot", "--id", "1", "--base", "/dev/null", *extra])
    except SystemExit:
        why = said.getvalue().strip().splitlines()[-1:] or ["refused"]
        raise CommandError(f"--robot-arg {' '.join(extra)}: the robot program refuses it "
                           f"({why[0].split('error: ', 1)[-1]})") from None


def _bad_input(exc: ValueError, source: str | None) -> CommandError:
    from hivemind.worldfile import WorldError

    return world_error(exc, source) if isinstance(exc, WorldError) else CommandError(str(exc))


def run_config(args: argparse.Namespace) -> RunConfig:
    """The run ``hil run``'s arguments ask for (a ``RunConfig``): a scenario's, a task's or
    untasked robots'."""
    from pathlib import Path

    from hil.run.scenario import load_scenario, reseeded
    from hil.run.testbed import RunConfig
    from hil.view.meshcat_viewer import Viewer

    cam = None if args.camera is None else dataclasses.replace(
        args.camera, fps=args.camera_fps, renderer=args.renderer)
    common: dict[str, Any] = {
        "camera": cam,
        "render_workers": args.render_workers,  # None: the testbed's default
        "realism": args.realism,  # None: the scenario's, else the world's, else ideal
        "viewer": functools.partial(Viewer, "127.0.0.1") if args.viewer else None,
        "runs_root": Path(args.runs) if args.runs else None, "robot_args": args.robot_arg,
        "remote": args.remote, "remote_wait": args.remote_wait,
        "progress": lambda line: print(line, file=sys.stderr, flush=True)}
    untasked = args.robots is not None or args.world is not None or args.duration is not None
    if not args.scenario and not args.task and not untasked:
        args.scenario = _default_scenario()
    scenario = None
    if args.task:
        scenario = checked_task(args.task, args.world or shipped(DEFAULT_WORLD),
                                args.robots or 2, args.seed or 0, args.duration or 300.0,
                                placement=args.placement or "world")
    elif args.scenario:
        scenario = load_scenario(args.scenario)
        if args.seed is not None:
            scenario = reseeded(scenario, args.seed)
        if args.placement is not None:
            scenario = dataclasses.replace(scenario, placement=args.placement)
    if scenario is not None:
        config = RunConfig.from_scenario(
            scenario, world=args.world, robots=args.robots, seed=args.seed,
            duration=(args.duration or None) if args.duration is not None else None,
            **common)
        config.camera = cam  # None too: robots without cameras (the overrides skip a None)
        # A judged run goes as fast as it can, unless someone is watching it.
        config.speed = args.speed if "speed" in args else (
            1.0 if args.viewer else scenario.speed)
        return config
    return RunConfig(
        world=args.world or shipped(DEFAULT_WORLD), robots=args.robots or 2,
        speed=args.speed if "speed" in args else 1.0,
        duration=60.0 if args.duration is None else (args.duration or None),
        seed=args.seed or 0, **common)
