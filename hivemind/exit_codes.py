"""The exit statuses of every ``hil`` and ``hivemind`` command, so that a script, a CI job or
a campaign can tell the user's mistake from the team's failure from a bug. What each means is
the README's table ("Exit status"; ``tests/test_exit_codes.py`` holds the two together).

This module imports nothing, so the robot side and the testbed both use it (``hivemind``
never imports ``hil``). ``hivemind.command_line.dispatch`` turns a ``CommandError`` into
``BAD_INPUT`` and a stop into ``INTERRUPTED`` or ``TERMINATED``; a command returns ``OK`` or
``TEAM_FAILED`` itself, and Python exits 1 on an uncaught exception.
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0
    INTERNAL_ERROR = 1  # a bug (a traceback), or a device that failed under a running program
    BAD_INPUT = 2  # the user's to fix: one line, PROG COMMAND: message
    TEAM_FAILED = 3  # a judged run's verdict was not success
    INTERRUPTED = 130  # Ctrl-C: the shell's 128 + SIGINT
    BROKEN_PIPE = 141  # the reader of stdout went away: 128 + SIGPIPE
    TERMINATED = 143  # SIGTERM: 128 + 15


# What a run stopped early by a signal exits with, by the signal's name (its ``stopped_by``).
STOPPED_BY: dict[str, ExitCode] = {"SIGINT": ExitCode.INTERRUPTED,
                                   "SIGTERM": ExitCode.TERMINATED}
