"""The testbed loop: a sequence of services, each a room for one per-step concern.

Theory of operation. A control step (1/60 s of sim time) runs every service once, in the
order the testbed wires them (``hil.run.testbed``): the serial lines settle, the radio
sends what the robots sent, physics steps, the sensors and devices read the world, faults
act, the judge observes, and then the clock wakes the robots; what is left (drawing the
next frames, the record, the viewer) happens while they think. Between steps the loop
serves I/O (``serve``): robots' bytes and datagrams arrive whenever they are sent.

Each service declares what it ``reads`` and ``writes`` each step, by the names of shared
things (``world``, ``frames``, ``serial``, ...). ``check_order`` holds the order to them, so
it is protected by data, not by comments:

- a service reads a thing only after every service that writes it this step, unless it
  declares the read ``lagged`` (it means the thing as it stood at the last step);
- once the robots are woken (the service that writes ``wake``), no service writes what
  a robot reads (``ROBOT_INPUTS``): a robot wakes to a world that is all there, and the
  run is the same to the bit whatever the machine's load.

A new per-step concern (a reality model, people walking the corridors) is a new service
with its declaration, put where its reads and writes say.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Sequence

log = logging.getLogger(__name__)

# What a robot's program reads from the world: drawn frames, bytes on its serial line,
# datagrams on its socket, and the sim time itself.
ROBOT_INPUTS = frozenset({"frames", "serial", "radio", "wake"})
WAKE = "wake"


class LoopOrderError(ValueError):
    """Services wired in an order that contradicts what they read and write."""


class Service:
    """One per-step concern of the loop. Subclasses set the declarations and override what
    they do; the defaults do nothing."""

    name = "service"
    reads: frozenset[str] = frozenset()
    writes: frozenset[str] = frozenset()
    lagged: frozenset[str] = frozenset()  # reads that mean the last step's value

    def serve(self) -> None:
        """Between steps: take what has arrived (sockets, ptys)."""

    def step(self) -> None:
        """Once a control step, in the loop's order."""

    def close(self) -> None:
        """At the end of the run."""


def check_order(services: Sequence[Service]) -> None:
    """Raise ``LoopOrderError`` if ``services`` in this order break their declarations."""
    problems = []
    for i, service in enumerate(services):
        for thing in sorted(service.reads - service.lagged):
            later = [s.name for s in services[i + 1:] if thing in s.writes]
            if later:
                problems.append(f"{service.name} reads {thing} before {', '.join(later)} "
                                f"writes it (declare it lagged if it means the last step's)")
    woken = [i for i, s in enumerate(services) if WAKE in s.writes]
    if woken:
        for service in services[woken[0] + 1:]:
            late = sorted(service.writes & ROBOT_INPUTS)
            if late:
                problems.append(f"{service.name} writes {', '.join(late)} after the robots "
                                f"are woken ({services[woken[0]].name})")
    if problems:
        raise LoopOrderError("; ".join(problems))


class Pipeline:
    """The services of a run, in their checked order."""

    def __init__(self, services: Iterable[Service]) -> None:
        self.services = list(services)
        check_order(self.services)
        # Only the services that do something there: serve runs many times a step while
        # the loop waits for the robots, and a profile counted the no-op calls.
        self._serving = [s for s in self.services if type(s).serve is not Service.serve]
        self._stepping = [s for s in self.services if type(s).step is not Service.step]

    def serve(self) -> None:
        for service in self._serving:
            service.serve()

    def step(self) -> None:
        for service in self._stepping:
            service.step()

    def close(self) -> None:
        for service in reversed(self.services):
            try:
                service.close()
            except Exception:  # noqa: BLE001 - close the rest whatever one of them does
                log.exception("while closing %s", service.name)


class Pacer:
    """Wall-clock pacing for a run at ``speed`` sim seconds per wall second (None or 0: as
    fast as the clock lets it go)."""

    def __init__(self, speed: float | None) -> None:
        self.speed = speed or 0.0
        self.started_wall = time.monotonic()
        self.time_offset = 0.0  # sim time when the pacing (re)started

    def restart(self, sim_time: float) -> None:
        self.started_wall = time.monotonic()
        self.time_offset = sim_time

    def restart_wall(self) -> None:
        """The world has not started yet: its wall time starts now."""
        self.started_wall = time.monotonic()

    def hold(self, sim_time: float) -> None:
        """The world was held (a robot booting): resume from here rather than rush."""
        if self.speed:
            self.started_wall = time.monotonic() - (sim_time - self.time_offset) / self.speed

    def lag(self, t_next: float) -> float:
        """Wall seconds until the world may step to ``t_next`` (<= 0: now)."""
        if not self.speed:
            return 0.0
        return self.started_wall + (t_next - self.time_offset) / self.speed - time.monotonic()

    def wall_seconds(self) -> float:
        return max(time.monotonic() - self.started_wall, 1e-9)
