"""The ``hivemind`` command: the robot-side programs (robot, console, tools)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hivemind.command_line import build_parser as _build
from hivemind.command_line import dispatch

# Command name -> the module that registers it, in the order --help lists them.
COMMANDS: dict[str, str] = {
    "robot": "hivemind.robot",
    "peer": "hivemind.peer.command",
    "console": "hivemind.console.command",
    "rules": "hivemind.roles.cli",
    "bench": "hivemind.benchmarks",
}

DESCRIPTION = ("HIVEMind robot-side software: the same program runs on a real Magellan or on the "
               "testbed, finding its base, camera, network and clock by URL.")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    return _build("hivemind", DESCRIPTION, COMMANDS, argv)


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(argv), argv)


if __name__ == "__main__":
    sys.exit(main())
