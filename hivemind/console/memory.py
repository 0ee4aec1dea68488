"""The team's long-lived memory: an SQLite file (seed 10.2's proposal).

Every console start is a *run*. Within it the console stores, each with its
time (seconds since the run started, on the console's clock):

``datagrams``  every datagram it accepted: sender, incarnation, sequence, size,
               the sender's TFA list, the decoded values (JSON) and the raw bytes
``commands``   every line a user gave it, where from, whether it parsed, the
               bindings it sent (NULL for status, help and rejected lines) and
               the answer it gave
``events``     membership (joined, died, rejoined, hears_me), start and stop
``state``      one row: the last known team state (the command in force and the
               team's knowledge), rewritten when it changes

On start a console reads ``state`` back and carries on from it (see
``hivemind.console.team``). The file is in WAL mode, so ``hivemind console
history`` can read it while a console writes. Commands and state are
committed at once; datagrams and events at most every ``COMMIT_EVERY`` seconds.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hivemind.console.lexicon import Command
from hivemind.console.team import Heard, Knowledge

SCHEMA_VERSION = 1
COMMIT_EVERY = 0.5

_TABLES = """
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY, started_at TEXT NOT NULL, name TEXT, net TEXT, map TEXT,
    landmarks TEXT, period REAL, timeout REAL, schema_id INTEGER, incarnation INTEGER,
    reloaded TEXT, ended REAL);
CREATE TABLE IF NOT EXISTS datagrams (
    run INTEGER NOT NULL, t REAL NOT NULL, sender INTEGER, incarnation INTEGER,
    sequence INTEGER, size INTEGER, tfa TEXT, vals TEXT, raw BLOB);
CREATE TABLE IF NOT EXISTS commands (
    run INTEGER NOT NULL, t REAL NOT NULL, source TEXT, text TEXT, accepted INTEGER,
    bindings TEXT, reply TEXT);
CREATE TABLE IF NOT EXISTS events (
    run INTEGER NOT NULL, t REAL NOT NULL, kind TEXT, robot INTEGER, detail TEXT);
CREATE TABLE IF NOT EXISTS state (
    key TEXT PRIMARY KEY, run INTEGER, t REAL, value TEXT);
CREATE INDEX IF NOT EXISTS datagrams_run ON datagrams (run, t);
CREATE INDEX IF NOT EXISTS commands_run ON commands (run, t);
CREATE INDEX IF NOT EXISTS events_run ON events (run, t);
"""


class MemoryFileError(RuntimeError):
    """The memory file cannot be used."""


@dataclass(frozen=True)
class RunInfo:
    name: str
    net: str
    map_name: str
    landmark_names: list[str]
    period: float
    timeout: float
    schema_id: int
    incarnation: int


@dataclass(frozen=True)
class TeamState:
    """What a console remembers between runs."""

    command: Command | None
    knowledge: dict[str, Any]
    landmarks: int
    run: int
    t: float


def command_json(c: Command | None) -> Any:
    if c is None:
        return None
    return {"verb": c.verb, "argument": c.argument, "bindings": [list(b) for b in c.bindings]}


def command_from_json(data: Any) -> Command | None:
    if not isinstance(data, dict):
        return None
    bindings = tuple((str(w), int(m)) for w, m in data.get("bindings", []))
    return Command(str(data["verb"]), data.get("argument"), bindings)


class Memory:
    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self.db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            version = self.db.execute("PRAGMA user_version").fetchone()[0]
            if version not in (0, SCHEMA_VERSION):
                raise MemoryFileError(f"{self.path}: memory schema {version}, expected "
                                   f"{SCHEMA_VERSION}")
            self.db.executescript(_TABLES)
            self.db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
        except sqlite3.Error as exc:
            raise MemoryFileError(f"{self.path}: cannot open the memory: {exc}") from exc
        self.run = 0
        self.t0 = 0.0
        self._in_tx = False
        self._last_commit = 0.0
        self.datagrams = 0

    # ------------------------------------------------------------ runs

    def last_state(self) -> TeamState | None:
        row = self.db.execute("SELECT run, t, value FROM state WHERE key='team'").fetchone()
        if row is None:
            return None
        value = json.loads(row[2])
        return TeamState(command_from_json(value.get("command")), value.get("knowledge", {}),
                         int(value.get("landmarks", 0)), row[0], row[1])

    def start_run(self, t0: float, info: RunInfo, reloaded: str | None) -> int:
        self.t0 = t0
        cur = self.db.execute(
            "INSERT INTO runs (started_at, name, net, map, landmarks, period, timeout, schema_id,"
            " incarnation, reloaded) VALUES (?,?,?,?,?,?,?,?,?,?)",
            (datetime.now(UTC).isoformat(timespec="seconds"), info.name, info.net, info.map_name,
             json.dumps(info.landmark_names), info.period, info.timeout, info.schema_id,
             info.incarnation, reloaded))
        self.run = int(cur.lastrowid or 0)
        self.event(t0, "start", None, {"reloaded": reloaded})
        self.commit()
        return self.run

    def end_run(self, t: float) -> None:
        self.event(t, "stop", None, {"datagrams": self.datagrams})
        self._begin()
        self.db.execute("UPDATE runs SET ended=? WHERE id=?", (t - self.t0, self.run))
        self.commit()

    # ------------------------------------------------------------ records

    def _begin(self) -> None:
        if not self._in_tx:
            self.db.execute("BEGIN")
            self._in_tx = True

    def datagram(self, h: Heard) -> None:
        self._begin()
        self.db.execute(
            "INSERT INTO datagrams VALUES (?,?,?,?,?,?,?,?,?)",
            (self.run, h.t - self.t0, h.sender, h.incarnation, h.sequence, h.size,
             json.dumps(h.tfa), json.dumps(h.values), h.raw))
        self.datagrams += 1

    def event(self, t: float, kind: str, robot: int | None, detail: dict[str, Any]) -> None:
        self._begin()
        self.db.execute("INSERT INTO events VALUES (?,?,?,?,?)",
                        (self.run, t - self.t0, kind, robot, json.dumps(detail)))

    def command(self, t: float, source: str, text: str, reply: tuple[str, ...], *,
                accepted: bool, sent: Command | None) -> None:
        self._begin()
        self.db.execute(
            "INSERT INTO commands VALUES (?,?,?,?,?,?,?)",
            (self.run, t - self.t0, source, text, int(accepted),
             None if sent is None else json.dumps([list(b) for b in sent.bindings]),
             "\n".join(reply)))
        self.commit()

    def save_state(self, t: float, command: Command | None, knowledge: Knowledge) -> None:
        value = {"command": command_json(command), "knowledge": knowledge.as_json(),
                 "landmarks": knowledge.landmarks}
        self._begin()
        self.db.execute("INSERT OR REPLACE INTO state VALUES ('team', ?, ?, ?)",
                        (self.run, t - self.t0, json.dumps(value)))
        self.commit()

    # ------------------------------------------------------------ transactions

    def commit(self, now: float | None = None) -> None:
        if self._in_tx:
            self.db.execute("COMMIT")
            self._in_tx = False
        if now is not None:
            self._last_commit = now

    def maybe_commit(self, now: float) -> None:
        if self._in_tx and now - self._last_commit >= COMMIT_EVERY:
            self.commit(now)

    def close(self) -> None:
        self.commit()
        self.db.close()
