"""The peer host: a ``PeerCore`` on a transport and a clock (the only I/O of the layer).

One loop iteration: tick the core at the clock's ``now`` and send what it
returns; then wait for datagrams until the core's next deadline and feed each
to the core with its arrival time. On the wall clock the wait is the socket's
own timeout; on any other clock (a test's manual clock, the testbed's sim
clock) the host drains what has arrived and sleeps on the clock, so time moves
only as the clock says.

With a ``batch`` of B seconds (the robot's decision cycle, 0.1 s) the host does not wake
for every datagram: it sleeps to the next deadline or B seconds, whichever is first, and
then takes everything that arrived, stamped with the time it took them. In a team of N
that is 1/B wake-ups a second instead of N, which is what lets 100 peers share two cores;
arrival times (and so death and rejoin times) are then late by up to B.

A flood would fill the socket's receive buffer while the host sleeps, and the kernel would
drop what comes next, a teammate's datagrams with the rest. So a batch whose drain found
``FLOOD_MARK`` datagrams or more is followed by batches that read the socket as datagrams
come (stamped as they are read) until one is quiet again: a flood costs CPU, not membership.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from hivemind.drivers.clock import Clock, WallClock
from hivemind.drivers.net import Transport
from hivemind.peer.awareness import MembershipEvent
from hivemind.peer.core import PeerCore

log = logging.getLogger(__name__)

DRAIN_LIMIT = 1000  # datagrams handled before the core is ticked again (flood guard)
# A batch this busy is no team's traffic (a team of 100 sends 10 in a tenth of a second):
# the next batch reads the socket as datagrams come, not once at its end.
FLOOD_MARK = 64


class Peer:
    def __init__(
        self,
        core: PeerCore,
        transport: Transport,
        clock: Clock,
        *,
        on_event: Callable[[MembershipEvent], None] | None = None,
        on_send: Callable[[bytes, float], None] | None = None,
        batch: float = 0.0,
    ) -> None:
        self.core = core
        self.transport = transport
        self.clock = clock
        self._on_event = on_event
        self._on_send = on_send
        self._wall = isinstance(clock, WallClock)
        self.batch = batch
        self.flooded = False  # the last batch was a flood: read as datagrams come
        self.flooded_batches = 0

    def step(self, max_wait: float | None = None) -> None:
        """Tick, send, and wait for input until the next deadline (or ``max_wait``)."""
        now = self.clock.now()
        for datagram in self.core.tick(now):
            self.transport.send(datagram)
            if self._on_send is not None:
                self._on_send(datagram, now)
        self._flush_events()
        deadline = self.core.next_deadline()
        if max_wait is not None:
            deadline = min(deadline, now + max_wait)
        if self._wall and self.batch > 0:
            self._batch(min(deadline, now + self.batch))
        elif self._wall:
            first = self.transport.recv(max(0.0, deadline - self.clock.now()))
            if first is not None:
                self.core.receive(first, self.clock.now())
                self._drain()
        else:
            self._drain()
            self.clock.sleep_until(deadline)
            self._drain()
        self._flush_events()

    def run(self, until: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """Loop ``step`` until clock time ``until`` or until ``stop()`` is true."""
        while (until is None or self.clock.now() < until) and not (stop is not None and stop()):
            wait = None if until is None else max(0.0, until - self.clock.now())
            self.step(wait)

    def close(self) -> None:
        self.transport.close()

    def _batch(self, until: float) -> None:
        """One decision cycle's wait: asleep, then what arrived; or, after a flood, reading
        as datagrams come so that the kernel's buffer never fills."""
        taken = 0
        if self.flooded:
            self.flooded_batches += 1
            while (left := until - self.clock.now()) > 0:
                data = self.transport.recv(left)
                if data is None:
                    break
                self.core.receive(data, self.clock.now())
                taken += 1
        else:
            self.clock.sleep_until(until)
        taken += self._drain()
        self.flooded = taken >= FLOOD_MARK

    def _drain(self) -> int:
        for taken in range(DRAIN_LIMIT):
            data = self.transport.recv(0.0)
            if data is None:
                return taken
            self.core.receive(data, self.clock.now())
        return DRAIN_LIMIT

    def _flush_events(self) -> None:
        for event in self.core.events():
            log.info("membership: %s", event)
            if self._on_event is not None:
                self._on_event(event)
