"""Run an emulated base and an rFLEX client in one thread, in lockstep, over a real pty.

``Lockstep.step(dt)`` moves time on by ``dt`` for both sides and makes sure
every byte written on either side has been read by the other before it
returns: a pty delivers asynchronously (spec section 5: written data "can take
a moment" to reach the other end), so without this a test's outcome would
depend on the machine's load. The waits are ``select`` calls with a hang guard,
never sleeps.

Order within a step: the client's commands (written at the previous time) are
handed to the controller first; then the controller ticks to the new time (and
the world steps, when there is one); then the client reads what the base sent
and runs its own timers (which may write commands for the next step).
"""

from __future__ import annotations

import select
from typing import Protocol

from firmware_emu.pty_host import PtyHost


class Client(Protocol):
    """What Lockstep needs of a client (``hivemind.drivers.rflex_base.RflexBase`` fits)."""

    @property
    def bytes_sent(self) -> int: ...

    @property
    def bytes_received(self) -> int: ...

    def update(self, timeout: float = 0.0) -> int: ...


class SettableClock(Protocol):
    def now(self) -> float: ...

    def set(self, t: float) -> None: ...


class Stepper(Protocol):
    """A world: ``step()`` advances ``control_dt`` seconds of ``time``."""

    time: float
    control_dt: float

    def step(self) -> None: ...


class DeliveryStalled(AssertionError):
    """Bytes written on the pty did not arrive within the hang guard."""


class Lockstep:
    def __init__(self, hosts: list[PtyHost], clients: list[Client], clock: SettableClock,
                 *, world: Stepper | None = None, hang_guard_s: float = 5.0) -> None:
        self.hosts = hosts
        self.clients = clients
        self.clock = clock
        self.world = world
        self.hang_guard_s = hang_guard_s
        self.now = clock.now()
        for h in hosts:
            h.service(self.now)

    @property
    def dt(self) -> float:
        """The natural step: the world's control period (10 ms without a world)."""
        return self.world.control_dt if self.world is not None else 0.01

    def step(self, dt: float | None = None) -> None:
        if self.world is not None:
            if dt is not None and abs(dt - self.world.control_dt) > 1e-12:
                raise ValueError(f"with a world, steps are its control period "
                                 f"{self.world.control_dt} s")
            new = self.world.time + self.world.control_dt
        else:
            new = self.now + (self.dt if dt is None else dt)
        self.deliver_to_hosts()
        for h in self.hosts:
            h.service(new)  # ticks the controllers: motor targets reach the bodies
        if self.world is not None:
            self.world.step()
            new = self.world.time
        self.now = new
        self.clock.set(new)
        self.deliver_to_clients()

    def run(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds / self.dt))):
            self.step()

    def deliver_to_hosts(self) -> None:
        """Service each host (at the current time) until it has read all its client wrote."""
        for h, c in zip(self.hosts, self.clients, strict=True):
            waited = 0.0
            while h.controller.counters.bytes_received < c.bytes_sent:
                if waited > self.hang_guard_s:
                    raise DeliveryStalled(f"{h.name}: the client's bytes did not arrive")
                select.select([h.fileno()], [], [], 0.05)
                waited += 0.05
                h.service(self.now)

    def deliver_to_clients(self) -> None:
        """Let each client read everything its host wrote, then run its timers."""
        for h, c in zip(self.hosts, self.clients, strict=True):
            waited = 0.0
            c.update()
            while c.bytes_received < h.bytes_written:
                if waited > self.hang_guard_s:
                    raise DeliveryStalled(f"{h.name}: the base's bytes did not reach the client")
                c.update(timeout=0.05)
                waited += 0.05
