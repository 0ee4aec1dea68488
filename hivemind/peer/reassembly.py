"""Reassembly of fragmented bodies.

Fragments of one body share (sender, incarnation, sequence) and a count. A
receiver keeps at most one incomplete set per sender: a fragment of a newer
set abandons the older one (its sender has moved on, and only the latest values
matter), and a set that is not complete within ``timeout`` of its first
fragment is abandoned too. Abandoned sets are counted as ``incomplete``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from hivemind.peer.errors import Drop, Malformed
from hivemind.peer.wire import Header


@dataclass
class _Pending:
    incarnation: int
    sequence: int
    parts: list[bytes | None]
    have: int
    started: float


class Reassembler:
    def __init__(self, timeout: float, on_abandon: Callable[[], None]) -> None:
        self.timeout = timeout
        self._on_abandon = on_abandon
        self._pending: dict[int, _Pending] = {}

    def __len__(self) -> int:
        return len(self._pending)

    def add(self, h: Header, payload: bytes, now: float) -> bytes | None:
        """Store one fragment; the whole body once the set is complete, else None."""
        p = self._pending.get(h.sender)
        if p is not None and (p.incarnation, p.sequence) == (h.incarnation, h.sequence):
            if len(p.parts) != h.frag_count:
                self._abandon(h.sender)
                raise Malformed(Drop.BAD_FRAGMENT, "fragment counts disagree within a set")
            if p.parts[h.frag_index] is not None:
                raise Malformed(Drop.DUPLICATE_FRAGMENT)
        else:
            if p is not None:
                if p.incarnation == h.incarnation and h.sequence < p.sequence:
                    raise Malformed(Drop.STALE, "fragment of a set older than one in progress")
                self._abandon(h.sender)
            p = _Pending(h.incarnation, h.sequence, [None] * h.frag_count, 0, now)
            self._pending[h.sender] = p
        p.parts[h.frag_index] = payload
        p.have += 1
        if p.have < len(p.parts):
            return None
        del self._pending[h.sender]
        return b"".join(part for part in p.parts if part is not None)

    def forget(self, sender: int) -> None:
        """Drop a sender's set silently (it was accepted by other means or died)."""
        self._pending.pop(sender, None)

    def expire(self, now: float) -> None:
        for sender in [s for s, p in self._pending.items() if now - p.started >= self.timeout]:
            self._abandon(sender)

    def next_expiry(self) -> float | None:
        if not self._pending:
            return None
        return min(p.started for p in self._pending.values()) + self.timeout

    def _abandon(self, sender: int) -> None:
        del self._pending[sender]
        self._on_abandon()
