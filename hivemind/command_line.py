"""What ``hivemind`` and ``hil`` share as commands: a parser assembled from modules, and the
dispatch that sets up logging, runs the chosen subcommand and turns Ctrl-C and SIGTERM into
an orderly stop.

Each command module exposes ``register(subparsers)``; a program maps its command names to
modules in the order ``--help`` shows them, so adding a command never means editing
another's code. Only the chosen command's module is imported (every module for ``--help``
or a name that is not a command): a ``hivemind peer`` process carries no OpenCV or SciPy
because the robot command next to it does.

SIGTERM raises ``Terminated`` (a ``KeyboardInterrupt``) in the main thread, so whatever
cleans up after Ctrl-C -- ``finally`` blocks, context managers, supervisors stopping their
children -- cleans up after a ``kill`` or a time limit too. The exit statuses are
``hivemind.exit_codes``' one table: 2 for a ``CommandError`` (the user's to fix), 130 after
Ctrl-C, 143 after SIGTERM, 141 when the reader of stdout went away.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from types import FrameType

from hivemind.exit_codes import ExitCode

LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"


def count(lo: int, hi: int, what: str, note: str = "") -> Callable[[str], int]:
    """An argument type: a whole number from ``lo`` to ``hi``; a bad one is one line naming
    ``what``, the range (and ``note``, say what a value outside it means) and the value."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a whole number, got {text!r}")\
                from None
        if not lo <= value <= hi:
            aside = f" ({note})" if note else ""
            raise argparse.ArgumentTypeError(f"{what} must be {lo} to {hi}{aside}, got {value}")
        return value
    return parse


def number(what: str, lo: float | None = None, hi: float | None = None, *,
           above: float | None = None) -> Callable[[str], float]:
    """An argument type: a finite number (never nan or inf), at least ``lo``, at most ``hi``,
    more than ``above``; a bad one is one line naming ``what``, what it takes and the value."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}")\
                from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{what} must be a finite number, got {text}")
        if above is not None and value <= above:
            raise argparse.ArgumentTypeError(f"{what} must be more than {above:g}, got {text}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            wants = (f"{lo:g} to {hi:g}" if lo is not None and hi is not None else
                     f"{lo:g} or more" if lo is not None else f"{hi:g} or less")
            raise argparse.ArgumentTypeError(f"{what} must be {wants}, got {text}")
        return value
    return parse


def for_people(doc: str | None) -> str | None:
    """A module docstring as ``--help`` text: reST literals (````x````, ```x```) printed plain,
    the way a person writes them in a terminal."""
    if doc is None:
        return None
    return re.sub(r"``([^`]+)``", r"\1", doc).replace("`", "")


class CommandError(Exception):
    """A failure the user can act on (a bad file, an unreachable server, a file in the way):
    printed as one line, ``prog command: message``, with exit status 2, never as a
    traceback. ``details`` (every problem of a bad file, with its line) go before it, one a
    line. Raised from a command, or from an argument type whose message is not about the
    usage (a world file's content), so argparse prints no usage for it."""

    def __init__(self, message: str, details: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.details = list(details)

    def report(self, prog: str) -> None:
        for line in self.details:
            print(line, file=sys.stderr)
        print(f"{prog}: {self}", file=sys.stderr)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is, so it unwinds as Ctrl-C does."""

    signum = signal.SIGTERM


def raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated


@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM off until the block is done, then raise them. For a start-up
    that a stop must not cut in half: a Dask cluster interrupted while its workers spawn is
    left for ``atexit`` to close, with tracebacks; started whole, the caller's ``finally``
    closes it. Outside the main thread (where no signal lands) it holds nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        held.append(signum)

    previous = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if held:
        raise Terminated if held[0] == signal.SIGTERM else KeyboardInterrupt


def first_word(argv: Sequence[str] | None) -> str | None:
    """``argv``'s first word that is not a flag: the command (the top level takes only
    flags)."""
    words = list(sys.argv[1:] if argv is None else argv)
    return next((w for w in words if not w.startswith("-")), None)


def chosen_command(argv: Sequence[str] | None, commands: Mapping[str, str]) -> str | None:
    """The command ``argv`` names, if it names one."""
    first = first_word(argv)
    return first if first in commands else None


def command_prog(parser: argparse.ArgumentParser, words: Sequence[str]) -> str:
    """The command ``words`` name, as its messages begin: ``hil bench team``."""
    for word in words:
        sub = _subcommands(parser).get(word)
        if sub is not None:
            parser = sub
        elif not word.startswith("-"):
            break
    return parser.prog


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    return {name: sub for action in parser._actions
            if isinstance(action, argparse._SubParsersAction)
            for name, sub in action.choices.items()}


def build_parser(prog: str, description: str, commands: Mapping[str, str],
                 argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The program's parser: ``commands`` maps each command name to the module that
    registers it; with ``argv`` naming one, only that module is imported."""
    parser = argparse.ArgumentParser(
        prog=prog, description=description,
        epilog=f"Run '{prog} COMMAND --help' for the options of one command.")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = chosen_command(argv, commands)
    wanted = [commands[chosen]] if chosen else list(commands.values())
    for module in dict.fromkeys(wanted):  # a module may register several commands
        importlib.import_module(module).register(subparsers)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None, *,
             file_logs_at_info: bool = False) -> int:
    """Parse ``argv`` and run its subcommand; the exit status (``hivemind.exit_codes``). The
    terminal shows warnings (``-v`` info, ``-vv`` debug); with ``file_logs_at_info`` the root
    logger still passes INFO on, for the log files a run writes (the testbed's)."""
    words = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(words)
    except CommandError as exc:  # an argument type's (a bad world file)
        exc.report(command_prog(parser, words))
        return ExitCode.BAD_INPUT
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format=LOG_FORMAT)
    if file_logs_at_info:
        root = logging.getLogger()
        root.handlers[0].setLevel(level)
        root.setLevel(min(level, logging.INFO))
    if getattr(args, "func", None) is None:
        parser.print_help()
        return ExitCode.BAD_INPUT
    return run_command(args, command_prog(parser, words))


def run_command(args: argparse.Namespace, prog: str) -> int:
    """Run the parsed command (``args.func``); its exit status, with what every command shares
    turned into its status: a ``CommandError`` (one line, ``prog: message``), Ctrl-C,
    SIGTERM, a reader that went away."""
    previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        return int(args.func(args) or ExitCode.OK)
    except CommandError as exc:
        exc.report(prog)
        return ExitCode.BAD_INPUT
    except Terminated:
        print("terminated", file=sys.stderr)
        return ExitCode.TERMINATED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED
    except BrokenPipeError:  # the reader went away (``| head``): nothing more to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the flush at exit does not fail again
        return ExitCode.BROKEN_PIPE
    finally:
        signal.signal(signal.SIGTERM, previous)
