"""rFLEX frame codec: bytes <-> ``Frame``, with no I/O.

Theory of operation
===================

A frame on the wire is (spec section 2)::

    1B 02 | PORT ID OPCODE LEN | DATA (LEN bytes) | CHK | 1B 03

where CHK is the XOR of PORT, ID, OPCODE, LEN and DATA.

Receiving
---------
The clients do not agree on escaping (spec 2.1): no client escapes what it
sends, so 0x1B bytes appear raw inside DATA and CHK; the real base seems to
stuff 0x1B as ``1B 00``. ``FrameParser`` therefore never depends on escapes:

1. Find ``1B 02``. Bytes skipped to get there are garbage: one *resync* is
   counted per run of skipped bytes.
2. Read LEN from the header and take exactly LEN + 9 bytes ("raw" reading).
   If they end in ``1B 03`` and the XOR matches, that is the frame.
3. Otherwise, if escapes were possible, read again from the STX decoding
   ``1B 00`` as one 0x1B (and, when ``allow_1b01`` is set, dropping ``1B 01``
   as the ROS reader does) up to ``1B 03`` ("stuffed" reading).
4. If both readings are complete and both fail, the candidate is a bad frame
   (``bad-checksum`` when the raw reading had its ``1B 03`` in place and only
   the XOR failed, ``framing`` otherwise). Drop the STX and go back to 1, so a
   good frame hidden inside the rejected bytes is still found.
5. If a reading is still incomplete (the raw one may be, yet a stuffed frame
   with an escape in its header already complete: it is tried at once), wait
   for more bytes — unless a complete, valid frame (either form) already
   starts at a later ``1B 02`` in the buffer: then the candidate was a
   truncated frame (counted ``truncated``) and is dropped. A truncated frame
   followed by silence is dropped by ``expire()``, which the owner calls after
   an inter-byte timeout.

So a valid frame that follows any garbage is always recovered, and the parser
never raises on input.

One ambiguity is inherent in accepting both forms: a stuffed frame whose ID
byte is 0x1B (``1B 00`` in the header) shifts the opcode into the LEN
position, and if the opcode equals LEN + 1 the bytes also make a valid raw
frame; the raw reading wins, as the spec orders. No client stuffs, and the
emulator never sends ID 0x1B, so real traffic cannot meet this.

Sending
-------
``encode_frame`` has three modes (``OutputMode``):

* ``RAW``: bytes as they are (Player/CARMEN's byte-counting reader likes it).
* ``STUFF``: every 0x1B after the STX becomes ``1B 00`` (as the real base seems
  to do; ROS and RHD's escape-scanning reader likes it).
* ``AVOID`` (default): no 0x1B after the STX at all, so every client parses it.
  The caller chooses values without 0x1B (``messages`` nudges them, using
  ``nudge_value`` below); the encoder then picks the ID byte so that neither ID
  nor CHK is 0x1B. Data it cannot clean raises ``LocalProtocolError``.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import reduce
from operator import xor

from firmware_emu.errors import LocalProtocolError

ESC = 0x1B
STX = 0x02
ETX = 0x03
NUL = 0x00
START = bytes((ESC, STX))
END = bytes((ESC, ETX))
OVERHEAD = 9  # delimiters (4) + header (4) + checksum (1)
MAX_DATA = 255


class OutputMode(enum.Enum):
    AVOID = "avoid"
    STUFF = "stuff"
    RAW = "raw"


@dataclass(frozen=True)
class Frame:
    """One rFLEX frame, delimiters and escaping removed."""

    port: int
    seq: int
    opcode: int
    data: bytes = b""

    def checksum(self) -> int:
        return checksum(self.header() + self.data)

    def header(self) -> bytes:
        return bytes((self.port, self.seq, self.opcode, len(self.data)))


def checksum(body: Iterable[int]) -> int:
    """XOR of the header and data bytes (the clients call it "CRC")."""
    return reduce(xor, body, 0)


def stuff(body: bytes) -> bytes:
    return body.replace(b"\x1b", b"\x1b\x00")


def encode_frame(frame: Frame, mode: OutputMode = OutputMode.RAW) -> bytes:
    """Frame -> wire bytes. In ``AVOID`` mode the ``seq`` given is a starting
    point: the next ID that keeps ID and CHK clear of 0x1B is used (see
    ``choose_seq``)."""
    if not (0 <= frame.port <= 255 and 0 <= frame.opcode <= 255):
        raise LocalProtocolError(f"port/opcode out of range: {frame}")
    if len(frame.data) > MAX_DATA:
        raise LocalProtocolError(f"{len(frame.data)} data bytes: at most {MAX_DATA} fit")
    if mode is OutputMode.AVOID:
        frame = Frame(frame.port, choose_seq(frame), frame.opcode, frame.data)
        body = frame.header() + frame.data + bytes((frame.checksum(),))
        if ESC in body:
            raise LocalProtocolError(
                f"frame {frame} cannot avoid 0x1B (port, opcode, LEN or data hold it); "
                "nudge the values or send it stuffed"
            )
        return START + body + END
    body = frame.header() + frame.data + bytes((frame.checksum(),))
    if mode is OutputMode.STUFF:
        body = stuff(body)
    return START + body + END


def next_seq(seq: int) -> int:
    """The ID after ``seq``, skipping 0x1B (stuffed in the header it could make
    a frame readable two ways; see the module docstring)."""
    seq = (seq + 1) & 0xFF
    return seq + 1 if seq == ESC else seq


def choose_seq(frame: Frame) -> int:
    """The first ID byte from ``frame.seq`` on (wrapping) that is not 0x1B and
    does not make the checksum 0x1B."""
    rest = checksum(frame.header()[:1] + frame.header()[2:] + frame.data)
    seq = frame.seq & 0xFF
    while seq == ESC or seq ^ rest == ESC:
        seq = (seq + 1) & 0xFF
    return seq


def has_esc(value: int, size: int) -> bool:
    """Whether the big-endian ``size``-byte two's-complement form of ``value``
    holds a 0x1B byte."""
    return ESC in (value & ((1 << (8 * size)) - 1)).to_bytes(size, "big")


def _down_up(value: int, size: int) -> tuple[int, int]:
    """Largest value <= and smallest >= ``value`` (as unsigned ``size`` bytes)
    with no 0x1B byte. Found by fixing the most significant 0x1B byte: 0x1A
    and all 0xFF below it going down, 0x1C and all 0x00 below it going up."""
    raw = bytearray(value.to_bytes(size, "big"))
    top = raw.index(ESC)
    down = bytes(raw[:top]) + b"\x1a" + b"\xff" * (size - top - 1)
    up = bytes(raw[:top]) + b"\x1c" + b"\x00" * (size - top - 1)
    return int.from_bytes(down, "big"), int.from_bytes(up, "big")


def nudge_value(value: int, size: int, *, signed: bool, limit: int | None,
                forward_only: bool = False) -> int | None:
    """The value nearest ``value`` whose ``size``-byte form has no 0x1B.

    ``limit`` bounds how far it may move (None: any distance); ``forward_only``
    only moves up (timestamps must not run backwards). Returns None when no
    such value lies within the limit."""
    bits = 8 * size
    mask = (1 << bits) - 1
    unsigned = value & mask
    if ESC not in unsigned.to_bytes(size, "big"):
        return value
    down, up = _down_up(unsigned, size)
    candidates = [up] if forward_only else [down, up]
    best: int | None = None
    for c in candidates:
        # Fixing a byte never touches the bytes above it, so the sign bit
        # stays put and the signed distance equals the unsigned one.
        v = c - (1 << bits) if signed and c >= 1 << (bits - 1) else c
        if limit is not None and abs(v - value) > limit:
            continue
        if best is None or abs(v - value) < abs(best - value):
            best = v
    return best


# -- receiving ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class BadFrame:
    """A candidate frame that was rejected. ``reason`` is ``bad-checksum``,
    ``framing`` or ``truncated``; ``raw`` holds the rejected bytes (at most
    the candidate's raw length)."""

    reason: str
    raw: bytes


@dataclass(frozen=True)
class Skipped:
    """Bytes thrown away while looking for ``1B 02`` (one resync)."""

    count: int


ParseEvent = Frame | BadFrame | Skipped


@dataclass
class ParserStats:
    frames: int = 0
    stuffed_frames: int = 0
    bad_checksum: int = 0
    framing: int = 0
    truncated: int = 0
    resyncs: int = 0
    skipped_bytes: int = 0

    @property
    def bad_frames(self) -> int:
        return self.bad_checksum + self.framing + self.truncated


# Results of one reading attempt.
_NEED_MORE = -1
_FAIL = -2


@dataclass
class FrameParser:
    """Streaming rFLEX frame parser (see the module docstring).

    ``feed(data)`` returns the events the new bytes complete: ``Frame``,
    ``BadFrame`` and ``Skipped``. It never raises on input."""

    accept_stuffed: bool = True
    allow_1b01: bool = False
    stats: ParserStats = field(default_factory=ParserStats)
    _buf: bytearray = field(default_factory=bytearray, repr=False)

    @property
    def pending(self) -> int:
        """Bytes held back: a partial frame (or a lone trailing 0x1B)."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[ParseEvent]:
        self._buf += data
        out: list[ParseEvent] = []
        self._scan(out)
        return out

    def expire(self) -> list[ParseEvent]:
        """Give up on a partial frame (the line went quiet mid-frame)."""
        out: list[ParseEvent] = []
        if len(self._buf) >= 2 and self._buf.startswith(START):
            self._reject("truncated", out)
        elif self._buf:
            self._skip(len(self._buf), out)
        self._scan(out)
        return out

    # -- internals ----------------------------------------------------------------------------
    def _skip(self, n: int, out: list[ParseEvent]) -> None:
        del self._buf[:n]
        self.stats.resyncs += 1
        self.stats.skipped_bytes += n
        out.append(Skipped(n))

    def _reject(self, reason: str, out: list[ParseEvent]) -> None:
        buf = self._buf
        raw_len = buf[5] + OVERHEAD if len(buf) >= 6 else len(buf)
        out.append(BadFrame(reason, bytes(buf[: min(raw_len, len(buf))])))
        if reason == "bad-checksum":
            self.stats.bad_checksum += 1
        elif reason == "framing":
            self.stats.framing += 1
        else:
            self.stats.truncated += 1
        del buf[:2]  # drop the STX; rescan from the next byte

    def _scan(self, out: list[ParseEvent]) -> None:
        buf = self._buf
        while buf:
            start = buf.find(START)
            if start < 0:
                keep = 1 if buf[-1] == ESC else 0  # maybe the first half of 1B 02
                if len(buf) > keep:
                    self._skip(len(buf) - keep, out)
                return
            if start > 0:
                self._skip(start, out)
            if len(buf) < 6:
                return
            n = buf[5] + OVERHEAD
            if len(buf) >= n:
                if self._raw_ok(n):
                    out.append(self._take_raw(n))
                    continue
                if self.accept_stuffed and ESC in buf[2 : n - 2]:
                    # (with no ESC before the raw ETX position the stuffed
                    # reading would see exactly what the raw one saw)
                    m = self._read_stuffed(out)
                    if m >= 0:
                        continue
                    if m == _NEED_MORE:
                        if not self._later_frame(out):
                            return
                        continue
                ends_ok = buf[n - 2] == ESC and buf[n - 1] == ETX
                self._reject("bad-checksum" if ends_ok else "framing", out)
                continue
            if self.accept_stuffed and ESC in buf[2:6] and self._read_stuffed(out) >= 0:
                continue  # an escape in the header: the stuffed frame is shorter than LEN says
            if not self._later_frame(out):
                return

    def _raw_ok(self, n: int) -> bool:
        buf = self._buf
        return (buf[n - 2] == ESC and buf[n - 1] == ETX
                and checksum(buf[2 : n - 3]) == buf[n - 3])

    def _take_raw(self, n: int) -> Frame:
        buf = self._buf
        frame = Frame(buf[2], buf[3], buf[4], bytes(buf[6 : n - 3]))
        del buf[:n]
        self.stats.frames += 1
        return frame

    def _read_stuffed(self, out: list[ParseEvent]) -> int:
        """Try the escape-decoding reading at the head. Returns bytes consumed,
        or _NEED_MORE / _FAIL."""
        got = self._stuffed_at(0)
        if isinstance(got, int):
            return got
        frame, end = got
        del self._buf[:end]
        self.stats.frames += 1
        self.stats.stuffed_frames += 1
        out.append(frame)
        return end

    def _stuffed_at(self, at: int) -> tuple[Frame, int] | int:
        """The escape-decoding reading of the candidate at ``at`` (which holds
        1B 02), without consuming: (frame, end index) or _NEED_MORE / _FAIL."""
        buf = self._buf
        body = bytearray()
        i, size = at + 2, len(buf)
        while i < size:
            b = buf[i]
            if b != ESC:
                body.append(b)
                i += 1
            else:
                if i + 1 >= size:
                    return _NEED_MORE
                nb = buf[i + 1]
                i += 2
                if nb == NUL:
                    body.append(ESC)
                elif nb == 0x01 and self.allow_1b01:
                    pass
                elif nb == ETX:
                    if len(body) < 5 or len(body) != body[3] + 5 or checksum(body[:-1]) != body[-1]:
                        return _FAIL
                    return Frame(body[0], body[1], body[2], bytes(body[4:-1])), i
                else:
                    return _FAIL
            if len(body) >= 4 and len(body) > body[3] + 5:
                return _FAIL
        return _NEED_MORE

    def _later_frame(self, out: list[ParseEvent]) -> bool:
        """While the candidate at the buffer's head is incomplete: if a
        complete valid frame (raw or stuffed) starts at a later 1B 02, the
        candidate was truncated: reject it (and return True to rescan)."""
        buf = self._buf
        j = buf.find(START, 2)
        while j >= 0:
            if len(buf) >= j + 6:
                n = buf[j + 5] + OVERHEAD
                raw_ok = (len(buf) >= j + n and buf[j + n - 2] == ESC and buf[j + n - 1] == ETX
                          and checksum(buf[j + 2 : j + n - 3]) == buf[j + n - 3])
                if raw_ok or (self.accept_stuffed and not isinstance(self._stuffed_at(j), int)):
                    self._reject("truncated", out)
                    return True
            j = buf.find(START, j + 1)
        return False
