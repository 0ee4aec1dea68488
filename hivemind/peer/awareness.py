"""Failure awareness (section 2.2.3): who is alive, who hears me, and who is new.

Rules, applied to every datagram that passed framing checks:

1. Freshness (docs/protocol.md section 7). Each teammate has a current *line*: the
   incarnation whose values its slots hold and the last sequence number taken from it. A
   datagram *extends* a line when it is of its incarnation and ahead of it by at least 1
   and at most 1 + the whole periods since the line was last heard: a sender uses one number
   a period, so no datagram can push a line further ahead than time allows (the sequence
   window). A datagram that extends the current line is taken. Any other one is held aside
   as the *candidate* -- one datagram proves nothing -- and its line becomes current when a
   second datagram extends it within two periods (it keeps talking); the line it displaces
   is kept as the *rival* while it keeps talking, and takes its place back at its next
   datagram. So a forged datagram with a huge sequence number is only a candidate, and the
   real sender, which keeps talking, is back within two of its datagrams once a forger stops.
   Lives only move forward: an older incarnation than a current one heard twice running is
   ``old_incarnation``, and so is a displaced incarnation's datagram with a number it had
   already used (a replay of an old life); the same bytes as a datagram taken before are
   ``stale`` (a replay, whatever its numbers). A newer incarnation while the current line
   is silent (two periods) is a reboot: taken at once.
2. RFA. Accepting a datagram sets the sender's last-heard time. A teammate not
   heard for ``timeout`` seconds is dead: ``Died``, and the core invalidates its
   slots. The next accepted datagram brings it back (``Rejoined``); the first
   datagram ever accepted from it is ``Joined``.
3. TFA. Every datagram lists, for each teammate its sender currently hears,
   how long ago it last did (in 0.1 s). Teammate j *hears me* while j is alive
   and j's latest list gives me an age below ``tfa_threshold``. Changes are
   reported as ``HearsMe`` events.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

from hivemind.peer.errors import Drop
from hivemind.peer.wire import TFA_TICK, tfa_age


@dataclass(frozen=True)
class Joined:
    robot: int
    incarnation: int
    t: float


@dataclass(frozen=True)
class Died:
    robot: int
    last_heard: float
    t: float


@dataclass(frozen=True)
class Rejoined:
    robot: int
    incarnation: int
    t: float
    rebooted: bool  # a new incarnation (the robot restarted), not a return from silence


@dataclass(frozen=True)
class HearsMe:
    robot: int
    hears: bool
    t: float


MembershipEvent = Joined | Died | Rejoined | HearsMe


@dataclass
class Line:
    """A run of one sender's datagrams: an incarnation and the last sequence number it used,
    heard at ``heard``. A datagram *extends* a line when it is of the line's incarnation and
    its sequence is ahead by at least 1 and at most one more than the whole periods since the
    line was last heard (a sender uses one number a period), so no datagram can move a line
    further ahead than time allows."""

    incarnation: int
    sequence: int
    heard: float

    def extended_by(self, incarnation: int, sequence: int, now: float, period: float) -> bool:
        ahead = sequence - self.sequence
        return incarnation == self.incarnation and 0 < ahead <= 1 + int(
            (now - self.heard) // period)


@dataclass
class Teammate:
    incarnation: int  # the current line: whose values the slots hold
    sequence: int
    last_heard: float
    alive: bool = True
    tfa_report: Mapping[int, int] = field(default_factory=dict)
    tfa_received: float = 0.0
    hears_me: bool = False
    confirmed: bool = False  # the current line was heard twice running
    rival: Line | None = None  # the line it displaced, while that one keeps talking
    candidate: Line | None = None  # one datagram off the current line, held aside
    retired: dict[int, int] = field(default_factory=dict)  # displaced lives: highest sequence

    def current(self) -> Line:
        return Line(self.incarnation, self.sequence, self.last_heard)


class SeenBytes:
    """Hashes of the last ``SEEN`` datagrams taken from one sender: a sender never sends the
    same bytes twice (each period has a new number), so the same bytes again are a replay."""

    def __init__(self) -> None:
        self._order: deque[int] = deque()
        self._set: set[int] = set()

    def __contains__(self, digest: int) -> bool:
        return digest in self._set

    def add(self, digest: int) -> None:
        if len(self._order) == SEEN:
            self._set.discard(self._order.popleft())
        self._order.append(digest)
        self._set.add(digest)


SEEN = 32  # datagrams per sender whose bytes are remembered (recent exact replays)
RETIRED = 4  # displaced incarnations remembered per sender


class Awareness:
    def __init__(self, self_id: int, timeout: float, tfa_threshold: float,
                 period: float = 1.0) -> None:
        self.self_id = self_id
        self.timeout = timeout
        self.tfa_threshold = tfa_threshold
        self.period = period
        self.live_for = 2 * period  # how long a line counts as talking after its last datagram
        self.mates: dict[int, Teammate] = {}
        self._seen: dict[int, SeenBytes] = {}
        self.events: list[MembershipEvent] = []
        # No living teammate can time out before this (a lower bound: hearing a teammate
        # only ever moves its own deadline later), so most ticks skip the scan of the team.
        self._earliest = math.inf

    def classify(self, sender: int, incarnation: int, sequence: int, now: float,
                 digest: int | None = None) -> Drop | None:
        """Why this datagram cannot be taken, or None. ``digest``, a hash of its bytes, is
        looked up among those ``remember``ed: the same bytes again are a replay."""
        m = self.mates.get(sender)
        if m is not None and not (incarnation == m.incarnation and m.sequence < sequence
                                  <= m.sequence + 1 + int((now - m.last_heard) // self.period)):
            why = self._off_line(m, incarnation, sequence, now)  # not simply next in line
            if why is not None:
                return why
        seen = self._seen.get(sender)
        if digest is not None and seen is not None and digest in seen:
            return Drop.STALE  # these very bytes were taken before: a replay
        return None

    def remember(self, sender: int, digest: int) -> None:
        """Note the hash of a datagram taken (decoded, or a fragment held)."""
        seen = self._seen.get(sender)
        if seen is None:
            seen = self._seen[sender] = SeenBytes()
        seen.add(digest)

    def _off_line(self, m: Teammate, incarnation: int, sequence: int,
                  now: float) -> Drop | None:
        rival = self._talking(m.rival, now)
        if rival is not None and rival.extended_by(incarnation, sequence, now, self.period):
            return None  # the displaced line kept talking: it takes its place back
        if incarnation != m.incarnation:
            high = m.retired.get(incarnation)
            if high is not None and sequence <= high:
                return Drop.OLD_INCARNATION  # a displaced life's numbers again: a replay
            if high is None and incarnation < m.incarnation and m.confirmed:
                return Drop.OLD_INCARNATION  # lives only move forward
        return None  # a candidate (once its bytes are known to be new)

    def accept(
        self, sender: int, incarnation: int, sequence: int, tfa: Mapping[int, int], now: float
    ) -> bool:
        """Take a datagram ``classify`` let through. True if its values are now the sender's
        (store them); False if it is held aside, off the current line."""
        m = self.mates.get(sender)
        if m is None:
            m = Teammate(incarnation, sequence, now)
            self.mates[sender] = m
            self.events.append(Joined(sender, incarnation, now))
        elif m.current().extended_by(incarnation, sequence, now, self.period):
            if not m.alive:
                self.events.append(Rejoined(sender, incarnation, now, False))
            m.sequence, m.last_heard, m.alive, m.confirmed = sequence, now, True, True
        elif not self._took_over(sender, m, incarnation, sequence, now):
            m.candidate = Line(incarnation, sequence, now)
            return False
        self._earliest = min(self._earliest, now + self.timeout)
        m.tfa_report = tfa
        m.tfa_received = now
        age = tfa.get(self.self_id)
        self._set_hears(sender, m, age is not None and age * TFA_TICK < self.tfa_threshold, now)
        return True

    def _live(self, m: Teammate, now: float) -> bool:
        return m.alive and now - m.last_heard < self.live_for

    def _talking(self, line: Line | None, now: float) -> Line | None:
        return line if line is not None and now - line.heard < self.live_for else None

    def _took_over(self, sender: int, m: Teammate, incarnation: int, sequence: int,
                   now: float) -> bool:
        """Does this datagram make another line current? Yes when it extends the rival or
        the candidate (that line keeps talking), or when it is a newer life and the current
        line is silent (a reboot)."""
        for line in (self._talking(m.rival, now), self._talking(m.candidate, now)):
            if line is not None and line.extended_by(incarnation, sequence, now, self.period):
                self._switch(sender, m, incarnation, sequence, now, confirmed=True)
                return True
        if incarnation > m.incarnation and incarnation not in m.retired \
                and not self._live(m, now):
            self._switch(sender, m, incarnation, sequence, now, confirmed=False)
            return True
        return False

    def _switch(self, sender: int, m: Teammate, incarnation: int, sequence: int, now: float,
                *, confirmed: bool) -> None:
        """The line of (incarnation, sequence) becomes current; the one it displaces is the
        rival while it is talking, and its incarnation, if another, is retired."""
        old = m.current()
        was_live = self._live(m, now)
        if old.incarnation != incarnation:
            high = max(old.sequence, m.retired.pop(old.incarnation, old.sequence))
            m.retired[old.incarnation] = high
            while len(m.retired) > RETIRED:
                del m.retired[min(m.retired)]
        m.rival = old if was_live else None
        m.candidate = None
        if incarnation != old.incarnation or not m.alive:
            self.events.append(Rejoined(sender, incarnation, now, incarnation != old.incarnation))
        m.incarnation, m.sequence, m.last_heard = incarnation, sequence, now
        m.alive, m.confirmed = True, confirmed

    def expire(self, now: float) -> list[int]:
        """Mark teammates silent for ``timeout`` dead; returns their ids."""
        if now < self._earliest:
            return []
        dead = []
        earliest = math.inf
        for robot, m in self.mates.items():
            if not m.alive:
                continue
            due = m.last_heard + self.timeout
            if now >= due:
                m.alive = False
                self._set_hears(robot, m, False, now)
                self.events.append(Died(robot, m.last_heard, now))
                dead.append(robot)
            else:
                earliest = min(earliest, due)
        self._earliest = earliest
        return dead

    def next_deadline(self) -> float | None:
        """When ``expire`` must next run (maybe early, never late); None with nobody alive."""
        return None if self._earliest == math.inf else self._earliest

    def tfa_block(self, now: float) -> list[tuple[int, int]]:
        return [
            (robot, tfa_age(now - m.last_heard))
            for robot, m in sorted(self.mates.items())
            if m.alive
        ]

    def transmit_lag(self, robot: int, now: float) -> float | None:
        """Estimated seconds since ``robot`` last heard me (None: it does not, or is dead)."""
        m = self.mates.get(robot)
        if m is None or not m.alive:
            return None
        age = m.tfa_report.get(self.self_id)
        if age is None:
            return None
        return age * TFA_TICK + (now - m.tfa_received)

    def _set_hears(self, robot: int, m: Teammate, hears: bool, now: float) -> None:
        if hears != m.hears_me:
            m.hears_me = hears
            self.events.append(HearsMe(robot, hears, now))
