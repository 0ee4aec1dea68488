"""Two client readers written from the spec (section 2.1), run on the emulator's output.

* ``PlayerReader`` counts bytes, as Player/CARMEN's ``waitForETX`` does: a frame
  is exactly LEN + 9 bytes ending in ``1B 03``; escapes mean nothing to it.
* ``RosReader`` scans escapes, as ROS's ``RFLEX::readData`` and DTU RHD do:
  ``1B 00`` is a data 0x1B, ``1B 01`` is dropped, ``1B 03`` ends the frame; after
  a bad checksum it reads on to the next 0x03 byte (so it also loses the frame
  that follows).

Both must parse every frame the emulator sends in ``avoid`` mode, however its
values fall. Raw mode breaks the ROS reader and stuff mode the Player reader,
which is why ``avoid`` is the default.
"""

from __future__ import annotations

import math
from functools import reduce
from operator import xor

from firmware_emu.codec import OutputMode, encode_frame
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.hardware import IdealHardware
from firmware_emu.messages import spec


def _chk(body: bytes | bytearray) -> int:
    return reduce(xor, body, 0)


class PlayerReader:
    def __init__(self) -> None:
        self.buf = bytearray()
        self.frames: list[tuple[int, int, bytes]] = []
        self.dropped = 0

    def feed(self, data: bytes) -> None:
        self.buf += data
        while True:
            i = self.buf.find(b"\x1b\x02")
            if i < 0:
                del self.buf[: max(0, len(self.buf) - 1)]
                return
            del self.buf[:i]
            if len(self.buf) < 6:
                return
            n = self.buf[5] + 9
            if len(self.buf) < n:
                return
            frame, self.buf = self.buf[:n], self.buf[n:]
            if frame[-2:] == b"\x1b\x03" and _chk(frame[2:-3]) == frame[-3]:
                self.frames.append((frame[2], frame[4], bytes(frame[6:-3])))
            else:
                self.dropped += 1


class RosReader:
    def __init__(self) -> None:
        self.frames: list[tuple[int, int, bytes]] = []
        self.dropped = 0
        self._state = "hunt"  # hunt -> esc_seen -> body (-> body_esc) ; skip_to_03
        self._body = bytearray()

    def feed(self, data: bytes) -> None:
        for b in data:
            s = self._state
            if s == "hunt":
                if b == 0x1B:
                    self._state = "esc_seen"
            elif s == "esc_seen":
                self._state = "body" if b == 0x02 else ("esc_seen" if b == 0x1B else "hunt")
                self._body.clear()
            elif s == "body":
                if b == 0x1B:
                    self._state = "body_esc"
                else:
                    self._body.append(b)
            elif s == "body_esc":
                if b == 0x00:
                    self._body.append(0x1B)
                    self._state = "body"
                elif b == 0x01:
                    self._state = "body"
                elif b == 0x03:
                    self._finish()
                else:  # an unescaped 0x1B: the frame is ruined
                    self.dropped += 1
                    self._state = "skip_to_03"
            elif s == "skip_to_03" and b == 0x03:
                self._state = "hunt"

    def _finish(self) -> None:
        body = self._body
        if len(body) >= 5 and len(body) == body[3] + 5 and _chk(body[:-1]) == body[-1]:
            self.frames.append((body[0], body[2], bytes(body[4:-1])))
            self._state = "hunt"
        else:
            self.dropped += 1
            self._state = "skip_to_03"


def _run_awkward_values(mode: OutputMode) -> tuple[BaseController, PlayerReader, RosReader]:
    """Drive an emulator through values full of 0x1B bytes and feed both readers."""
    hw = IdealHardware(voltage=0x1B1B / 100)
    c = BaseController(BaseConfig(output_mode=mode, brake_at_power_on=False), hw)
    player, ros = PlayerReader(), RosReader()

    def send(name: str, **v: int) -> None:
        c.receive_data(encode_frame(spec(name).frame(v)))

    send("MOT_SYSTEM_REPORT_REQ", period=20000, mask=3)
    send("SONAR_RUN", echo_delay=30000, ping_delay=1250, set_delay=0, mode=2)
    send("DIO_REPORTS_REQ", period=10000)
    send("IR_RUN", p0=0, p1=70, p2=10, p3=20, p4=150, mode=2)
    t = 0.0
    dt = 0.002
    for i in range(4000):  # 8 s: timestamps pass 0x1B?? in both low bytes
        t += dt
        # speeds sweep through 0x1B00..0x1BFF units/s (0.22 m/s) and low bytes of 0x1B
        v_units = 6800 + (i % 400)
        w_units = 0x1B + (i % 50) * 256
        if i % 40 == 0:
            for axis, v in ((0, v_units), (1, w_units)):
                send("MOT_AXIS_SET_DIR", axis=axis, velocity=v, accel=10**7, torque=30000,
                     direction=i % 80 == 0)
            send("SYS_STATUS_REQ")
        hw.ranges = [(0x1B00 + 7 * k + i) / 1475 for k in range(16)]
        hw.ranges[5] = math.nan
        hw.pressed = [bool((0x1B >> (k % 8)) & 1) if (i // 100) % 2 else False for k in range(16)]
        out = c.tick(dt)
        player.feed(out)
        ros.feed(out)
    return c, player, ros


def test_both_readers_parse_every_frame_in_avoid_mode() -> None:
    c, player, ros = _run_awkward_values(OutputMode.AVOID)
    sent = c.counters.frames_sent
    assert sent > 1000
    assert c.counters.avoid_fallbacks == 0
    assert player.dropped == 0 and ros.dropped == 0
    assert len(player.frames) == len(ros.frames) == sent
    assert player.frames == ros.frames
    kinds = {(port, op) for port, op, _ in player.frames}
    assert {(1, 1), (2, 33), (4, 2), (5, 0), (5, 1), (6, 1)} <= kinds


def test_raw_mode_breaks_the_escape_scanning_reader() -> None:
    c, player, ros = _run_awkward_values(OutputMode.RAW)
    assert player.dropped == 0 and len(player.frames) == c.counters.frames_sent
    assert ros.dropped > 0


def test_stuff_mode_breaks_the_byte_counting_reader() -> None:
    c, player, ros = _run_awkward_values(OutputMode.STUFF)
    assert ros.dropped == 0 and len(ros.frames) == c.counters.frames_sent
    assert player.dropped > 0
