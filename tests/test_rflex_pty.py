"""The pty host (firmware_emu.pty_host): raw before any client, clean binary, clean close."""

from __future__ import annotations

import os
import select
import termios
from pathlib import Path

import pytest

from firmware_emu.codec import Frame, FrameParser, encode_frame
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.messages import spec
from firmware_emu.pty_host import PtyHost

# Bytes a cooked tty would mangle: CR/LF translation, XON/XOFF, ^C, ESC.
AWKWARD = bytes([0x0A, 0x0D, 0x11, 0x13, 0x03, 0x1B, 0x7F, 0x00, 0xFF])


def _read_until(fd: int, n: int, guard: int = 100) -> bytes:
    got = b""
    for _ in range(guard):
        if len(got) >= n:
            break
        if select.select([fd], [], [], 0.05)[0]:
            got += os.read(fd, 4096)
    return got


def _status_request() -> bytes:
    return encode_frame(spec("SYS_STATUS_REQ").frame())


def test_slave_is_raw_before_anyone_opens_it(tmp_path: Path) -> None:
    with PtyHost(BaseController(), link=tmp_path / "robot1.tty") as host:
        fd = os.open(host.path, os.O_RDWR | os.O_NOCTTY)
        try:
            iflag, oflag, _, lflag, *_ = termios.tcgetattr(fd)
            assert not iflag & (termios.ICRNL | termios.IXON | termios.INLCR)
            assert not oflag & termios.OPOST
            assert not lflag & (termios.ICANON | termios.ECHO | termios.ISIG)
        finally:
            os.close(fd)
        assert os.readlink(tmp_path / "robot1.tty") == host.path
    assert not (tmp_path / "robot1.tty").exists()


def test_binary_survives_a_client_that_turns_cooked_mode_on(tmp_path: Path) -> None:
    """ROS's rflex driver clears the wrong flags, leaving ICRNL, IXON and OPOST on;
    a plain open() may leave a tty fully cooked. The host restores raw mode."""
    c = BaseController(BaseConfig(brake_at_power_on=False))
    c.hardware.voltage = 0x0A0D / 100  # type: ignore[attr-defined]  # volts x 100 = 0A 0D
    with PtyHost(c, termios_check_s=0.0) as host:
        fd = os.open(host.path, os.O_RDWR | os.O_NOCTTY)
        try:
            attrs = termios.tcgetattr(fd)
            attrs[0] |= termios.ICRNL | termios.IXON | termios.INLCR
            attrs[1] |= termios.OPOST | termios.ONLCR
            attrs[3] |= termios.ICANON | termios.ECHO | termios.ISIG
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
            host.service(0.0)
            assert host.termios_repairs == 1
            # client -> base: a frame full of awkward bytes, plus a status request
            odd = encode_frame(Frame(2, 0, 99, AWKWARD))
            os.write(fd, odd + _status_request())
            for i in range(1, 200):
                select.select([host.fileno()], [], [], 0.01)
                host.service(i * 0.001)
                if c.counters.frames_ok >= 2:
                    break
            assert c.counters.unknown_opcodes == 1 and c.counters.bad_frames == 0
            for i in range(200, 300):
                host.service(i * 0.001)
            reply = _read_until(fd, 18)
            (frame,) = FrameParser().feed(reply)
            assert isinstance(frame, Frame) and frame.data[4:8] == b"\x00\x00\x0a\x0d"
            assert reply.count(b"\x0d\x0a") == 0  # no LF -> CR LF translation
        finally:
            os.close(fd)


def test_output_is_paced_and_written_in_whole_frames(tmp_path: Path) -> None:
    c = BaseController()
    with PtyHost(c) as host:
        fd = os.open(host.path, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, encode_frame(spec("MOT_SYSTEM_REPORT_REQ").frame(
                {"period": 100000, "mask": 3})))
            host.service(0.0)
            for _ in range(100):
                if c.counters.frames_ok:
                    break
                select.select([host.fileno()], [], [], 0.05)
                host.service(0.0)
            assert host.service(0.1) == 0  # the first frame is still on the wire (2.95 ms)
            assert host.service(0.1 + 0.0030) == 34  # one whole frame
            assert host.service(0.1 + 0.0060) == 34
            assert host.next_deadline() == pytest.approx(0.2)
            assert len(_read_until(fd, 68)) == 68
        finally:
            os.close(fd)


def test_client_may_close_and_reopen(tmp_path: Path) -> None:
    c = BaseController()
    with PtyHost(c) as host:
        for round_ in range(3):
            fd = os.open(host.path, os.O_RDWR | os.O_NOCTTY)
            try:
                os.write(fd, _status_request())
                for i in range(100):
                    select.select([host.fileno()], [], [], 0.02)
                    host.service(round_ + i * 0.001)
                    if c.counters.frames_sent > round_:
                        break
                assert len(_read_until(fd, 18)) == 18
            finally:
                os.close(fd)
            host.service(round_ + 0.5)  # no client: no EIO, nothing breaks
        assert c.counters.frames_ok == 3


def test_nobody_reading_flushes_instead_of_hoarding() -> None:
    c = BaseController()
    with PtyHost(c) as host:
        fd = os.open(host.path, os.O_RDWR | os.O_NOCTTY)
        os.write(fd, encode_frame(spec("MOT_SYSTEM_REPORT_REQ").frame(
            {"period": 10000, "mask": 3})))
        os.close(fd)
        for _ in range(100):
            select.select([host.fileno()], [], [], 0.02)
            host.service(0.0)
            if c.counters.frames_ok:
                break
        t = 0.0
        while host.overflow_flushes == 0 and t < 600:
            t += 0.05
            host.service(t)  # 10 frames each 50 ms, nobody reads
        assert host.overflow_flushes >= 1


def test_close_is_idempotent_and_refuses_service(tmp_path: Path) -> None:
    host = PtyHost(BaseController(), link=tmp_path / "r.tty")
    host.close()
    host.close()
    with pytest.raises(ValueError):
        host.service(0.0)
