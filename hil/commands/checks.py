"""Argument types and checks shared by the ``hil`` commands: a bad value is one line naming
the option, what it got and what it takes (argparse then exits 2), never a traceback.
(Whole numbers in a range, which the robot side needs too, are
``hivemind.command_line.count``.)"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

MAX_ROBOTS = 64  # a world's team: ids 1..64 share the team's tables with the console's 0


def fraction(what: str) -> Callable[[str], float]:
    """A number from 0 to 1 (a probability, a share)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
        if not 0.0 <= value <= 1.0:
            raise argparse.ArgumentTypeError(f"{what} must be 0 to 1, got {text}")
        return value
    return parse


def seconds(allow_zero: bool, what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number of seconds, got "
                                             f"{text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(
                f"{what} must be {'0 or more' if allow_zero else 'more than 0'} seconds, "
                f"got {text}")
        return value
    return parse


def camera_size(text: str) -> str:
    """WIDTHxHEIGHT, 16x12 to 1280x960, or ``none`` (kept as text: the run parses it again)."""
    if text.lower() == "none":
        return "none"
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"camera size must be WIDTHxHEIGHT, e.g. 160x120, or "
                                         f"none, got {text!r}") from None
    if not (16 <= w <= 1280 and 12 <= h <= 960):
        raise argparse.ArgumentTypeError(f"camera size must be 16x12 to 1280x960, got {text}")
    return f"{w}x{h}"


def camera_fps(text: str) -> int:
    """Frames a second the world can serve (whole steps with 240 Hz physics)."""
    from hil.world.sensors import CameraConfig

    try:
        fps = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"camera fps must be a whole number, got {text!r}"
                                         ) from None
    try:
        CameraConfig(fps=fps).control_hz()
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return fps


def non_empty(what: str) -> Callable[[str], str]:
    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{what} must not be empty")
        return text.strip()
    return parse


def writable_file(text: str) -> str:
    """An output file whose folder exists."""
    folder = Path(text).expanduser().resolve().parent
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {text}: no folder {folder}")
    return text


def run_record(text: str) -> str:
    """A run's record: RUN/record.sqlite, or the file itself."""
    path = Path(text)
    record = path / "record.sqlite" if path.is_dir() else path
    if not record.is_file():
        raise argparse.ArgumentTypeError(
            f"no run record at {text} (give a run directory, e.g. runs/NAME, or its "
            "record.sqlite)")
    with record.open("rb") as f:
        if f.read(16) != b"SQLite format 3\x00":
            raise argparse.ArgumentTypeError(f"{record} is not a run record (not SQLite)")
    return str(record)
