"""What the robots did, as they logged it: the structured events (``hivemind.events``) among
the whole lines of their logs, read on from where the last read ended, in time order.

What they said (for the summary, the viewer and the town crier's judge), their task modes
(for the record's timeline and the viewer's tags), what they noticed of their teammates'
deaths and rejoins (for the summary), and what their perception reported -- landmark
commits and tracker sightings -- for the judge of perception (``hil.run.truth``). A robot's
log is its own stdout and stderr, so this is what a person following the run reads too; the
events are JSON lines, never the prose.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from hivemind import events

# perception's reports, for hil.run.truth
PERCEIVED = ("arrived", "doubted", "sighting", "approach")


class RobotEvents:
    def __init__(self, logs: Path, *, said: Callable[[float, int, str], None],
                 mode: Callable[[float, int, str], None],
                 perceived: Callable[[dict[str, Any]], None] | None = None,
                 localized: Callable[[float, int, dict[str, Any]], None] | None = None
                 ) -> None:
        """``said(t, robot, text)`` and ``mode(t, robot, mode)`` hear of each as it is read,
        ``perceived(event)`` of each ``arrived`` and ``sighting`` event, and
        ``localized(t, robot, event)`` of a rebooted robot that found where it is."""
        self.logs = logs
        self._said = said
        self._mode = mode
        self._perceived = perceived
        self._localized = localized
        self._read_to: dict[Path, int] = {}  # robot log -> bytes read
        self.spoken: list[dict[str, Any]] = []  # every line said: t, robot, text
        self.modes: dict[int, str] = {}  # robot -> the task mode it last reported
        self.membership: list[dict[str, Any]] = []  # teammates marked dead / taken back

    def read(self) -> None:
        """Take in what the robots logged since the last read (whole lines only)."""
        happened: list[dict[str, Any]] = []
        for path in sorted(self.logs.glob("robot*.log")):
            with path.open("rb") as f:
                f.seek(self._read_to.get(path, 0))
                data = f.read()
            whole = data[: data.rfind(b"\n") + 1]
            self._read_to[path] = self._read_to.get(path, 0) + len(whole)
            for line in whole.decode(errors="replace").splitlines():
                event = events.parse_line(line)
                if event is not None and isinstance(event.get("t"), int | float):
                    happened.append(event)
        happened.sort(key=lambda e: (e["t"], e.get("robot", 0)))
        for event in happened:
            self._take(event)

    def _take(self, event: dict[str, Any]) -> None:
        t, robot, kind = float(event["t"]), int(event.get("robot", 0)), event["event"]
        if kind == "said":
            text = str(event.get("text", ""))
            self.spoken.append({"t": t, "robot": robot, "text": text})
            self._said(t, robot, text)
        elif kind == "mode":
            self.modes[robot] = str(event.get("mode"))
            self._mode(t, robot, self.modes[robot])
        elif kind in PERCEIVED and self._perceived is not None:
            self._perceived({**event, "t": t, "robot": robot})
        elif kind == "localized" and self._localized is not None:
            self._localized(t, robot, event)
        elif kind == "teammate" and event.get("state") in ("dead", "rejoined"):
            self.membership.append({"t": t, "by": robot, "robot": int(event["teammate"]),
                                    "event": event["state"]})
