"""The campaign database (SQLite): the campaign file, and one row per cell as it finishes.

A row is written once (its key is the cell's), so a cell run twice -- a worker that died
after finishing, a resumed campaign racing a late result -- is never counted twice, and
what finished before a Ctrl-C, a killed worker or a lost machine is there for ``--resume``.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Any

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS results (
    key TEXT PRIMARY KEY,
    cell TEXT NOT NULL,
    result TEXT NOT NULL,
    outcome TEXT,
    success INTEGER NOT NULL,
    finished REAL NOT NULL
);
"""


class CampaignDB:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.db = sqlite3.connect(self.path)
        self.db.executescript(SCHEMA)
        self.db.commit()

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> CampaignDB:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def meta(self, key: str) -> Any:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return json.loads(row[0]) if row else None

    def set_meta(self, key: str, value: Any) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))
        self.db.commit()

    def done(self) -> set[str]:
        return {key for (key,) in self.db.execute("SELECT key FROM results")}

    def add(self, key: str, cell_json: str, result: dict[str, Any]) -> bool:
        """Record a cell's result; False if it was already recorded (the first one stands)."""
        cursor = self.db.execute(
            "INSERT OR IGNORE INTO results VALUES (?, ?, ?, ?, ?, ?)",
            (key, cell_json, json.dumps(result), result.get("outcome"),
             int(bool(result.get("success"))), time.time()))
        self.db.commit()
        return cursor.rowcount == 1

    def rows(self) -> list[tuple[str, dict[str, Any]]]:
        """Each finished cell (its JSON) with its result, in the order they finished."""
        rows = self.db.execute("SELECT cell, result FROM results ORDER BY finished").fetchall()
        return [(cell, json.loads(r)) for cell, r in rows]

    def results(self) -> list[dict[str, Any]]:
        rows = self.db.execute("SELECT result FROM results ORDER BY finished").fetchall()
        return [json.loads(r) for (r,) in rows]


def open_existing(path: str | Path) -> CampaignDB:
    """A campaign database that must exist (for reports): a clear error if it does not."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no campaign database at {p}")
    try:
        db = CampaignDB(p)
        db.meta("spec")
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"{p} is not a campaign database ({exc})") from None
    return db
