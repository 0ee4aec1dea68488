"""The ``hil`` command: the testbed's command-line interface.

Each subcommand lives in its own module under ``hil.commands`` (``hil bench`` in
``hil.commands.bench``) and exposes ``register(subparsers)``; this module only maps names to them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hivemind.command_line import build_parser as _build
from hivemind.command_line import dispatch

# Command name -> the module that registers it, in the order --help lists them.
COMMANDS: dict[str, str] = {
    "demo": "hil.commands.demo",
    "world": "hil.commands.world",
    "view": "hil.commands.view",
    "run": "hil.commands.run",
    "ps": "hil.commands.ps",
    "fault": "hil.commands.fault",
    "report": "hil.commands.report",
    "replay": "hil.commands.report",
    "campaign": "hil.commands.campaign",
    "bench": "hil.commands.bench",
    "base": "hil.commands.base_serve",
}

DESCRIPTION = ("HIVEMind hardware-in-the-loop testbed: a pybullet world of RWI Magellan robots "
               "whose bases, cameras, radio and clock are served to unmodified robot processes.")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    return _build("hil", DESCRIPTION, COMMANDS, argv)


def main(argv: Sequence[str] | None = None) -> int:
    # The run logs a testbed writes keep INFO whatever the terminal shows.
    return dispatch(build_parser(argv), argv, file_logs_at_info=True)


if __name__ == "__main__":
    sys.exit(main())
