"""Failure awareness (section 2.2.3): who is alive, who hears me, and who is new.

Rules, applied to every datagram that passed framing checks:

1. Freshness. Each teammate has a current incarnation and the last sequence
   number accepted from it. A datagram of the current incarnation is *newer*
   iff its sequence is greater; duplicates and older ones are ``stale``.
   Incarnations are ordered (a robot's next boot has a larger one,
   ``hivemind.peer.incarnation``), and no single datagram can change whose
   values a slot holds while the current incarnation is *live* (heard within
   ``2 x period``): an older incarnation is then ``old_incarnation`` (a replay),
   and a newer one is a *challenger*, held aside, not believed, until it keeps
   talking (a second datagram, a larger sequence number, within ``2 x period``
   of the first); then it takes over (``Rejoined``, rebooted). When the current
   incarnation is not live -- a robot that crashed and rebooted, or an
   impersonator that stopped -- whichever incarnation speaks next takes over at
   once, so a rebooted robot is back at its first datagram and a displaced one
   within two periods of its impersonator's last.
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
class Challenger:
    """Another incarnation heard for a live teammate: not believed until it keeps talking."""

    incarnation: int
    sequence: int
    last_heard: float


@dataclass
class Teammate:
    incarnation: int
    sequence: int
    last_heard: float
    alive: bool = True
    tfa_report: Mapping[int, int] = field(default_factory=dict)
    tfa_received: float = 0.0
    hears_me: bool = False
    challenger: Challenger | None = None


class Awareness:
    def __init__(self, self_id: int, timeout: float, tfa_threshold: float,
                 period: float = 1.0) -> None:
        self.self_id = self_id
        self.timeout = timeout
        self.tfa_threshold = tfa_threshold
        self.live_for = 2 * period  # how long a teammate's incarnation holds its slots
        self.mates: dict[int, Teammate] = {}
        self.events: list[MembershipEvent] = []
        # No living teammate can time out before this (a lower bound: hearing a teammate
        # only ever moves its own deadline later), so most ticks skip the scan of the team.
        self._earliest = math.inf

    def classify(self, sender: int, incarnation: int, sequence: int, now: float) -> Drop | None:
        """Why this (incarnation, sequence) cannot be taken, or None."""
        m = self.mates.get(sender)
        if m is None:
            return None
        if incarnation == m.incarnation:
            return None if sequence > m.sequence else Drop.STALE
        ch = self._challenger(m, now)
        if ch is not None and incarnation == ch.incarnation:
            return None if sequence > ch.sequence else Drop.STALE
        if incarnation < m.incarnation and self._live(m, now):
            return Drop.OLD_INCARNATION
        return None

    def accept(
        self, sender: int, incarnation: int, sequence: int, tfa: Mapping[int, int], now: float
    ) -> bool:
        """Take a datagram ``classify`` let through. True if its values are now the sender's
        (store them); False if it is a challenger's, held aside."""
        m = self.mates.get(sender)
        if m is None:
            m = Teammate(incarnation, sequence, now)
            self.mates[sender] = m
            self.events.append(Joined(sender, incarnation, now))
        elif incarnation == m.incarnation:
            if not m.alive:
                self.events.append(Rejoined(sender, incarnation, now, False))
            m.sequence, m.last_heard, m.alive = sequence, now, True
        elif self._live(m, now) and not self._kept_talking(m, incarnation, sequence, now):
            return False
        else:  # a reboot (or the displaced robot) takes over
            m.incarnation, m.sequence, m.last_heard, m.alive = incarnation, sequence, now, True
            m.challenger = None
            self.events.append(Rejoined(sender, incarnation, now, True))
        self._earliest = min(self._earliest, now + self.timeout)
        m.tfa_report = tfa
        m.tfa_received = now
        age = tfa.get(self.self_id)
        self._set_hears(sender, m, age is not None and age * TFA_TICK < self.tfa_threshold, now)
        return True

    def _live(self, m: Teammate, now: float) -> bool:
        return m.alive and now - m.last_heard < self.live_for

    def _challenger(self, m: Teammate, now: float) -> Challenger | None:
        """The teammate's challenger, unless it fell silent for ``live_for``."""
        if m.challenger is not None and now - m.challenger.last_heard >= self.live_for:
            m.challenger = None
        return m.challenger

    def _kept_talking(self, m: Teammate, incarnation: int, sequence: int, now: float) -> bool:
        """Note a newer incarnation's datagram; True once it has spoken twice running."""
        ch = self._challenger(m, now)
        if ch is None or ch.incarnation != incarnation:
            m.challenger = Challenger(incarnation, sequence, now)
            return False
        ch.sequence, ch.last_heard = sequence, now
        return True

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
