"""The ``hil`` command: the testbed's command-line interface.

Each subcommand lives in its own module under ``hil.commands`` (``hil bench`` in
``hil.commands.bench``) and exposes ``register(subparsers)``; this module only lists them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hivemind.command_line import build_parser as _build
from hivemind.command_line import dispatch

# Modules that contribute subcommands, in the order --help lists them.
COMMAND_MODULES = [
    "hil.commands.demo",
    "hil.commands.world",
    "hil.commands.view",
    "hil.commands.run",
    "hil.commands.ps",
    "hil.commands.fault",
    "hil.commands.report",
    "hil.commands.bench",
    "hil.commands.base_serve",
]

DESCRIPTION = ("HIVEMind hardware-in-the-loop testbed: a pybullet world of RWI Magellan robots "
               "whose bases, cameras, radio and clock are served to unmodified robot processes.")


def build_parser() -> argparse.ArgumentParser:
    return _build("hil", DESCRIPTION, COMMAND_MODULES)


def main(argv: Sequence[str] | None = None) -> int:
    # The run logs a testbed writes keep INFO whatever the terminal shows.
    return dispatch(build_parser(), argv, file_logs_at_info=True)


if __name__ == "__main__":
    sys.exit(main())
