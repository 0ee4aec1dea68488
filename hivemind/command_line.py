"""What ``hivemind`` and ``hil`` share as commands: a parser assembled from modules, and the
dispatch that sets up logging, runs the chosen subcommand and turns Ctrl-C into exit 130.

Each command module exposes ``register(subparsers)``; a program lists its modules in the
order ``--help`` shows them, so adding a command never means editing another's code.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import re
import sys
from collections.abc import Sequence

LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"


def for_people(doc: str | None) -> str | None:
    """A module docstring as ``--help`` text: reST literals (````x````, ```x```) printed plain,
    the way a person writes them in a terminal."""
    if doc is None:
        return None
    return re.sub(r"``([^`]+)``", r"\1", doc).replace("`", "")


def build_parser(prog: str, description: str, modules: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog, description=description,
        epilog=f"Run '{prog} COMMAND --help' for the options of one command.")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None, *,
             file_logs_at_info: bool = False) -> int:
    """Parse ``argv`` and run its subcommand; the exit status. The terminal shows warnings
    (``-v`` info, ``-vv`` debug); with ``file_logs_at_info`` the root logger still passes
    INFO on, for the log files a run writes (the testbed's)."""
    args = parser.parse_args(argv)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format=LOG_FORMAT)
    if file_logs_at_info:
        root = logging.getLogger()
        root.handlers[0].setLevel(level)
        root.setLevel(min(level, logging.INFO))
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``| head``): nothing more to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the flush at exit does not fail again
        return 141
