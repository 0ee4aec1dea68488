"""``hil base``: emulated Magellan bases on ptys, with no robot software.

``hil base serve --world W --robots N`` builds the world, puts an emulated
rFLEX base on a pty for each robot, prints one JSON line per robot (its pty
path and the stable link in the run directory) and runs in real time until
SIGINT or SIGTERM. Any rFLEX client can then drive the robots: ours
(``hivemind.drivers.rflex_base``), or Player's or ROS's driver pointed at the link.
While it serves, ``hil ps`` shows each base's counters (``RUN/counters.json``,
rewritten every second) and how much sim time the machine's load has cost; a jump
of the world's clock is warned about on stderr as it happens. On exit it prints
each base's counters as one more JSON line per robot, and a last line with the
serving figures (``{"serve": {"wall_s", "sim_s", "lost_s", ...}}``).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from firmware_emu.codec import OutputMode
from firmware_emu.controller import BaseConfig
from firmware_emu.profiles import PROFILES
from hil.run.options import MAX_ROBOTS, load_checked_world, output_folder, seconds
from hivemind.command_line import count, for_people
from hivemind.exit_codes import ExitCode

if TYPE_CHECKING:
    from hil.devices.rflex_base import BaseServer, EmulatedBase
    from hil.run.run_dir import RunDir


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("base", help="serve emulated rFLEX bases on ptys",
                                   description=for_people(__doc__),
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="base_command", metavar="ACTION")
    serve = sub.add_parser("serve", help="run a world with an emulated base per robot",
                           description="Run WORLD with N robots, each with an emulated rFLEX "
                                       "base on a pty; print a JSON line per robot; run until "
                                       "SIGINT/SIGTERM.")
    serve.add_argument("--world", required=True, help="world file (TOML)")
    serve.add_argument("--robots", type=count(1, MAX_ROBOTS, "--robots"), default=1,
                       help="number of robots (default 1)")
    serve.add_argument("--run-dir", type=output_folder("--run-dir"), default=None,
                       help="where the robotN.tty links go (default: runs/base-<UTC time>)")
    serve.add_argument("--profile", choices=sorted(PROFILES), default="hivemind",
                       help="set the base the way a client's stock configuration expects: "
                            + "; ".join(f"{p.name}: {p.client}" for p in PROFILES.values())
                            + " (default hivemind: a Magellan Pro's own values; docs/rflex.md "
                              "'Clients' says what each sets); the options below override it")
    serve.add_argument("--output-mode", choices=[m.value for m in OutputMode], default=None,
                       help="how the base keeps 0x1B out of its frames (default avoid: every "
                            "client parses it; stuff: like the real base; raw: Player-style)")
    serve.add_argument("--brake", choices=["engaged", "released"], default=None,
                       help="brake state at power-on (default engaged, like the hardware)")
    serve.add_argument("--watchdog", type=seconds(True, "--watchdog"), default=None,
                       help="seconds without a motion command before the base stops (default "
                            "1; 0: off)")
    serve.add_argument("--bumper-style", choices=["bit", "addr"], default=None,
                       help="how bumpers are reported (default bit, a Magellan Pro's)")
    serve.add_argument("--control-hz", type=count(1, 10_000, "--control-hz"), default=240,
                       help="world steps per second (default 240: one physics step each, so a "
                            "command reaches the body within one physics step)")
    serve.add_argument("--tty-mode", type=_octal_mode, default=None, metavar="MODE",
                       help="permissions of each pty, octal (e.g. 660); default the system's "
                            "600: only this user can open it")
    serve.add_argument("--tty-group", type=_group_id, default=None, metavar="GROUP",
                       help="give each pty to this group (a name or id, e.g. dialout), so a "
                            "driver run by another user of the group can open it")
    serve.add_argument("--seed", type=int, default=0)
    serve.add_argument("--duration", type=seconds(False, "--duration"), default=None,
                       help="stop after this many seconds (default: run until a signal)")
    serve.set_defaults(func=_serve)
    parser.set_defaults(func=lambda args: parser.print_help() or ExitCode.BAD_INPUT)


def _octal_mode(text: str) -> int:
    try:
        mode = int(text, 8)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--tty-mode must be octal, such as 660, got {text!r}")\
            from None
    if not 0 <= mode <= 0o777:
        raise argparse.ArgumentTypeError(f"--tty-mode must be 000 to 777, got {text}")
    return mode


def _group_id(text: str) -> int:
    import grp

    if text.isdigit():
        return int(text)
    try:
        return grp.getgrnam(text).gr_gid
    except KeyError:
        raise argparse.ArgumentTypeError(f"no group {text!r} on this machine")\
            from None


def _share(path: str, mode: int | None, group: int | None) -> None:
    """Open a pty to a driver run by another user (its mode, its group)."""
    if group is not None:
        os.chown(path, -1, group)
    if mode is not None:
        os.chmod(path, mode)


def config_from_args(args: argparse.Namespace) -> BaseConfig:
    """The profile's settings, then whatever the options say explicitly."""
    settings = dict(PROFILES[args.profile].settings)
    if args.output_mode is not None:
        settings["output_mode"] = OutputMode(args.output_mode)
    if args.brake is not None:
        settings["brake_at_power_on"] = args.brake == "engaged"
    if args.watchdog is not None:
        settings["watchdog_s"] = args.watchdog if args.watchdog > 0 else None
    if args.bumper_style is not None:
        settings["bumper_style"] = args.bumper_style
    return BaseConfig(**settings)


