"""Bad input: 10^6 random bytes and thousands of mutated frames into the emulator
core and into the driver's reader. Neither raises; both resync on the next valid
frame; every bad frame shows in a counter."""

from __future__ import annotations

import random
from collections.abc import Callable

from firmware_emu.codec import Frame, OutputMode, encode_frame
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.hardware import IdealHardware
from firmware_emu.messages import TABLE, Direction, spec
from hivemind.drivers import rflex_codec as rc

RANDOM_BYTES = 1_000_000
MUTATIONS = 10000


def _random_frame(rng: random.Random, direction: Direction) -> Frame:
    m = rng.choice([m for m in TABLE if m.direction is direction])
    values: dict[str, int | bytes] = {}
    for f in m.fields:
        if f.kind == "bytes":
            values[f.name] = rng.randbytes(f.size)
        elif f.kind == "i32":
            values[f.name] = rng.randint(-(1 << 31), (1 << 31) - 1)
        else:
            values[f.name] = rng.randrange(1 << (8 * f.width))
    n = rng.randint(0, min(m.max_repeat, 4)) if m.repeat else 0
    items = [tuple(rng.randrange(1 << (8 * f.width)) if f.kind != "bytes"
                   else rng.randbytes(f.size) for f in m.repeat) for _ in range(n)]
    return m.frame(values, items, seq=rng.randrange(256))


def _mutate(rng: random.Random, wire: bytes) -> bytes:
    b = bytearray(wire)
    kind = rng.randrange(6)
    i = rng.randrange(len(b))
    if kind == 0:
        b[i] ^= 1 << rng.randrange(8)
    elif kind == 1:
        del b[i]
    elif kind == 2:
        b.insert(i, rng.randrange(256))
    elif kind == 3:
        del b[max(i, 1):]  # truncated (at least the ESC is left)
    elif kind == 4:
        b[i] = 0x1B  # a stray escape
    else:
        j = rng.randrange(len(b))
        b[min(i, j) : max(i, j) + 1] = b[min(i, j) : max(i, j) + 1][::-1]
    return bytes(b)


def _chunks(rng: random.Random, data: bytes) -> list[bytes]:
    out, i = [], 0
    while i < len(data):
        n = rng.randint(1, 4096)
        out.append(data[i : i + n])
        i += n
    return out


# -- the emulator core ------------------------------------------------------------------------

def _marker(period: int) -> bytes:
    return encode_frame(spec("MOT_SYSTEM_REPORT_REQ").frame({"period": period, "mask": 3}))


def test_emulator_core_survives_random_bytes_and_resyncs() -> None:
    rng = random.Random(1)
    c = BaseController(BaseConfig(), IdealHardware())
    junk = rng.randbytes(RANDOM_BYTES)
    for chunk in _chunks(rng, junk):
        c.receive_data(chunk)
        c.tick(0.001)
    c.receive_data(_marker(123456))  # the next valid frame is understood
    assert c.odometry_period == 0.123456
    k = c.counters
    assert k.resyncs > 100 and k.skipped_bytes > 0.9 * RANDOM_BYTES
    c.tick(1.0)  # and the base still works
    c.tick(0.01)
    assert c.counters.frames_sent > 0


def test_emulator_core_counts_every_mutated_frame() -> None:
    rng = random.Random(2)
    c = BaseController(BaseConfig(), IdealHardware())

    def tally() -> int:
        k = c.counters
        return k.frames_ok + k.bad_frames + k.resyncs

    for i in range(MUTATIONS):
        frame = _random_frame(rng, Direction.TO_BASE)
        bad = _mutate(rng, encode_frame(frame, rng.choice([OutputMode.RAW, OutputMode.STUFF])))
        before, ok_before = tally(), c.counters.frames_ok
        c.receive_data(bad)
        c.receive_data(_marker(20000 + i))
        assert c.odometry_period == (20000 + i) / 1e6, f"lost the frame after {bad.hex(' ')}"
        assert tally() - before >= 2, f"mutated frame not counted: {bad.hex(' ')}"
        assert c.counters.frames_ok - ok_before >= 1
        if i % 50 == 0:
            c.tick(0.2)


# -- the driver's reader ----------------------------------------------------------------------

def _reader_marker(rng: random.Random) -> tuple[bytes, rc.Packet]:
    data = bytes(rng.randrange(0x1C, 256) for _ in range(25))  # no 0x1B: fits every mode
    return rc.command(2, 33, data, seq=5), rc.Packet(2, 33, data)


def test_driver_reader_survives_random_bytes_and_resyncs() -> None:
    rng = random.Random(3)
    r = rc.Reader()
    for chunk in _chunks(rng, rng.randbytes(RANDOM_BYTES)):
        r.feed(chunk)
    wire, packet = _reader_marker(rng)
    assert r.feed(wire)[-1:] == [packet]
    assert r.stats.resyncs > 100


def test_driver_reader_counts_every_mutated_frame() -> None:
    rng = random.Random(4)
    r = rc.Reader()

    def tally() -> int:
        s = r.stats
        return s.packets + s.bad_frames + s.resyncs

    for _ in range(MUTATIONS):
        frame = _random_frame(rng, Direction.FROM_BASE)
        bad = _mutate(rng, encode_frame(frame, rng.choice([OutputMode.RAW, OutputMode.STUFF])))
        wire, packet = _reader_marker(rng)
        before = tally()
        got = r.feed(bad + wire)
        assert got[-1:] == [packet], f"lost the frame after {bad.hex(' ')}"
        assert tally() - before >= 2, f"mutated frame not counted: {bad.hex(' ')}"


def test_both_parsers_agree_on_clean_streams() -> None:
    """The emulator's codec and the driver's reader, written apart, read the same frames."""
    rng = random.Random(5)
    frames = [_random_frame(rng, Direction.FROM_BASE) for _ in range(2000)]
    for mode in (OutputMode.RAW, OutputMode.STUFF):
        wire = b"".join(encode_frame(f, mode) for f in frames)
        got: list[rc.Packet] = []
        feed: Callable[[bytes], list[rc.Packet]] = rc.Reader().feed
        for chunk in _chunks(rng, wire):
            got += feed(chunk)
        assert got == [rc.Packet(f.port, f.opcode, f.data) for f in frames]
