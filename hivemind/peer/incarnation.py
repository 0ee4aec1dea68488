"""A robot's incarnation: a number that is larger at every boot, across crashes and power loss.

Receivers order incarnations (docs/protocol.md, section 6): a datagram of an older one is a
replay or a relic and is never adopted while the newer one is heard. So the number must grow
from boot to boot even when the robot was switched off mid-run, its clock was reset, or the
file below was lost:

    next = max(previous + 1, whole seconds of the wall clock)

``previous`` is read from ``STATE_DIR/incarnation-ID``, and the new value is written there
(flushed to disk, then renamed into place) before the robot sends anything. With the file,
two boots within one second, or a clock set back, still count up; without it (a fresh SD
card), the clock still moves the number past every earlier boot's. A u32 of seconds lasts
until 2106.
"""

from __future__ import annotations

import os
from pathlib import Path

from hivemind.drivers.clock import calendar_seconds

STATE_ENV = "HIVEMIND_STATE_DIR"
U32 = 0xFFFFFFFF


def state_dir() -> Path:
    """Where a robot keeps what must survive its reboots: ``$HIVEMIND_STATE_DIR``, else the
    XDG state folder (``~/.local/state/hivemind``)."""
    given = os.environ.get(STATE_ENV)
    if given:
        return Path(given)
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "hivemind"


def next_incarnation(robot_id: int, folder: Path | None = None,
                     now: float | None = None) -> int:
    """This boot's incarnation for ``robot_id``, recorded before it is returned."""
    folder = folder if folder is not None else state_dir()
    path = folder / f"incarnation-{robot_id}"
    try:
        previous = int(path.read_text().strip())
    except (OSError, ValueError):
        previous = 0
    seconds = int(calendar_seconds() if now is None else now)
    value = min(U32, max(previous + 1, seconds))
    folder.mkdir(parents=True, exist_ok=True)
    scratch = path.with_name(f".{path.name}.{os.getpid()}")
    with open(scratch, "w") as f:
        f.write(f"{value}\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(scratch, path)
    return value
