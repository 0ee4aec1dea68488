"""Output pacing: when each outgoing frame has fully left a 115200 8N1 UART.

A pty has no baud rate, so the emulator keeps the wire's timing itself. Rules:

* A byte takes 10 bit times (start, 8 data, stop): 86.8 µs at 115200 baud.
* Frames are released whole, at the moment their last byte would have
  arrived, so each frame goes out in one ``write()`` (spec section 1: Player's
  reader gives up on a frame that stalls mid-way).
* A frame that was ready while the line was still busy follows back to back
  (one *burst*: the two odometry frames of a period, say).
* Otherwise a new burst starts no sooner than ``gap`` (10 ms) after the last
  one ended: Player waits for 10 ms of silence after each command it sends,
  and would wait for ever on a stream whose gaps are always shorter (spec 5).
  Everything queued when a burst starts goes out in it, so the queue cannot
  grow without bound however busy the reports are.
"""

from __future__ import annotations

import math
from collections import deque


class Transmitter:
    def __init__(self, baud: int = 115200, gap: float = 0.010) -> None:
        self.byte_time = 10.0 / baud
        self.gap = gap
        self._queue: deque[tuple[float, bytes]] = deque()
        self._line_free_at = -math.inf  # when the last released frame's last byte left

    def send(self, frame: bytes, ready: float) -> None:
        """Queue a whole encoded frame, ready to start at time ``ready``."""
        self._queue.append((ready, frame))

    def clear(self) -> None:
        self._queue.clear()

    @property
    def queued(self) -> int:
        return len(self._queue)

    def frame_time(self, size: int) -> float:
        return size * self.byte_time

    def _finish(self, ready: float, size: int) -> float:
        if ready <= self._line_free_at:  # ready while the line was busy: same burst
            start = self._line_free_at
        else:
            start = max(ready, self._line_free_at + self.gap)
        return start + size * self.byte_time

    def next_release(self) -> float | None:
        """When the head of the queue will have left the wire (None: empty)."""
        if not self._queue:
            return None
        ready, frame = self._queue[0]
        return self._finish(ready, len(frame))

    def pop_due(self, now: float) -> list[bytes]:
        """Frames whose last byte has left by ``now``, in order."""
        out: list[bytes] = []
        while self._queue:
            ready, frame = self._queue[0]
            finish = self._finish(ready, len(frame))
            if finish > now:
                break
            self._queue.popleft()
            self._line_free_at = finish
            out.append(frame)
        return out
