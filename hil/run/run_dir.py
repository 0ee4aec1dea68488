"""Run directories: where a run keeps its device paths, logs, control socket and records.

``runs/<name>-<UTC time>/`` holds ``devices.json`` (what each robot was given),
``logs/`` (one log per child and the testbed's own), ``robotN.tty`` (a stable
link to each robot's pty), ``clock.sock`` and ``control.sock``. ``hil ps``
finds live runs by their ``testbed.pid``.
"""

from __future__ import annotations

import json
import os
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


def live_runs(root: Path | None = None) -> list[RunDir]:
    root = root or DEFAULT_ROOT
    if not root.exists():
        return []
    runs = [RunDir(p.resolve()) for p in sorted(root.iterdir()) if (p / "testbed.pid").exists()]
    return [r for r in runs if r.is_live()]
