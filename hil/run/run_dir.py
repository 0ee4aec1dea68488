"""Run directories: where a run keeps its device paths, logs, control socket and records.

``runs/<name>-<UTC time>/`` holds ``devices.json`` (what each robot was given),
``logs/`` (one log per child and the testbed's own), ``robotN.tty`` (a stable
link to each robot's pty), ``clock.sock`` and ``control.sock``. ``hil ps``
finds live runs by their ``testbed.pid``.

A run whose testbed was killed outright (``kill -9``, a power cut) cannot tidy up: its
``testbed.pid`` names a dead process and its sockets and pty links are stale (the system
will hand those ptys to others). The next testbed to start under the same root, ``hil ps``
and ``hil report`` find such a run *cut off*: its stale files are removed, a hot SQLite
journal is rolled back, and ``cut_off.json`` says when the testbed was found gone.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hivemind import events

DEFAULT_ROOT = Path(os.environ.get("HIL_RUNS", "runs"))


@dataclass(frozen=True)
class RunDir:
    path: Path

    @classmethod
    def create(cls, name: str, root: Path | None = None) -> RunDir:
        root = root or DEFAULT_ROOT
        stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        base = root / f"{name}-{stamp}"
        path, n = base, 1
        while path.exists():
            n += 1
            path = Path(f"{base}-{n}")
        (path / "logs").mkdir(parents=True)
        return cls(path.resolve())

    @property
    def logs(self) -> Path:
        return self.path / "logs"

    @property
    def control_socket(self) -> Path:
        return self.path / "control.sock"

    @property
    def clock_socket(self) -> Path:
        return self.path / "clock.sock"

    def robot_events(self, robot_id: int) -> list[dict[str, Any]]:
        """The structured events (``hivemind.events``) in robot ``robot_id``'s log."""
        path = self.logs / f"robot{robot_id}.log"
        if not path.is_file():
            return []
        lines = path.read_text(errors="replace").splitlines()
        return [e for e in map(events.parse_line, lines) if e is not None]

    def tty_link(self, robot_id: int) -> Path:
        return self.path / f"robot{robot_id}.tty"

    def write_devices(self, devices: dict[str, Any]) -> None:
        (self.path / "devices.json").write_text(json.dumps(devices, indent=2) + "\n")

    def devices(self) -> dict[str, Any]:
        return dict(json.loads((self.path / "devices.json").read_text()))

    def write_counters(self, counters: dict[str, Any]) -> None:
        """What a live serving process counts, for ``hil ps`` (replaced whole, never torn)."""
        part = self.path / "counters.json.part"
        part.write_text(json.dumps(counters) + "\n")
        part.replace(self.path / "counters.json")

    def counters(self) -> dict[str, Any] | None:
        return self._json("counters.json")

    def _json(self, name: str) -> dict[str, Any] | None:
        """A JSON file of this run directory; None if it is missing or unreadable."""
        try:
            found: dict[str, Any] = json.loads((self.path / name).read_text())
        except (OSError, ValueError):
            return None
        return found

    def mark_live(self) -> None:
        (self.path / "testbed.pid").write_text(f"{os.getpid()}\n")

    def mark_ended(self) -> None:
        pid_file = self.path / "testbed.pid"
        if pid_file.exists():
            pid_file.unlink()

    def is_live(self) -> bool:
        pid_file = self.path / "testbed.pid"
        try:
            pid = int(pid_file.read_text())
            os.kill(pid, 0)
        except (OSError, ValueError):
            return False
        return True

    @property
    def cut_off(self) -> dict[str, Any] | None:
        """What ``mark_cut_off`` found, if this run's testbed was killed mid-run."""
        return self._json("cut_off.json")

    def check_cut_off(self) -> bool:
        """Whether this run's testbed died without ending it; if so, tidy it now."""
        if not (self.path / "testbed.pid").exists() or self.is_live():
            return False
        self.mark_cut_off()
        return True

    def mark_cut_off(self) -> None:
        """Tidy a run whose testbed died without ending it (see the module's docstring)."""
        pid_file = self.path / "testbed.pid"
        pid = pid_file.read_text().strip() if pid_file.exists() else "?"
        stale = [p for p in (self.control_socket, self.clock_socket, pid_file,
                             *self.path.glob("robot*.tty")) if p.exists() or p.is_symlink()]
        for path in stale:
            path.unlink(missing_ok=True)
        if pid.isdigit():  # the segments its cameras and clock lived in
            stale += [Path("/dev/shm") / name for name in remove_segments_of(int(pid))]
        record = self.path / "record.sqlite"
        if record.exists():  # opening it read-write rolls back a hot journal
            with contextlib.suppress(sqlite3.Error):
                sqlite3.connect(record).execute("SELECT count(*) FROM sqlite_master").close()
        (self.path / "cut_off.json").write_text(json.dumps({
            "testbed_pid": pid, "found_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "removed": sorted(p.name for p in stale)}) + "\n")


def remove_segments_of(pid: int) -> list[str]:
    """Remove the shared-memory segments a testbed of this pid made (``hil-PID-...``) and
    could not remove itself; their names."""
    try:
        names = sorted(n for n in os.listdir("/dev/shm") if n.startswith(f"hil-{pid}-"))
    except OSError:
        return []
    for name in names:
        with contextlib.suppress(OSError):
            os.unlink(f"/dev/shm/{name}")
    return names


def sweep_cut_off(root: Path | None = None) -> list[RunDir]:
    """Runs under ``root`` whose testbed died without ending them, tidied (``mark_cut_off``)."""
    root = root or DEFAULT_ROOT
    if not root.exists():
        return []
    runs = [RunDir(p.resolve()) for p in sorted(root.iterdir()) if p.is_dir()]
    return [run for run in runs if run.check_cut_off()]


def live_runs(root: Path | None = None) -> list[RunDir]:
    root = root or DEFAULT_ROOT
    if not root.exists():
        return []
    runs = [RunDir(p.resolve()) for p in sorted(root.iterdir()) if (p / "testbed.pid").exists()]
    return [r for r in runs if r.is_live()]
