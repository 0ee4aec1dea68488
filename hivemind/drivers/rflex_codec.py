"""rFLEX frames as the robot sees them: build commands, read the base's reports.

Written from the protocol spec alone, as a driver for the real base must be;
the robot side shares no code with the testbed's emulator (``hivemind`` never
imports it), so the two implementations check each other.

Frame: ``1B 02 | PORT ID OPCODE LEN | DATA | CHK | 1B 03``, CHK the XOR of the
four header bytes and the data, integers big-endian.

Commands go out unescaped, as every client sends them. Reports may come back
raw or with each 0x1B stuffed as ``1B 00`` (clients disagree on which the real
base does; ``1B 01`` pairs are dropped, as the ROS reader does), so ``Reader``
takes a candidate frame by its LEN first, and only if that fails decodes
escapes up to ``1B 03``. Anything else is skipped to the next ``1B 02``. It
never raises: bad frames and skipped runs are counted.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from functools import reduce
from operator import xor

SOF = b"\x1b\x02"
EOF = b"\x1b\x03"
_ESC = 0x1B

# Ports and opcodes (spec sections 3-4).
SYS, MOT, JSTK, SONAR, DIO, IR = 1, 2, 3, 4, 5, 6
SYS_STATUS = 1
MOT_AXIS_SET_DIR = 7
MOT_SET_DEFAULTS = 10
MOT_BRAKE_SET = 11
MOT_BRAKE_RELEASE = 12
MOT_SYSTEM_REPORT = 33
MOT_SYSTEM_REPORT_REQ = 34
SONAR_RUN = 0
SONAR_REPORT = 2
DIO_REPORTS_REQ = 0
DIO_REPORT = 1
DIO_UPDATE = 3
IR_RUN = 0


def command(port: int, opcode: int, data: bytes = b"", seq: int = 0) -> bytes:
    """One client-to-base frame, unescaped."""
    body = bytes((port, seq, opcode, len(data))) + data
    return SOF + body + bytes((reduce(xor, body, 0),)) + EOF


def axis_set_dir(axis: int, velocity: int, accel: int, torque: int) -> bytes:
    """Velocity command: ``velocity`` signed in units/s goes out as a magnitude
    and a direction byte (1 = forward / counter-clockwise)."""
    data = struct.pack(">BIIIB", axis, min(abs(velocity), 0xFFFFFFFF), accel, torque,
                       1 if velocity >= 0 else 0)
    return command(MOT, MOT_AXIS_SET_DIR, data)


def system_report_req(period_us: int, mask: int) -> bytes:
    return command(MOT, MOT_SYSTEM_REPORT_REQ, struct.pack(">II", period_us, mask))


def sonar_run(echo_us: int, ping_us: int, set_us: int, mode: int) -> bytes:
    return command(SONAR, SONAR_RUN, struct.pack(">IIIB", echo_us, ping_us, set_us, mode))


def dio_reports_req(period_us: int) -> bytes:
    return command(DIO, DIO_REPORTS_REQ, struct.pack(">I", period_us))


@dataclass(frozen=True)
class Packet:
    port: int
    opcode: int
    data: bytes


@dataclass
class ReaderStats:
    packets: int = 0
    bad_frames: int = 0
    resyncs: int = 0
    skipped_bytes: int = 0


@dataclass
class Reader:
    """Streaming reader of the base's frames (see the module docstring)."""

    stats: ReaderStats = field(default_factory=ReaderStats)
    _buf: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[Packet]:
        self._buf += data
        out: list[Packet] = []
        buf = self._buf
        while True:
            start = buf.find(SOF)
            if start != 0:
                # (keep a trailing 0x1B: it may be the first half of 1B 02)
                junk = len(buf) - int(buf[-1:] == b"\x1b") if start < 0 else start
                if junk:
                    del buf[:junk]
                    self.stats.resyncs += 1
                    self.stats.skipped_bytes += junk
                if start < 0:
                    return out
            if len(buf) < 6:
                return out
            got = self._take(buf)
            if got is None:  # incomplete
                if self._good_frame_later(buf):
                    self._bad(buf)
                    continue
                return out
            if not isinstance(got, Packet):
                self._bad(buf)
                continue
            out.append(got)
            self.stats.packets += 1

    def flush(self) -> list[Packet]:
        """Give up on a partial frame (the line went quiet in the middle of
        one); returns any frames found behind it."""
        if self._buf.startswith(SOF):
            self._bad(self._buf)
        return self.feed(b"")

    def _bad(self, buf: bytearray) -> None:
        self.stats.bad_frames += 1
        del buf[:2]

    @staticmethod
    def _valid_raw(buf: bytearray, at: int) -> int:
        """Length of a valid unescaped frame at ``at``, or 0."""
        if len(buf) < at + 6:
            return 0
        n = buf[at + 5] + 9
        end = at + n
        if len(buf) < end or buf[end - 2 : end] != EOF:
            return 0
        return n if reduce(xor, buf[at + 2 : end - 3], 0) == buf[end - 3] else 0

    def _take(self, buf: bytearray) -> Packet | bool | None:
        """Packet (consumed), False (bad), None (need more bytes)."""
        n = buf[5] + 9
        if len(buf) < n:
            # An escape in the header makes a stuffed frame shorter than its LEN byte says.
            got = self._unstuff(buf, 0) if _ESC in buf[2:6] else None
            return self._consume(buf, got) if isinstance(got, tuple) else None
        if self._valid_raw(buf, 0):
            packet = Packet(buf[2], buf[4], bytes(buf[6 : n - 3]))
            del buf[:n]
            return packet
        if _ESC not in buf[2 : n - 2]:
            return False
        got = self._unstuff(buf, 0)
        return self._consume(buf, got) if isinstance(got, tuple) else got

    @staticmethod
    def _consume(buf: bytearray, got: tuple[Packet, int]) -> Packet:
        del buf[: got[1]]
        return got[0]

    @staticmethod
    def _unstuff(buf: bytearray, at: int) -> tuple[Packet, int] | bool | None:
        """Read the frame at ``at`` with escapes decoded up to 1B 03, without
        consuming: (packet, end index), False (bad) or None (need more)."""
        body = bytearray()
        i = at + 2
        while i < len(buf):
            b = buf[i]
            if b != _ESC:
                body.append(b)
                i += 1
                if len(body) > 4 and len(body) > body[3] + 5:
                    return False
                continue
            if i + 1 == len(buf):
                return None
            code = buf[i + 1]
            i += 2
            if code == 0x00:
                body.append(_ESC)
            elif code == 0x03:
                ok = (len(body) >= 5 and len(body) == body[3] + 5
                      and reduce(xor, body[:-1], 0) == body[-1])
                if not ok:
                    return False
                return Packet(body[0], body[2], bytes(body[4:-1])), i
            elif code != 0x01:
                return False
        return None

    def _good_frame_later(self, buf: bytearray) -> bool:
        j = buf.find(SOF, 2)
        while j > 0:
            if self._valid_raw(buf, j) or isinstance(self._unstuff(buf, j), tuple):
                return True
            j = buf.find(SOF, j + 1)
        return False
