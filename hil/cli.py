"""The ``hil`` command: the testbed's command-line interface.

Each subcommand lives in its own module under ``hil.commands`` and exposes
``register(subparsers)``; this module only assembles them, so adding a command
never means editing another command's code.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

# Modules that contribute subcommands, in the order --help lists them.
COMMAND_MODULES = [
    "hil.commands.demo",
    "hil.commands.world",
    "hil.commands.view",
    "hil.commands.run",
    "hil.commands.fault",
    "hil.commands.report",
    "hil.commands.bench",
    "hil.commands.base_serve",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hil",
        description=(
            "HIVEMind hardware-in-the-loop testbed: a pybullet world of RWI Magellan robots "
            "whose bases, cameras, radio and clock are served to unmodified robot processes."
        ),
        epilog="Run 'hil COMMAND --help' for the options of one command.",
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    root = logging.getLogger()
    root.handlers[0].setLevel(level)  # the console shows what -v asks for ...
    root.setLevel(logging.DEBUG if args.verbose > 1 else logging.INFO)  # ... run logs get INFO
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