def _serve(args: argparse.Namespace) -> int:
    from hil.devices.rflex_base import BaseServer, open_bases, physics_rate
    from hil.run.run_dir import RunDir
    from hil.world.pybullet_world import World

    spec = load_checked_world(args.world)
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / time.strftime(
        "base-%Y%m%d-%H%M%S", time.gmtime())
    run_dir.mkdir(parents=True, exist_ok=True)
    run = RunDir(run_dir.resolve())
    stop = False

    def on_signal(signum: int, frame: FrameType | None) -> None:
        nonlocal stop
        stop = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with World(spec, args.robots, physics_hz=physics_rate(args.control_hz),
                   control_hz=args.control_hz, seed=args.seed) as world:
            bases = open_bases(world, run.path, config_from_args(args))
            server = BaseServer(world, bases)
            try:
                for b in bases:
                    _share(b.path, args.tty_mode, args.tty_group)
                    print(json.dumps({**b.info(), "world": spec.name}), flush=True)
                _announce(run, spec.source, bases)
                server.on_step = _every_second(lambda: run.write_counters(_counters(server)))
                server.warn = lambda line: print(line, file=sys.stderr, flush=True)
                server.run(lambda: stop, duration=args.duration)
            finally:
                for b in bases:
                    print(json.dumps({"robot": b.robot_id, "counters": b.counters.asdict()}),
                          flush=True)
                    b.close()
                print(json.dumps({"serve": server.stats.asdict()}), flush=True)
                run.mark_ended()
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    return 0


def _announce(run: RunDir, world: str, bases: list[EmulatedBase]) -> None:
    """Make the run directory a live run that ``hil ps`` lists (and tidies if killed)."""
    run.write_devices({"kind": "base serve", "world": world, "speed": 1.0,
                       "testbed_pid": os.getpid(),
                       "robots": {str(b.robot_id): {"base": str(b.link or b.path),
                                                    "tty": b.path, "camera_http": None}
                                  for b in bases}})
    run.mark_live()


def _counters(server: BaseServer) -> dict[str, Any]:
    return {"serve": server.stats.asdict(),
            "robots": {str(b.robot_id): b.counters.asdict() for b in server.bases}}


def _every_second(action: Callable[[], None]) -> Callable[[float], None]:
    """An ``on_step`` that runs ``action`` at most once a second of the wall clock."""
    due = 0.0

    def on_step(now: float) -> None:
        nonlocal due
        if now >= due:
            due = now + 1.0
            action()
    return on_step
