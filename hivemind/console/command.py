"""``hivemind console``: the command console, and ``hivemind console history``.

``hivemind console --net URL [--map WORLD.toml] [--db FILE] [--http HOST:PORT]``
joins the team as peer 0, serves the status page, and takes commands from
``--command`` arguments, then from stdin: a prompt on a terminal, one command
per line from a pipe. It stays in the team after its input ends (its broadcast
is what keeps the team on its task) until SIGTERM, SIGINT, Ctrl-D at the
prompt, or ``--duration``. Once its devices are open it prints
``READY console ...`` (the testbed's supervisor waits for it).

``hivemind console history DB [--run ID] [--list] [--all]`` prints a run's
timeline from the memory file.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import select
import signal
import sys
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future
from typing import Any, TextIO

from hivemind.command_line import CommandError, count, number
from hivemind.console.dialogue import Reply
from hivemind.console.history import HistoryError, connect, list_runs, timeline
from hivemind.console.memory import MemoryFileError
from hivemind.console.service import Console, ConsoleOptions
from hivemind.exit_codes import ExitCode
from hivemind.peer.command import KEY_ENV, team_key
from hivemind.places import EMPTY_MAP, TopoMap

DEFAULT_DB = "hivemind-console.db"
DEFAULT_HTTP = "127.0.0.1:8150"
LEAVE_WORDS = frozenset({"quit", "exit", "bye"})


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "console", help="the command console: commands, status page, team memory (peer 0)",
        description="The command console joins the team as peer 0: it takes commands "
                    "(find <colour>, sentry <colour>, announce <text>, stop, status, help), "
                    "serves a live status page and stores everything it hears in SQLite.")
    p.add_argument("--net", help="network URL, e.g. udp-broadcast://255.255.255.255:4950")
    p.add_argument("--map", help="world file (TOML) whose landmarks and corridors to draw")
    p.add_argument("--db", default=DEFAULT_DB, help=f"memory file (default {DEFAULT_DB})")
    p.add_argument("--http", default=DEFAULT_HTTP,
                   help=f"status page address HOST:PORT, port 0 = any, 'off' = none "
                        f"(default {DEFAULT_HTTP})")
    p.add_argument("--clock", default="wall", help="clock URL (default: wall)")
    p.add_argument("--name", default="Cerebus", help="the team's name in answers (Cerebus)")
    p.add_argument("--command", action="append", default=[], metavar="TEXT",
                   help="a command to give at start (repeatable, in order)")
    p.add_argument("--no-stdin", action="store_true", help="do not read commands from stdin")
    p.add_argument("--duration", type=number("--duration", above=0),
                   help="leave the team after this many seconds")
    p.add_argument("--period", type=number("--period", above=0), default=1.0,
                   help="broadcast period, s (1)")
    p.add_argument("--timeout", type=number("--timeout", above=0), default=10.0,
                   help="dead after silence, s (10)")
    p.add_argument("--max-team", type=count(1, 65535, "--max-team"), default=10,
                   help="storage slots (10)")
    p.add_argument("--landmarks", type=int,
                   help="landmarks in the shared matrices (default: the map's; 11 with no map)")
    p.add_argument("--team-key", help=f"team authentication key (or ${KEY_ENV})")
    p.add_argument("--team-key-file", help="file whose contents are the team key")
    p.set_defaults(func=run)
    sub = p.add_subparsers(dest="console_action", metavar="ACTION")
    h = sub.add_parser("history", help="print a run's timeline from the memory file")
    h.add_argument("memory", metavar="DB", help="the console's memory file")
    h.add_argument("--run", type=int, help="run id (default: the latest)")
    h.add_argument("--list", action="store_true", help="list the runs instead")
    h.add_argument("--all", action="store_true", help="every datagram, changed or not")
    h.set_defaults(func=history)


def history(args: argparse.Namespace) -> int:
    try:
        db = connect(args.memory)
        with contextlib.closing(db):
            lines: Iterable[str] = list_runs(db) if args.list else timeline(
                db, args.run, every_datagram=args.all)
            for line in lines:
                print(line)
    except HistoryError as exc:
        raise CommandError(f"history: {exc}") from None
    except BrokenPipeError:
        return 0
    return 0


def _http(text: str) -> tuple[str, int] | None:
    if text.lower() in ("off", "none", ""):
        return None
    host, _, port = text.rpartition(":")
    return host.strip("[]") or "127.0.0.1", int(port)


def _say(lines: Iterable[str], out: TextIO = sys.stdout) -> None:
    for line in lines:
        out.write(line + "\n")
    out.flush()


class _Input:
    """Feeds ``--command`` arguments, then stdin, to the console.

    Scripted input (arguments, a pipe) is taken by the team thread itself at the start of a
    turn (``Console.add_input``), so a line written before the console wakes at sim time t
    is acted on at t, every time: a reader thread would hand it over a turn early or late
    as the machine's scheduler pleases, and a seeded lockstep run would not rerun exactly.
    Only a terminal's prompt has a thread of its own (a person types at wall time)."""

    def __init__(self, console: Console, commands: list[str], stdin: TextIO | None,
                 leave: Callable[[], None]) -> None:
        self.console = console
        self.stdin = stdin
        self.leave = leave
        self._pending = b""
        for text in commands:
            self.give(text, "args")
        if stdin is not None and not stdin.isatty():
            self._fd: int | None = stdin.fileno()
            console.add_input(self.poll_pipe)
        else:
            self._fd = None

    def give(self, text: str, source: str) -> None:
        """Queue ``text``; its echo and reply are printed together when it is answered."""
        self.console.submit(text, source).add_done_callback(
            lambda reply: _say([f"> {text}", *_reply_lines(reply)]))

    def poll_pipe(self) -> None:
        """Take every whole line the pipe holds now (never waits)."""
        if self._fd is None:
            return
        while select.select([self._fd], [], [], 0)[0]:
            chunk = os.read(self._fd, 65536)
            if not chunk:  # end of input: the console stays in the team
                self._fd = None
                break
            self._pending += chunk
        *lines, self._pending = self._pending.split(b"\n")
        if self._fd is None and self._pending:
            lines.append(self._pending)
            self._pending = b""
        for line in lines:
            self.give(line.decode(errors="replace").rstrip("\r"), "stdin")

    def start_prompt(self) -> None:
        """A terminal: prompt in a thread of its own."""
        if self.stdin is not None and self.stdin.isatty():
            threading.Thread(target=self._prompt, name="console-input", daemon=True).start()

    def _prompt(self) -> None:
        with contextlib.suppress(ImportError):
            import readline  # noqa: F401 - line editing and history at the prompt
        _say(["Hello."])
        while not self.console.stopped.is_set():
            try:
                text = input("> ")
            except EOFError:
                _say([""])
                break
            if text.strip().lower() in LEAVE_WORDS:
                break
            _say(_reply_lines(self.console.submit(text, "prompt")))
        self.leave()


