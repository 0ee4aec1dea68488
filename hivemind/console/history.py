"""``hivemind console history DB``: a run's timeline from the team's memory.

One line per event, command and datagram, in time order (seconds since the run
started). A datagram line shows what changed since the same robot's previous
datagram (all of its values for the first datagram of an incarnation);
datagrams that changed nothing are left out unless ``--all`` is given, and the
sequence numbers show where they were.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hivemind.console.lexicon import format_alist
from hivemind.peer.catalog import split_landmark_pair
from hivemind.roles import ROLE_NAMES, iter_bits


class HistoryError(RuntimeError):
    pass


def connect(path: str | Path) -> sqlite3.Connection:
    if not Path(path).is_file():
        raise HistoryError(f"{path}: no such memory file")
    try:
        db = sqlite3.connect(f"file:{Path(path).resolve()}?mode=ro", uri=True)
        db.execute("SELECT 1 FROM runs LIMIT 1")
    except sqlite3.Error as exc:
        raise HistoryError(f"{path}: not a console memory: {exc}") from exc
    return db


def list_runs(db: sqlite3.Connection) -> Iterator[str]:
    rows = db.execute(
        "SELECT r.id, r.started_at, r.name, r.net, r.map, r.ended,"
        " (SELECT COUNT(*) FROM datagrams d WHERE d.run = r.id),"
        " (SELECT COUNT(*) FROM commands c WHERE c.run = r.id) FROM runs r ORDER BY r.id")
    for run, started, name, net, map_name, ended, ndg, ncmd in rows:
        length = "running or killed" if ended is None else f"{ended:.1f} s"
        yield (f"run {run}: {started}  {name}  net {net}  map {map_name}  {length}, "
               f"{ndg} datagrams, {ncmd} commands")


class _Names:
    def __init__(self, landmarks: list[str]) -> None:
        self.landmarks = landmarks

    def node(self, i: Any) -> str:
        if i is None:
            return "#f"
        return self.landmarks[i] if 0 <= i < len(self.landmarks) else f"L{i}"

    def pair(self, code: int) -> str:
        a, b = split_landmark_pair(code)
        return f"{self.node(a)}-{self.node(b)}"

    def corridors(self, rows: list[int] | None) -> set[str]:
        out = set()
        for i, row in enumerate(rows or []):
            for j in iter_bits(row):
                a, b = min(i, j), max(i, j)
                out.add(f"{self.node(a)}-{self.node(b)}")
        return out


def _fields(v: dict[str, Any], prev: dict[str, Any] | None, n: _Names) -> list[str]:
    """Readable values of one datagram (only those changed since ``prev``)."""
    def changed(*keys: str) -> bool:
        return prev is None or any(v.get(k) != prev.get(k) for k in keys)

    out = []
    if changed("role_bindings") and (prev is not None or v.get("role_bindings") is not None):
        b = v.get("role_bindings")
        out.append("bindings " + ("#f" if b is None else format_alist(tuple(map(tuple, b)))))
    def given(*keys: str) -> bool:  # worth showing: changed, and not #f from the start
        return changed(*keys) and (prev is not None or any(v.get(k) is not None for k in keys))

    if given("source_node", "dest_node"):
        source, dest = v.get("source_node"), v.get("dest_node")
        out.append(f"at {n.node(source)}" if source == dest
                   else f"{n.node(source)} -> {n.node(dest)}")
    if given("base_x", "base_y"):
        x, y = v.get("base_x"), v.get("base_y")
        out.append("base #f" if x is None or y is None else f"base ({x}, {y}) mm")
    if changed("searched"):
        now = n.corridors(v.get("searched"))
        if prev is None:
            if now:
                out.append("searched " + ", ".join(sorted(now)))
        else:
            before = n.corridors(prev.get("searched"))
            delta = [f"+{c}" for c in sorted(now - before)]
            delta += [f"-{c}" for c in sorted(before - now)]
            out.append("searched " + ", ".join(delta))
    if changed("self_know_location", "role_locations"):
        mask = v.get("self_know_location") or 0
        locs = v.get("role_locations") or []
        known = []
        for r in iter_bits(mask):
            where = locs[r] if r < len(locs) else None
            known.append(ROLE_NAMES[r] + ("" if where is None else f" near {n.pair(where)}"))
        if known or prev is not None:
            out.append("knows " + (", ".join(known) if known else "nothing"))
    return out


def timeline(db: sqlite3.Connection, run: int | None = None, *,
             every_datagram: bool = False) -> Iterator[str]:
    if run is None:
        row = db.execute("SELECT MAX(id) FROM runs").fetchone()
        if row is None or row[0] is None:
            raise HistoryError("the memory holds no run yet")
        run = int(row[0])
    info = db.execute("SELECT started_at, name, net, map, landmarks, period, timeout, reloaded,"
                      " ended FROM runs WHERE id=?", (run,)).fetchone()
    if info is None:
        raise HistoryError(f"no run {run} (see --list)")
    started, name, net, map_name, landmarks, period, timeout, reloaded, ended = info
    names = _Names(json.loads(landmarks or "[]"))
    yield (f"run {run}: console {name}, started {started}, net {net}, map {map_name}, "
           f"period {period} s, dead timeout {timeout} s")
    if reloaded:
        yield f"reloaded from memory: {reloaded}"
    rows: list[tuple[float, int, str, tuple[Any, ...]]] = []
    for t, kind, robot, detail in db.execute(
            "SELECT t, kind, robot, detail FROM events WHERE run=?", (run,)):
        order = {"start": -1, "stop": 3}.get(kind, 0)  # at equal times: start first, stop last
        rows.append((t, order, "event", (kind, robot, json.loads(detail or "{}"))))
    for t, source, text, accepted, bindings, reply in db.execute(
            "SELECT t, source, text, accepted, bindings, reply FROM commands WHERE run=?", (run,)):
        rows.append((t, 1, "command", (source, text, accepted, bindings, reply)))
    for rec in db.execute("SELECT t, sender, incarnation, sequence, size, tfa, vals"
                          " FROM datagrams WHERE run=?", (run,)):
        rows.append((rec[0], 2, "datagram", rec[1:]))
    rows.sort(key=lambda r: (r[0], r[1]))
    previous: dict[int, tuple[int, dict[str, Any]]] = {}
    for t, _, what, data in rows:
        stamp = f"{t:9.3f}"
        if what == "event":
            yield from _event_lines(stamp, *data)
        elif what == "command":
            yield from _command_lines(stamp, *data)
        else:
            sender, incarnation, sequence, size, tfa, vals = data
            v = json.loads(vals)
            prev = previous.get(sender)
            base = prev[1] if prev is not None and prev[0] == incarnation else None
            previous[sender] = (incarnation, v)
            fields = _fields(v, base, names)
            if not fields and not every_datagram:
                continue
            line = f"{stamp}  robot {sender:<3} #{sequence} " + ("; ".join(fields) or "no change")
            if every_datagram:
                hears = json.loads(tfa or "{}")
                heard = ", ".join(f"{k}:{a / 10:.1f}s" for k, a in hears.items()) or "nobody"
                line += f"  [{size} B, hears {heard}]"
            yield line
    if ended is None:
        yield "(the run has no stop record: still running, or the console was killed)"


def _event_lines(stamp: str, kind: str, robot: int | None, detail: dict[str, Any]
                 ) -> Iterator[str]:
    who = "console  " if robot is None else f"robot {robot:<3}"
    if kind == "joined":
        yield f"{stamp}  {who} joined (incarnation {detail['incarnation']:08x})"
    elif kind == "died":
        yield f"{stamp}  {who} died (last heard at {detail['last_heard']:.3f})"
    elif kind == "rejoined":
        how = "rebooted" if detail.get("rebooted") else "back from silence"
        yield f"{stamp}  {who} rejoined ({how}, incarnation {detail['incarnation']:08x})"
    elif kind == "hears_me":
        yield f"{stamp}  {who} {'hears' if detail['hears'] else 'no longer hears'} the console"
    elif kind == "start":
        yield f"{stamp}  {who} start"
    elif kind == "stop":
        yield f"{stamp}  {who} stop ({detail.get('datagrams', 0)} datagrams stored)"
    else:
        yield f"{stamp}  {who} {kind} {detail}"


def _command_lines(stamp: str, source: str, text: str, accepted: int, bindings: str | None,
                   reply: str) -> Iterator[str]:
    sent = ""
    if accepted and bindings is not None:
        sent = "  -> sent " + format_alist(tuple((w, m) for w, m in json.loads(bindings)))
    yield f"{stamp}  console   > {text}   [{source}]{sent}"
    for line in reply.splitlines():
        yield f"{'':9}            {line}"
