"""What the testbed tells people as a run goes: notes (shown with the progress, logged, and
kept in the record as events of their kind) and plain progress lines."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hil.run.record import RunRecord
from hil.world.pybullet_world import World

log = logging.getLogger("hil.run.testbed")


class Notes:
    def __init__(self, progress: Callable[[str], None] | None,
                 now: Callable[[], float]) -> None:
        self.progress = progress
        self.now = now  # sim time (0 before the world exists)
        self.record: RunRecord | None = None  # set once the record is open
        self.events: list[dict[str, Any]] = []  # deaths, faults, notes: the run's timeline

    def note(self, line: str, kind: str = "note", **data: Any) -> None:
        """A timeline entry: shown with the progress, kept for the summary and the record."""
        t = self.now()
        self.events.append({"t": round(t, 3), "note": line})
        if self.record is not None:
            self.record.event(t, kind, text=line, **data)
        self.say(line)

    def renderer(self, world: World, *, cameras: bool) -> None:
        """Say what draws the frames, where it is not the default or not what was asked."""
        if world.renderer_problem is not None:
            self.say(f"--renderer {world.camera.renderer}: {world.renderer_problem}; the "
                     "cameras are drawn with TinyRenderer")
        elif cameras and world.camera.renderer != "tiny":
            self.say(f"camera frames drawn with {world.renderer}")

    def progress_line(self, world: World, running: Callable[[int], bool],
                      wall_seconds: float) -> None:
        """Every few sim seconds: the time, the speed, who is alive and where."""
        alive = sum(running(r.robot_id) for r in world.robots)
        poses = "  ".join(f"{r.robot_id}:({r.pose()[0]:.1f},{r.pose()[1]:.1f})"
                          for r in world.robots)
        self.say(f"t={world.time:6.1f} s  x{world.time / wall_seconds:5.2f}  robots alive "
                 f"{alive}/{len(world.robots)}  {poses}")

    def say(self, line: str) -> None:
        log.info("%s", line)
        if self.progress:
            self.progress(line)


def log_to(path: Path) -> logging.Handler:
    """Log the testbed's lines (INFO and up) to ``path`` too: the run's ``testbed.log``."""
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
    handler.setLevel(logging.INFO)
    root = logging.getLogger()
    root.addHandler(handler)
    if root.level > logging.INFO or root.level == logging.NOTSET:
        root.setLevel(logging.INFO)
    return handler