def _reply_lines(reply: Future[Reply]) -> tuple[str, ...]:
    """The answer's lines, once it is given (or what went wrong)."""
    try:
        return reply.result().lines
    except Exception as exc:  # noqa: BLE001 - report and go on
        return (f"(that failed: {exc})",)


def run(args: argparse.Namespace) -> int:
    if args.console_action is not None:  # pragma: no cover - argparse routes to history
        return ExitCode.BAD_INPUT
    if not args.net:
        raise CommandError("--net URL is required (e.g. udp-broadcast://255.255.255.255:4950)")
    try:
        topo = TopoMap.from_file(args.map) if args.map else EMPTY_MAP
        http = _http(args.http)
        options = ConsoleOptions(
            net=args.net, db=args.db, map=topo, clock=args.clock, name=args.name,
            period=args.period, timeout=args.timeout, max_team=args.max_team,
            landmarks=args.landmarks, team_key=team_key(args))
        console = Console(options)
    except (ValueError, OSError) as exc:  # a WorldError is a ValueError
        raise CommandError(str(exc)) from None
    try:
        console.open()
    except (MemoryFileError, ValueError, OSError) as exc:
        raise CommandError(f"cannot open its devices: {exc}") from None
    try:
        reason = asyncio.run(_serve(console, args, http))
    finally:
        console.close()
    memory = console.options.db
    _say([f"STOPPED console ({reason}); the team's memory is in {memory}"])
    return 0


async def _serve(console: Console, args: argparse.Namespace,
                 http: tuple[str, int] | None) -> str:
    from hivemind.console.web import StatusServer  # tornado only when serving

    loop = asyncio.get_running_loop()
    done = asyncio.Event()
    why: list[str] = []

    def finish(reason: str) -> None:
        why.append(reason)
        done.set()

    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, finish, "signal")
    server = None
    url = "off"
    try:
        if http is not None:
            server = StatusServer(console, *http)
            url = server.start()
    except OSError as exc:
        raise CommandError(f"cannot serve the status page on {args.http}: {exc}") from None
    stop = threading.Event()
    until = None if args.duration is None else console.clock.now() + args.duration

    def team() -> None:
        reason = console.run(stop, until)
        loop.call_soon_threadsafe(finish, reason)

    team_thread = threading.Thread(target=team, name="console-team")
    stdin = None if args.no_stdin else sys.stdin

    def leave() -> None:
        loop.call_soon_threadsafe(finish, "user left")

    feeder = _Input(console, args.command, stdin, leave)
    # READY first: the team thread's first turn answers scripted commands, and their echo
    # must not come before the line a supervisor waits for.
    _say([f"READY console 0 page={url} net={console.options.net} db={console.options.db} "
          f"run={console.memory.run if console.memory else 0}"])
    team_thread.start()
    feeder.start_prompt()
    try:
        await done.wait()
    finally:
        stop.set()
        await asyncio.to_thread(team_thread.join)
        if server is not None:
            await server.stop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.remove_signal_handler(sig)
    return why[0] if why else "stopped"
