"""The console at run time: peer id 0 on its devices, driven by one team thread.

Theory of operation. All team state (the peer core, the team view, the memory
file) belongs to the *team thread*, which loops: take the commands waiting in
its queue and answer them; set the console's shared values; ``Peer.step`` (send
when the period is due, then take datagrams until the next deadline or
``poll`` seconds); fold what the robots said into the knowledge; publish a
fresh state for the status page every ``refresh`` seconds or at once after a
change. Other threads only talk to it through ``submit`` (a line of input in,
a ``Future`` of the reply out) and ``subscribe`` (state JSON out), so no lock
guards the team state. Every time is the console's clock.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import asdict, dataclass
from typing import Any

from hivemind.console.dialogue import Reply, answer, status_lines
from hivemind.console.lexicon import Command, format_alist, parse
from hivemind.console.memory import Memory, RunInfo, TeamState
from hivemind.console.team import ConsoleCore, ConsoleTeamView, Heard, Knowledge
from hivemind.drivers.clock import Clock, ClockStopped, open_clock
from hivemind.drivers.net import Transport, open_transport
from hivemind.peer.awareness import Died, HearsMe, Joined, MembershipEvent, Rejoined
from hivemind.peer.catalog import landmark_slots, peer_comm_77, split_landmark_pair
from hivemind.peer.core import PeerConfig
from hivemind.peer.host import Peer
from hivemind.peer.incarnation import next_incarnation
from hivemind.places import EMPTY_MAP, TopoMap
from hivemind.roles import ROLE_NAMES

log = logging.getLogger(__name__)

TRANSCRIPT_KEPT = 60
EVENT_NAMES = {Joined: "joined", Died: "died", Rejoined: "rejoined", HearsMe: "hears_me"}


@dataclass(frozen=True)
class ConsoleOptions:
    net: str
    db: str
    map: TopoMap = EMPTY_MAP
    clock: str = "wall"
    name: str = "Cerebus"
    period: float = 1.0
    timeout: float = 10.0
    max_team: int = 10
    landmarks: int | None = None  # default: the map's (landmark_slots)
    team_key: bytes | None = None
    refresh: float = 0.25
    poll: float = 0.05

    @property
    def landmark_count(self) -> int:
        if self.landmarks is not None:
            return self.landmarks
        return landmark_slots(len(self.map.landmarks) or None)


def summary(command: Command | None, k: Knowledge, names: dict[int, str]) -> str:
    """One line on a remembered state: ``find green; 2 corridors searched; object near ...``."""
    parts = ["no command" if command is None else command.text]
    pairs = k.searched_pairs()
    if pairs:
        parts.append(f"{len(pairs)} corridor{'s' if len(pairs) != 1 else ''} searched")
    for role, code in enumerate(k.locations):
        if code is not None:
            a, b = split_landmark_pair(code)
            parts.append(f"{ROLE_NAMES[role]} near {names.get(a, f'L{a}')}-{names.get(b, f'L{b}')}")
    return "; ".join(parts)


class Console:
    def __init__(self, options: ConsoleOptions, clock: Clock | None = None) -> None:
        self.options = options
        self.map = options.map
        self.names = dict(enumerate(self.map.names))
        self.definition = peer_comm_77(0, options.landmark_count)
        self.clock: Clock = clock if clock is not None else open_clock(options.clock, robot_id=0)
        self.memory: Memory | None = None
        self.transport: Transport | None = None
        self.view = ConsoleTeamView(self.map, options.landmark_count, options.period,
                             settle=2 * options.period + 0.2)
        self.incarnation = next_incarnation(0)
        self.core = ConsoleCore(
            self.definition.schema,
            PeerConfig(robot_id=0, max_team=options.max_team, period=options.period,
                       timeout=options.timeout, team_key=options.team_key),
            incarnation=self.incarnation, now=self.clock.now(), on_heard=self._heard)
        self.peer: Peer | None = None
        self.reloaded: str | None = None
        self.transcript: deque[dict[str, Any]] = deque(maxlen=TRANSCRIPT_KEPT)
        self._inbox: queue.Queue[tuple[str, str, Future[Reply]]] = queue.Queue()
        self._listeners: list[Callable[[str], None]] = []
        self._inputs: list[Callable[[], None]] = []
        self._latest = "{}"
        self._latest_lock = threading.Lock()
        self._dirty = True
        self._next_publish = -math.inf
        self.stopped = threading.Event()

    # ------------------------------------------------------------ devices

    def open(self) -> None:
        """Open the memory and the network, reload the last team state, start a run."""
        try:
            self.memory = Memory(self.options.db)
            self._reload(self.memory.last_state())
            self.transport = open_transport(self.options.net)
        except BaseException:
            self.close()
            raise
        self.peer = Peer(self.core, self.transport, self.clock, on_event=self._event)
        o = self.options
        self.memory.start_run(
            self.clock.now(),
            RunInfo(o.name, o.net, self.map.name, [lm.name for lm in self.map.landmarks],
                    o.period, o.timeout, self.definition.schema.schema_id, self.incarnation),
            self.reloaded)
        self._set_values()
        self._publish(self.clock.now())

    def _reload(self, saved: TeamState | None) -> None:
        if saved is None:
            return
        n = self.options.landmark_count
        if saved.landmarks == n:
            knowledge = Knowledge.from_json(n, saved.knowledge)
        else:
            log.warning("memory: knowledge of %d landmarks ignored (this map has %d)",
                        saved.landmarks, n)
            knowledge = Knowledge(n)
        self.view.restore(saved.command, knowledge, self.clock.now())
        self.reloaded = summary(saved.command, knowledge, self.names)

    def close(self) -> None:
        if self.memory is not None:
            if self.memory.run:
                self.memory.end_run(self.clock.now())
            self.memory.close()
            self.memory = None
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        close_clock = getattr(self.clock, "close", None)
        if close_clock is not None:
            close_clock()

    # ------------------------------------------------------------ other threads

    def submit(self, text: str, source: str) -> Future[Reply]:
        """Queue a line of input for the team thread; the future gets the reply."""
        fut: Future[Reply] = Future()
        self._inbox.put((text, source, fut))
        return fut

    def add_input(self, take: Callable[[], None]) -> None:
        """Call ``take()`` (from the team thread) at the start of every turn, before queued
        lines are answered: a source of scripted input that ``submit``s what it holds."""
        self._inputs.append(take)

    def subscribe(self, listener: Callable[[str], None]) -> None:
        """Call ``listener(state_json)`` (from the team thread) at every publication."""
        self._listeners.append(listener)

    def latest(self) -> str:
        with self._latest_lock:
            return self._latest

    def map_json(self) -> str:
        return json.dumps({"type": "map", **self.map.as_json()})

    # ------------------------------------------------------------ the team thread

    def run(self, stop: threading.Event, until: float | None = None) -> str:
        """Serve the team until ``stop`` is set, clock time ``until``, or the clock stops."""
        reason = "stopped"
        try:
            while not stop.is_set():
                if until is not None and self.clock.now() >= until:
                    reason = "duration"
                    break
                self.step(until)
        except ClockStopped:
            reason = "clock stopped"
        finally:
            self._answer_waiting(self.clock.now(), closing=True)
            self.stopped.set()
        return reason

    def step(self, until: float | None = None) -> None:
        """One turn of the team thread's loop."""
        assert self.peer is not None and self.memory is not None, "open() first"
        now = self.clock.now()
        for take in self._inputs:
            take()
        self._answer_waiting(now)
        self._set_values()
        wait = self.options.poll if until is None else max(0.0, min(self.options.poll, until - now))
        self.peer.step(wait)
        now = self.clock.now()
        if self.view.learn(self.core, now):
            self.memory.save_state(now, self.view.command, self.view.knowledge)
            self._dirty = True
        if self._dirty or now >= self._next_publish:
            self._publish(now)
        self.memory.maybe_commit(now)

    def _answer_waiting(self, now: float, closing: bool = False) -> None:
        while True:
            try:
                text, source, fut = self._inbox.get_nowait()
            except queue.Empty:
                return
            if closing:
                fut.set_result(Reply(("The console is shutting down.",)))
                continue
            try:
                fut.set_result(self.handle(text, source, now))
            except Exception as exc:  # noqa: BLE001 - a bad line must not kill the console
                log.exception("command %r failed", text)
                fut.set_exception(exc)

    def handle(self, text: str, source: str, now: float) -> Reply:
        """Answer one line of input (team thread only)."""
        parsed = parse(text)
        status: tuple[str, ...] = ()
        if isinstance(parsed, Command) and parsed.verb == "status":
            status = status_lines(self._state(now), self.options.name, self.names)
        reply = answer(parsed, name=self.options.name, current=self.view.command,
                       robots_alive=len(self.core.alive()), status=status)
        if parsed is None:
            return reply
        assert self.memory is not None
        if reply.command is not None:
            if self.view.set_command(reply.command, now):
                log.info("bindings now %s", format_alist(reply.command.bindings))
            self._set_values()
            self.memory.save_state(now, self.view.command, self.view.knowledge)
        self.memory.command(now, source, text.strip(), reply.lines,
                            accepted=isinstance(parsed, Command), sent=reply.command)
        self.transcript.append({"t": round(now - self.memory.t0, 2), "source": source,
                                "text": text.strip(), "lines": list(reply.lines)})
        self._dirty = True
        return reply

    def _set_values(self) -> None:
        self.core.set_values(self.view.console_values(self.core))

    def _heard(self, h: Heard) -> None:
        self.view.heard(h)
        if self.memory is not None:
            self.memory.datagram(h)

    def _event(self, e: MembershipEvent) -> None:
        detail = asdict(e)
        robot = detail.pop("robot")
        if self.memory is not None:
            self.memory.event(e.t, EVENT_NAMES[type(e)], robot, detail)
        self._dirty = True

    # ------------------------------------------------------------ publication

    def _state(self, now: float) -> dict[str, Any]:
        state = self.view.state(self.core, now)
        m = self.memory
        state.update({
            "name": self.options.name, "period": self.options.period,
            "timeout": self.options.timeout, "net": self.options.net,
            "t": round(now - (m.t0 if m else 0.0), 2),
            "run": m.run if m else None, "db": self.options.db,
            "stored": m.datagrams if m else 0, "reloaded": self.reloaded,
            "alive": sorted(self.core.alive()),
            "transcript": list(self.transcript),
        })
        return state

    def _publish(self, now: float) -> None:
        text = json.dumps(self._state(now))
        with self._latest_lock:
            self._latest = text
        self._dirty = False
        self._next_publish = now + self.options.refresh
        for listener in self._listeners:
            try:
                listener(text)
            except Exception:  # noqa: BLE001 - a listener's failure is its own
                log.exception("state listener failed")
