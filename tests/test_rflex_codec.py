"""rFLEX frame codec and message table (firmware_emu.codec, firmware_emu.messages)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_emu import docs
from firmware_emu.codec import (
    ESC,
    BadFrame,
    Frame,
    FrameParser,
    OutputMode,
    Skipped,
    choose_seq,
    encode_frame,
    nudge_value,
)
from firmware_emu.errors import BadLengthError, LocalProtocolError, UnknownMessageError
from firmware_emu.messages import NEAR_LIMIT, TABLE, Direction, Nudge, decode, spec
from hivemind.drivers.rflex_codec import Packet, Reader

frames = st.builds(
    Frame,
    port=st.integers(0, 255),
    seq=st.integers(0, 255),
    opcode=st.integers(0, 255),
    data=st.binary(max_size=255),
)


def parse_all(data: bytes, chunks: list[int] | None = None) -> tuple[list[Frame], FrameParser]:
    p = FrameParser()
    out = []
    if chunks is None:
        events = p.feed(data)
    else:
        events, i = [], 0
        for n in chunks:
            events += p.feed(data[i : i + n])
            i += n
        events += p.feed(data[i:])
    out = [e for e in events if isinstance(e, Frame)]
    return out, p


# -- the spec's captured examples -------------------------------------------------------------

def test_spec_examples_encode_byte_for_byte() -> None:
    assert encode_frame(spec("MOT_SET_DEFAULTS").frame()).hex(" ") == "1b 02 02 00 0a 00 08 1b 03"
    assert encode_frame(spec("SYS_STATUS_REQ").frame()).hex(" ") == "1b 02 01 00 01 00 00 1b 03"
    odo = spec("MOT_SYSTEM_REPORT_REQ").frame({"period": 100000, "mask": 3})
    assert encode_frame(odo).hex(" ") == \
        "1b 02 02 00 22 08 00 01 86 a0 00 00 00 03 0c 1b 03"


# -- round trips ------------------------------------------------------------------------------

def raw_reading(wire: bytes) -> list[Frame]:
    """What a raw-only (LEN-counting) reading makes of the bytes."""
    return [e for e in FrameParser(accept_stuffed=False).feed(wire) if isinstance(e, Frame)]


@given(frames, st.sampled_from([OutputMode.RAW, OutputMode.STUFF]))
def test_round_trip_raw_and_stuffed(frame: Frame, mode: OutputMode) -> None:
    wire = encode_frame(frame, mode)
    got, p = parse_all(wire)
    if mode is OutputMode.STUFF and raw_reading(wire) and raw_reading(wire) != [frame]:
        # ID 0x1B stuffed shifts the header by one; if the opcode then reads as
        # LEN + 1 the bytes are also a valid raw frame, and the raw reading wins
        # (spec 2.1). The controller never sends ID 0x1B, so this cannot happen.
        assert frame.seq == 0x1B and frame.opcode == len(frame.data) + 1
        assert got == raw_reading(wire)
        return
    assert got == [frame]
    assert p.pending == 0 and p.stats.bad_frames == 0 and p.stats.resyncs == 0


@given(frames.filter(lambda f: ESC not in f.data and len(f.data) != ESC
                     and ESC not in (f.port, f.opcode)))
def test_avoid_mode_never_sends_esc_after_stx(frame: Frame) -> None:
    wire = encode_frame(frame, OutputMode.AVOID)
    assert ESC not in wire[2:-2]
    (got,), _ = parse_all(wire)
    assert (got.port, got.opcode, got.data) == (frame.port, frame.opcode, frame.data)
    assert got.seq == choose_seq(frame) and got.seq != ESC and got.checksum() != ESC


def test_avoid_mode_refuses_what_it_cannot_clean() -> None:
    with pytest.raises(LocalProtocolError):
        encode_frame(Frame(2, 0, 33, b"\x1b"), OutputMode.AVOID)
    with pytest.raises(LocalProtocolError):
        encode_frame(Frame(2, 0, 33, bytes(27)), OutputMode.AVOID)  # LEN 27 is 0x1B


@given(st.lists(frames, min_size=1, max_size=6), st.sampled_from(list(OutputMode)),
       st.data())
def test_stream_whole_bytewise_and_random_splits(fs: list[Frame], mode: OutputMode,
                                                 data: st.DataObject) -> None:
    if mode is OutputMode.AVOID:
        fs = [Frame(f.port if f.port != ESC else 1, f.seq, f.opcode if f.opcode != ESC else 2,
                    f.data.replace(b"\x1b", b"\x1a")[:26]) for f in fs]
    wire = b"".join(encode_frame(f, mode) for f in fs)
    expect = [(f.port, f.opcode, f.data) for f in fs]
    whole, _ = parse_all(wire)
    bytewise, _ = parse_all(wire, [1] * len(wire))
    cuts = data.draw(st.lists(st.integers(1, 40), max_size=20))
    split, _ = parse_all(wire, cuts)
    for got in (whole, bytewise, split):
        assert [(f.port, f.opcode, f.data) for f in got] == expect


def test_trailing_partial_frame_is_held_until_complete() -> None:
    a = encode_frame(Frame(2, 0, 33, bytes(range(25))))
    b = encode_frame(Frame(4, 1, 2, b"\x00" * 11))
    p = FrameParser()
    first = p.feed(a + b[:7])
    assert first == [Frame(2, 0, 33, bytes(range(25)))]
    assert p.pending == 7
    assert p.feed(b[7:]) == [Frame(4, 1, 2, b"\x00" * 11)]
    assert p.pending == 0


# -- bad input --------------------------------------------------------------------------------

@given(st.binary(max_size=300), frames.filter(lambda f: f.seq != 0x1B))
def test_garbage_before_sync_is_skipped(garbage: bytes, frame: Frame) -> None:
    p = FrameParser()
    events = p.feed(garbage + encode_frame(frame, OutputMode.STUFF))
    got = [e for e in events if isinstance(e, Frame)]
    assert got and got[-1] == frame
    assert p.pending == 0


def test_garbage_counts_one_resync_per_run() -> None:
    good = encode_frame(Frame(1, 0, 1, b""))
    p = FrameParser()
    events = p.feed(b"\x11\x13junk" + good + b"\x00\xff" + good)
    assert [type(e) for e in events] == [Skipped, Frame, Skipped, Frame]
    assert p.stats.resyncs == 2 and p.stats.skipped_bytes == 8 and p.stats.frames == 2


def test_bad_checksum_is_counted_and_the_next_frame_survives() -> None:
    good = encode_frame(Frame(2, 5, 33, bytes(range(25))))
    bad = bytearray(good)
    bad[-3] ^= 0x40
    p = FrameParser()
    events = p.feed(bytes(bad) + good)
    assert isinstance(events[0], BadFrame) and events[0].reason == "bad-checksum"
    assert events[-1] == Frame(2, 5, 33, bytes(range(25)))
    assert p.stats.bad_checksum == 1 and p.stats.frames == 1


def test_truncated_frame_then_good_frame() -> None:
    good = encode_frame(Frame(2, 5, 33, bytes(25)))
    p = FrameParser()
    events = p.feed(good[:10] + good)  # the first copy lost its tail
    assert [e for e in events if isinstance(e, Frame)] == [Frame(2, 5, 33, bytes(25))]
    assert p.stats.bad_frames == 1 and p.pending == 0
    # Still incomplete when the good frame arrives: rejected as truncated at once.
    long = encode_frame(Frame(2, 5, 33, bytes(200)))
    events = p.feed(long[:10] + good)
    assert [e for e in events if isinstance(e, Frame)] == [Frame(2, 5, 33, bytes(25))]
    assert p.stats.truncated == 1 and p.pending == 0


def test_expire_drops_a_partial_frame_after_silence() -> None:
    good = encode_frame(Frame(2, 5, 33, bytes(25)))
    p = FrameParser()
    assert p.feed(good[:10]) == []
    assert [type(e) for e in p.expire()] == [BadFrame, Skipped]  # the rest is garbage
    assert p.pending == 0 and p.stats.truncated == 1


def test_raw_esc_in_client_data_is_read_by_length() -> None:
    # The ROS client sent "... 00 00 1b 0a ..." for a speed of 0x1B0A (spec 2.1).
    f = spec("MOT_AXIS_SET_DIR").frame({"axis": 1, "velocity": 0x1B0A, "accel": 0x1B02,
                                        "torque": 0x1B03, "direction": 1})
    got, p = parse_all(encode_frame(f, OutputMode.RAW))
    assert got == [f] and p.stats.bad_frames == 0


def test_1b01_is_dropped_only_when_allowed() -> None:
    wire = encode_frame(Frame(4, 0, 2, bytes(8)), OutputMode.STUFF)
    odd = wire[:8] + b"\x1b\x01" + wire[8:]
    assert FrameParser(allow_1b01=True).feed(odd) == [Frame(4, 0, 2, bytes(8))]
    assert not any(isinstance(e, Frame) for e in FrameParser().feed(odd))


# -- avoid-mode value nudging -----------------------------------------------------------------

@given(st.integers(0, 0xFFFF))
def test_nudge_u16_is_the_nearest_clean_value(v: int) -> None:
    got = nudge_value(v, 2, signed=False, limit=None)
    assert got is not None and ESC not in got.to_bytes(2, "big")
    best = min(abs(c - v) for c in range(0x10000) if ESC not in c.to_bytes(2, "big"))
    assert abs(got - v) == best


@given(st.integers(-(1 << 31), (1 << 31) - 1))
def test_nudge_i32_near_and_forward(v: int) -> None:
    near = nudge_value(v, 4, signed=True, limit=NEAR_LIMIT)
    if near is not None:
        assert abs(near - v) <= NEAR_LIMIT and ESC not in (near & 0xFFFFFFFF).to_bytes(4, "big")
    low_only = ESC not in (v & 0xFFFFFF00).to_bytes(4, "big")
    if low_only:  # a 0x1B only in the low byte: one unit fixes it
        assert near is not None and abs(near - v) <= 1
    fwd = nudge_value(v & 0xFFFFFFFF, 4, signed=False, limit=None, forward_only=True)
    assert fwd is not None and fwd >= v & 0xFFFFFFFF


def test_bitmask_gains_a_bit() -> None:
    f = spec("DIO_REPORT").fields[-1]
    assert f.nudge is Nudge.BITS
    assert f.clean(0x1B) == 0x1F  # bumpers 0, 1, 3, 4 pressed: bumper 2 reported pressed too


# -- the message table ------------------------------------------------------------------------

def _values(draw: st.DrawFn, fields: tuple) -> dict:  # type: ignore[type-arg]
    out = {}
    for f in fields:
        if f.kind == "bytes":
            out[f.name] = draw(st.binary(min_size=f.size, max_size=f.size))
        elif f.kind == "i32":
            out[f.name] = draw(st.integers(-(1 << 31), (1 << 31) - 1))
        else:
            out[f.name] = draw(st.integers(0, (1 << (8 * f.width)) - 1))
    return out


@st.composite
def messages(draw: st.DrawFn):  # type: ignore[no-untyped-def]
    m = draw(st.sampled_from(TABLE))
    values = _values(draw, m.fields)
    n = draw(st.integers(0, m.max_repeat)) if m.repeat else 0
    items = [tuple(_values(draw, m.repeat).values()) for _ in range(n)]
    return m, values, items


@settings(max_examples=300)
@given(messages(), st.booleans())
def test_every_message_round_trips(msg, avoid: bool) -> None:  # type: ignore[no-untyped-def]
    m, values, items = msg
    data, clean = m.pack(values, items, avoid=avoid)
    got = decode(Frame(int(m.port), 0, m.opcode, data), m.direction)
    assert got.spec is m
    if not avoid:
        assert got.asdict() == values and [tuple(i) for i in got.items] == items
    elif clean:
        assert ESC not in data


def test_decode_errors_are_the_peers_fault() -> None:
    with pytest.raises(UnknownMessageError):
        decode(Frame(2, 0, 99, b""), Direction.TO_BASE)
    with pytest.raises(BadLengthError):
        decode(Frame(2, 0, 7, b"\x00"), Direction.TO_BASE)
    # SONAR opcode 0 is told apart by length: SONAR_RUN (13) or the mistaken DIO off (4).
    assert decode(Frame(4, 4, 0, bytes(4)), Direction.TO_BASE).name == "SONAR_DIO_OFF_MISTAKE"
    assert decode(Frame(4, 0, 0, bytes(13)), Direction.TO_BASE).name == "SONAR_RUN"


def test_packing_misuse_is_ours() -> None:
    with pytest.raises(LocalProtocolError):
        spec("MOT_SYSTEM_REPORT_REQ").pack({"period": 1})
    with pytest.raises(LocalProtocolError):
        spec("MOT_SYSTEM_REPORT_REQ").pack({"period": -1, "mask": 3})
    with pytest.raises(LocalProtocolError):
        spec("NO_SUCH_MESSAGE")


def test_generated_reference_is_up_to_date() -> None:
    assert docs.main(["--check"]) == 0, "run: python -m firmware_emu.docs"


def test_a_dangling_stx_before_a_stuffed_frame_is_dropped_at_once() -> None:
    """Found by the property above: a lone 1B 02 swallows the stuffed frame behind
    it into an incomplete candidate; the later, complete stuffed frame must win."""
    frame = Frame(0, 5, 0, b"\x1b")
    wire = b"\x1b\x02" + encode_frame(frame, OutputMode.STUFF)
    p = FrameParser()
    assert [e for e in p.feed(wire) if isinstance(e, Frame)] == [frame]
    assert p.pending == 0 and p.stats.truncated == 1
    assert Reader().feed(wire) == [Packet(0, 0, b"\x1b")]


@given(st.binary(max_size=300), frames.filter(lambda f: f.seq != 0x1B),
       st.sampled_from([OutputMode.RAW, OutputMode.STUFF]))
def test_driver_reader_skips_garbage_before_sync_too(garbage: bytes, frame: Frame,
                                                     mode: OutputMode) -> None:
    got = Reader().feed(garbage + encode_frame(frame, mode))
    assert got and got[-1] == Packet(frame.port, frame.opcode, frame.data)


# Options Player's rflex driver (server/drivers/mixed/rflex/rflex.cc) reads, of those the
# advice may name: a name it does not read (``port``, ``bumper_style``) is silently ignored.
PLAYER_READS = {"rflex_serial_port", "rflex_bumper_style", "rflex_power_offset",
                "odo_distance_conversion", "odo_angle_conversion", "range_distance_conversion"}
# What a B21 header fixes that a Magellan needs otherwise (rwi_ros rflex/b21_config.h).
ROS_MAGELLAN = ("ODO_DISTANCE_CONVERSION", "ODO_ANGLE_CONVERSION", "SONARS_PER_BANK",
                "SONAR_RING_BANK_BOUND", "SONARS_PER_RING", "POWER_OFFSET")


def test_client_advice_names_what_each_driver_reads() -> None:
    import re

    from firmware_emu.profiles import PROFILES

    player = " ".join(PROFILES["player"].configure)
    named = set(re.findall(r"\b[a-z]+(?:_[a-z]+)+\b", player))
    assert {"rflex_serial_port", "rflex_bumper_style"} <= named <= PLAYER_READS, named
    ros = " ".join(PROFILES["ros"].configure)
    assert all(re.search(rf"\b{name}\b", ros) for name in ROS_MAGELLAN), ros
