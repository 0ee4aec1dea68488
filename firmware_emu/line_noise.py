"""Line noise: a seeded model of a bad serial cable.

Each byte, independently with probability ``rate``, is hit by one of the
enabled kinds of damage: *drop* (the byte is lost), *flip* (one random bit is
inverted) or *insert* (a random byte appears before it). The gaps between hits
are drawn from the geometric distribution, so a clean stretch costs nothing.
The other firmware faults (reset, hang) are methods of ``BaseController``.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

KINDS = ("drop", "flip", "insert")


@dataclass
class NoiseStats:
    dropped: int = 0
    flipped: int = 0
    inserted: int = 0


@dataclass
class LineNoise:
    rate: float
    seed: int = 0
    kinds: tuple[str, ...] = KINDS
    stats: NoiseStats = field(default_factory=NoiseStats)

    def __post_init__(self) -> None:
        if not 0.0 <= self.rate < 1.0:
            raise ValueError(f"noise rate {self.rate} must be in [0, 1)")
        unknown = set(self.kinds) - set(KINDS)
        if unknown or not self.kinds:
            raise ValueError(f"noise kinds {self.kinds!r}: choose from {KINDS}")
        self._rng = random.Random(self.seed)
        self._skip = self._gap()

    def _gap(self) -> int:
        """Clean bytes before the next hit."""
        if self.rate <= 0.0:
            return 1 << 62
        u = 1.0 - self._rng.random()  # (0, 1]
        return int(math.log(u) / math.log1p(-self.rate))

    def apply(self, data: bytes) -> bytes:
        if self._skip >= len(data):
            self._skip -= len(data)
            return data
        out = bytearray()
        i = 0
        while self._skip < len(data) - i:
            j = i + self._skip
            out += data[i:j]
            kind = self._rng.choice(self.kinds)
            if kind == "drop":
                self.stats.dropped += 1
            elif kind == "flip":
                out.append(data[j] ^ (1 << self._rng.randrange(8)))
                self.stats.flipped += 1
            else:
                out.append(self._rng.randrange(256))
                out.append(data[j])
                self.stats.inserted += 1
            i = j + 1
            self._skip = self._gap()
        self._skip -= len(data) - i
        out += data[i:]
        return bytes(out)
