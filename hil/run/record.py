"""Run records: one SQLite file per run with what happened, for replays, reports and tests.

Tables (times are sim seconds):

* ``meta(key, value)``          -- world, scenario, seed, speed, robots (JSON values)
* ``poses(t, body, x, y, yaw)`` -- ground truth at 10 Hz; body = robot id, 0 the intruder,
  ``person_body(i)`` (-1, -2, ...) passerby i (the meta's ``people`` says who wore what)
* ``datagrams(t, sender, receivers, size)`` -- every datagram the radio carried
  (receivers: a JSON list of who got it)
* ``events(t, kind, data)``     -- faults, deaths, reboots, console commands, notes (JSON)
* ``verdicts(task, data)``      -- the judges' verdicts
* ``perception(t, robot, kind, verdict, x, y, reported, truth, error)`` -- each robot's
  perception judged against the truth (``hil.run.truth``): kind ``commit`` (verdict
  ``correct``, ``wrong`` or ``false_positive``), ``doubt`` (a commit the robot did not
  believe, with the verdict the commit would have had), ``pass`` (``missed``: through a landmark's
  middle with no commit to it) or ``sighting`` (``true`` or ``false``); x, y where the robot
  truly was; reported: the landmark or colour it reported; truth: the landmark or target
  really there; error: m from the reported landmark, or the bearing error in degrees

The ``meta`` row ``realism`` holds the run's realism: its name and every setting.

Writes are batched and committed about once a sim second, so the loop is not
slowed by the disk; ``close`` commits the rest.
"""

from __future__ import annotations

import json
import logging
import sqlite3
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hil.run.judges import Verdict
    from hil.run.truth import Judged

log = logging.getLogger(__name__)

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS poses (t REAL, body INTEGER, x REAL, y REAL, yaw REAL);
CREATE TABLE IF NOT EXISTS datagrams (t REAL, sender INTEGER, receivers TEXT, size INTEGER);
CREATE TABLE IF NOT EXISTS events (t REAL, kind TEXT, data TEXT);
CREATE TABLE IF NOT EXISTS verdicts (task TEXT, data TEXT);
CREATE TABLE IF NOT EXISTS perception (t REAL, robot INTEGER, kind TEXT, verdict TEXT,
                                       x REAL, y REAL, reported TEXT, truth TEXT, error REAL);
CREATE INDEX IF NOT EXISTS poses_t ON poses (t);
"""
INTRUDER_BODY = 0


def person_body(index: int) -> int:
    """The ``poses`` body of passerby ``index`` (``World.people``): -1, -2, ..."""
    return -(index + 1)


class RunRecord:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.db = sqlite3.connect(path)
        self.db.executescript(SCHEMA)
        self._poses: list[tuple[float, int, float, float, float]] = []
        self._last_commit = 0.0
        self._datagrams_seen = 0

    def meta(self, **values: Any) -> None:
        self.db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                            [(k, json.dumps(v)) for k, v in values.items()])

    def pose(self, t: float, body: int, x: float, y: float, yaw: float) -> None:
        self._poses.append((t, body, x, y, yaw))

    def event(self, t: float, kind: str, **data: Any) -> None:
        self.db.execute("INSERT INTO events VALUES (?, ?, ?)", (t, kind, json.dumps(data)))

    def perception(self, row: Judged) -> None:
        """A judged report of a robot's perception (``hil.run.truth``)."""
        self.db.execute("INSERT INTO perception VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        (row.t, row.robot, row.kind, row.verdict, row.x, row.y, row.reported,
                         row.truth, row.error))

    def datagrams_from(self, records: list[Any]) -> None:
        """Append the radio's datagram records not yet written (it keeps a growing list)."""
        new = records[self._datagrams_seen:]
        self._datagrams_seen = len(records)
        self.db.executemany("INSERT INTO datagrams VALUES (?, ?, ?, ?)",
                            [(r.t, r.sender, json.dumps(sorted(r.receivers)), r.size)
                             for r in new])

    def verdict(self, task: str, data: dict[str, Any]) -> None:
        self.db.execute("INSERT INTO verdicts VALUES (?, ?)", (task, json.dumps(data)))

    def flush(self, t: float, force: bool = False) -> None:
        if force or t - self._last_commit >= 1.0:
            self.db.executemany("INSERT INTO poses VALUES (?, ?, ?, ?, ?)", self._poses)
            self._poses.clear()
            self.db.commit()
            self._last_commit = t

    def close(self) -> None:
        self.flush(self._last_commit, force=True)
        self.db.close()

    def finish(self, verdict: Verdict | None, datagrams: list[Any]) -> None:
        """The run's end: its verdict and the last datagrams, then closed. Whatever the disk
        does, the caller goes on closing the rest of the run."""
        try:
            if verdict is not None:
                self.verdict(verdict.task, verdict.asdict())
            self.datagrams_from(datagrams)
            self.close()
        except Exception:  # noqa: BLE001 - the rest must close whatever the disk does
            log.exception("while closing the run record")


def read_record(path: str | Path) -> dict[str, Any]:
    """A record as plain data (for reports, replays and tests)."""
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        meta = {k: json.loads(v) for k, v in db.execute("SELECT key, value FROM meta")}
        poses = db.execute("SELECT t, body, x, y, yaw FROM poses ORDER BY t, body").fetchall()
        datagrams = db.execute("SELECT t, sender, receivers, size FROM datagrams ORDER BY t"
                               ).fetchall()
        events = [(t, kind, json.loads(data)) for t, kind, data in
                  db.execute("SELECT t, kind, data FROM events ORDER BY t")]
        verdicts = [(task, json.loads(data)) for task, data in
                    db.execute("SELECT task, data FROM verdicts")]
        perception = _perception_rows(db)
    finally:
        db.close()
    return {"meta": meta, "poses": poses, "datagrams": datagrams, "events": events,
            "verdicts": verdicts, "perception": perception}


def _perception_rows(db: sqlite3.Connection) -> list[dict[str, Any]]:
    """The perception table as dicts (a record from before it existed has none)."""
    try:
        cursor = db.execute("SELECT * FROM perception ORDER BY t, robot")
    except sqlite3.OperationalError:
        return []
    names = [d[0] for d in cursor.description]
    return [dict(zip(names, row, strict=True)) for row in cursor.fetchall()]
