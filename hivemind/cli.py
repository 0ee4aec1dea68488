"""The ``hivemind`` command: the robot-side programs (robot, console, tools)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hivemind.command_line import build_parser as _build
from hivemind.command_line import dispatch

COMMAND_MODULES: list[str] = [
    "hivemind.robot",
    "hivemind.peer.command",
    "hivemind.console.command",
    "hivemind.roles.cli",
    "hivemind.benchmarks",
]

DESCRIPTION = ("HIVEMind robot-side software: the same program runs on a real Magellan or on the "
               "testbed, finding its base, camera, network and clock by URL.")


def build_parser() -> argparse.ArgumentParser:
    return _build("hivemind", DESCRIPTION, COMMAND_MODULES)


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
