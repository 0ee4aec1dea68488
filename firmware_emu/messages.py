"""The rFLEX message table: the one place that says what each frame carries.

Rules of the table
==================

1. Every message the emulator sends or understands is one ``MessageSpec`` in
   ``TABLE``: its port, opcode, direction, name, field layout and what the
   emulator does with it. Encoding, decoding, the controller's dispatch (one
   handler per client-to-base message, checked at import of the controller)
   and the reference ``docs/rflex.md`` are all driven from it.
2. A (direction, port, opcode) may appear more than once only when the data
   lengths tell the entries apart (SONAR opcode 0: the 13-byte SONAR_RUN and
   the clients' mistaken 4-byte DIO-off).
3. Integers are big-endian; ``i32`` fields are two's complement. A layout is a
   fixed part, optionally followed by a repeated group (sonar readings, IR
   banks) of 0..``max_repeat`` copies.
4. Each base-to-client field says how ``avoid`` mode may change it to keep
   0x1B off the wire (``Nudge``). Identifiers and enumerations must never hold
   0x1B (the table's values are chosen so they cannot); measured values move
   by the fewest units that clear the byte; fields no client reads move freely;
   timestamps only move forward; bitmasks gain a bit (a bumper reported
   pressed, never one lost). When a value cannot be cleared within its limit,
   ``pack`` says so and the caller sends that one frame stuffed.
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from firmware_emu.codec import ESC, Frame, nudge_value
from firmware_emu.errors import BadLengthError, LocalProtocolError, UnknownMessageError


class Port(enum.IntEnum):
    SYS = 1
    MOT = 2
    JSTK = 3
    SONAR = 4
    DIO = 5
    IR = 6


class Direction(enum.Enum):
    TO_BASE = "C→B"
    FROM_BASE = "B→C"


class Nudge(enum.Enum):
    """How ``avoid`` mode may change a value to keep 0x1B off the wire."""

    NEVER = "never"  # identifiers, enumerations: values chosen never to be 0x1B
    NEAR = "near"  # measurements: nearest value without 0x1B, at most NEAR_LIMIT units away
    FREE = "free"  # fields no client reads (retval, reported accel/torque): nearest value
    FORWARD = "forward"  # timestamps: the next value up, so they keep increasing
    BITS = "bits"  # bitmasks: set the lowest clear bit that clears the byte


# 0x1B in the low byte moves a value by 1 unit; in the second byte by at most
# 128 units (4 mm of odometry, 9 cm of sonar range). Higher bytes: stuff instead.
NEAR_LIMIT = 128

_FORMATS = {"u8": ("B", 1), "u16": ("H", 2), "u32": ("I", 4), "i32": ("i", 4)}


@dataclass(frozen=True)
class Field:
    name: str
    kind: str  # u8, u16, u32, i32, or "bytes" (size given)
    doc: str = ""
    nudge: Nudge = Nudge.NEVER
    size: int = 0  # only for kind "bytes"

    @property
    def width(self) -> int:
        return self.size if self.kind == "bytes" else _FORMATS[self.kind][1]

    @property
    def fmt(self) -> str:
        return f"{self.size}s" if self.kind == "bytes" else _FORMATS[self.kind][0]

    @property
    def signed(self) -> bool:
        return self.kind == "i32"

    def check(self, value: int | bytes) -> None:
        if self.kind == "bytes":
            if not isinstance(value, bytes | bytearray) or len(value) != self.size:
                raise LocalProtocolError(f"{self.name}: need {self.size} bytes, got {value!r}")
            return
        if not isinstance(value, int):
            raise LocalProtocolError(f"{self.name}: need an integer, got {value!r}")
        bits = 8 * self.width
        if self.signed:
            lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        else:
            lo, hi = 0, (1 << bits) - 1
        if not lo <= value <= hi:
            raise LocalProtocolError(f"{self.name}: {value} does not fit {self.kind}")

    def clean(self, value: int | bytes) -> int | bytes | None:
        """``value`` with no 0x1B byte (per this field's nudge rule), or None."""
        if isinstance(value, bytes | bytearray):
            if ESC not in value:
                return bytes(value)
            if self.nudge in (Nudge.NEAR, Nudge.FREE):
                return bytes(b - 1 if b == ESC else b for b in value)  # 0x1B -> 0x1A
            return None
        width = self.width
        if self.nudge is Nudge.NEVER:
            return None if ESC in (value & ((1 << 8 * width) - 1)).to_bytes(width, "big") \
                else value
        if self.nudge is Nudge.BITS:
            v = value
            for bit in range(8 * width):
                if ESC not in v.to_bytes(width, "big"):
                    return v
                v |= 1 << bit
            return v if ESC not in v.to_bytes(width, "big") else None
        limit = NEAR_LIMIT if self.nudge is Nudge.NEAR else None
        return nudge_value(value, width, signed=self.signed, limit=limit,
                           forward_only=self.nudge is Nudge.FORWARD)


@dataclass(frozen=True)
class MessageSpec:
    name: str
    port: Port
    opcode: int
    direction: Direction
    fields: tuple[Field, ...] = ()
    doc: str = ""
    emulator: str = ""  # what the emulator does with it (for the reference)
    repeat: tuple[Field, ...] = ()  # a trailing group, repeated 0..max_repeat times
    max_repeat: int = 0
    repeat_name: str = ""
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _group: struct.Struct = field(init=False, repr=False, compare=False)

    def __repr__(self) -> str:
        return f"<{self.name} {self.direction.value} port {int(self.port)} opcode {self.opcode}>"

    def __post_init__(self) -> None:
        fixed = struct.Struct(">" + "".join(f.fmt for f in self.fields))
        group = struct.Struct(">" + "".join(f.fmt for f in self.repeat))
        object.__setattr__(self, "_struct", fixed)
        object.__setattr__(self, "_group", group)

    @property
    def fixed_length(self) -> int:
        return self._struct.size

    @property
    def group_length(self) -> int:
        return self._group.size if self.repeat else 0

    def lengths(self) -> range:
        """The data lengths this layout allows (a step of the group size)."""
        if not self.repeat:
            return range(self.fixed_length, self.fixed_length + 1)
        return range(self.fixed_length, self.fixed_length + self.group_length * self.max_repeat + 1,
                     self.group_length)

    def index(self, name: str) -> int:
        for i, f in enumerate(self.fields):
            if f.name == name:
                return i
        raise KeyError(f"{self.name} has no field {name!r}")

    # -- encode ----------------------------------------------------------------------------
    def pack(self, values: Mapping[str, int | bytes] | None = None,
             items: Sequence[Sequence[int | bytes]] = (), *, avoid: bool = False
             ) -> tuple[bytes, bool]:
        """Data bytes for this message, and whether they are clear of 0x1B.

        With ``avoid``, values are nudged per their fields' rules first; the
        flag is False only when some value could not be cleared."""
        values = dict(values or {})
        missing = [f.name for f in self.fields if f.name not in values]
        extra = set(values) - {f.name for f in self.fields}
        if missing or extra:
            raise LocalProtocolError(f"{self.name}: missing {missing}, unknown {sorted(extra)}")
        if len(items) > self.max_repeat:
            raise LocalProtocolError(f"{self.name}: {len(items)} items, at most {self.max_repeat}")
        clean = True
        fixed = []
        for f in self.fields:
            v = values[f.name]
            f.check(v)
            if avoid:
                c = f.clean(v)
                clean = clean and c is not None
                v = v if c is None else c
            fixed.append(v)
        data = self._struct.pack(*fixed)
        for item in items:
            if len(item) != len(self.repeat):
                raise LocalProtocolError(
                    f"{self.name}: item {item!r} needs {len(self.repeat)} values")
            row = []
            for f, v in zip(self.repeat, item, strict=True):
                f.check(v)
                if avoid:
                    c = f.clean(v)
                    clean = clean and c is not None
                    v = v if c is None else c
                row.append(v)
            data += self._group.pack(*row)
        return data, clean and ESC not in data

    def frame(self, values: Mapping[str, int | bytes] | None = None,
              items: Sequence[Sequence[int | bytes]] = (), seq: int = 0) -> Frame:
        """A frame of this message (no nudging)."""
        return Frame(int(self.port), seq, self.opcode, self.pack(values, items)[0])

    # -- decode ----------------------------------------------------------------------------
    def unpack(self, data: bytes) -> Message:
        if len(data) not in self.lengths():
            raise BadLengthError(
                f"{self.name}: {len(data)} data bytes, layout allows {_describe(self.lengths())}")
        n = self.fixed_length
        values = self._struct.unpack_from(data)
        g = self.group_length
        items = tuple(self._group.unpack_from(data, off) for off in range(n, len(data), g)) \
            if g else ()
        return Message(self, tuple(values), items)


def _describe(r: range) -> str:
    return str(r.start) if len(r) == 1 else f"{r.start}..{r[-1]} step {r.step}"


@dataclass(frozen=True)
class Message:
    """A decoded message: its spec, fixed values in layout order, and the
    repeated items (tuples in group order)."""

    spec: MessageSpec
    values: tuple[int | bytes, ...]
    items: tuple[tuple[int | bytes, ...], ...] = ()

    @property
    def name(self) -> str:
        return self.spec.name

    def __repr__(self) -> str:
        fields = " ".join(f"{k}={v!r}" for k, v in self.asdict().items())
        items = f" items={list(self.items)!r}" if self.items else ""
        return f"Message({self.name}{' ' if fields else ''}{fields}{items})"

    def __getitem__(self, name: str) -> int:
        v = self.values[self.spec.index(name)]
        assert isinstance(v, int)
        return v

    def asdict(self) -> dict[str, int | bytes]:
        return {f.name: v for f, v in zip(self.spec.fields, self.values, strict=True)}


# -- the table ---------------------------------------------------------------------------------

C2B, B2C = Direction.TO_BASE, Direction.FROM_BASE
N = Nudge


def _u8(name: str, doc: str = "", nudge: Nudge = N.NEVER) -> Field:
    return Field(name, "u8", doc, nudge)


def _u16(name: str, doc: str = "", nudge: Nudge = N.NEVER) -> Field:
    return Field(name, "u16", doc, nudge)


def _u32(name: str, doc: str = "", nudge: Nudge = N.NEVER) -> Field:
    return Field(name, "u32", doc, nudge)


def _i32(name: str, doc: str = "", nudge: Nudge = N.NEVER) -> Field:
    return Field(name, "i32", doc, nudge)


_TS = _u32("timestamp", "ms since power-on (clients ignore it)", N.FORWARD)
_RETVAL = _u32("retval", "0 (clients ignore it)", N.FREE)
_AXIS = _u8("axis", "0 = translation, 1 = rotation")

TABLE: tuple[MessageSpec, ...] = (
    # SYS ---------------------------------------------------------------------------------------
    MessageSpec("SYS_STATUS_REQ", Port.SYS, 1, C2B, (),
                "Ask for battery voltage and brake state.",
                "Replies SYS_STATUS."),
    MessageSpec("SYS_STATUS", Port.SYS, 1, B2C,
                (_TS, _u32("voltage", "volts x 100", N.NEAR),
                 _u8("brake", "1 = brake engaged (motors off), 0 = released")),
                "Status reply; clients need LEN >= 9.",
                "Sent only in reply to SYS_STATUS_REQ."),
    MessageSpec("SYS_LCD_DUMP", Port.SYS, 0, B2C,
                (_TS, _u8("row"), _u8("nbytes", "40"),
                 Field("bitmap", "bytes", "one row of pixels", size=40)),
                "B21 LCD bitmap rows (320x240 mono, 40 bytes a row). Not on a Magellan.",
                "Never sent."),
    # MOT ---------------------------------------------------------------------------------------
    MessageSpec("MOT_GET_SYSTEM", Port.MOT, 0, C2B, (_AXIS,),
                "Listed in CARMEN's note; no client uses it.", "Accepted, ignored."),
    MessageSpec("MOT_GET_MODEL", Port.MOT, 1, C2B, (_AXIS,),
                "Listed in CARMEN's note; no client uses it.", "Accepted, ignored."),
    MessageSpec("MOT_GET_TARGET", Port.MOT, 2, C2B, (_AXIS,),
                "Listed in CARMEN's note; no client uses it.", "Accepted, ignored."),
    MessageSpec("MOT_AXIS_SET_DIR", Port.MOT, 7, C2B,
                (_AXIS, _u32("velocity", "speed magnitude, odometry units/s"),
                 _u32("accel", "units/s^2"), _u32("torque", "unitless limit"),
                 _u8("direction", "1 = positive (forward / counter-clockwise), 0 = negative")),
                "Velocity control of one axis; clients send axis 0 then axis 1 back to back.",
                "Sets the axis target (speed x direction) and ramp rate; feeds the watchdog."),
    MessageSpec("MOT_AXIS_SET_POS", Port.MOT, 8, C2B,
                (_AXIS, _u32("velocity", "units/s"), _u32("accel", "units/s^2"),
                 _u32("torque"), _i32("position", "target position, odometry units")),
                "Position move (CARMEN sends position 0, velocity 0 as a 'reset').",
                "Moves the axis to the absolute position at up to velocity; velocity 0 stops it."),
    MessageSpec("MOT_GET_MODE", Port.MOT, 9, C2B, (_AXIS,),
                "Listed in CARMEN's note; no client uses it.", "Accepted, ignored."),
    MessageSpec("MOT_SET_DEFAULTS", Port.MOT, 10, C2B, (),
                "Reset motion parameters (sent at open, first subscribe and close).",
                "Both axes ramp to zero at the default acceleration."),
    MessageSpec("MOT_BRAKE_SET", Port.MOT, 11, C2B, (),
                "Engage the brake / motors off.", "Holds both axes at zero; clears the targets."),
    MessageSpec("MOT_BRAKE_RELEASE", Port.MOT, 12, C2B, (),
                "Release the brake / motors on.", "Axes follow their targets again."),
    MessageSpec("MOT_SYSTEM_REPORT", Port.MOT, 33, B2C,
                (_RETVAL, _TS, _AXIS,
                 _i32("position", "running total, odometry units (wraps at 32 bits)", N.NEAR),
                 _i32("velocity", "current speed, units/s", N.NEAR),
                 _u32("accel", "current ramp rate (clients ignore it)", N.FREE),
                 _u32("torque", "current torque limit (clients ignore it)", N.FREE)),
                "Odometry of one axis (frame 34 bytes).",
                "Two frames per period, axis 0 first, while reports are requested."),
    MessageSpec("MOT_SYSTEM_REPORT_REQ", Port.MOT, 34, C2B,
                (_u32("period", "µs between reports; 0 stops them"),
                 _u32("mask", "axis bits (1 << axis); everyone uses 3")),
                "Start (or stop) periodic odometry reports.",
                "Period clamped to >= 10 ms; period 0 or mask 0 stops the reports."),
    # JSTK --------------------------------------------------------------------------------------
    MessageSpec("JSTK_GET_STATE", Port.JSTK, 0, C2B, (),
                "Ask for the on-board joystick (B21).",
                "Silent by default (a Magellan has none); with joystick replies on, JSTK_STATE."),
    MessageSpec("JSTK_STATE", Port.JSTK, 0, B2C,
                (_TS, _i32("x", "", N.NEAR), _i32("y", "", N.NEAR),
                 _u8("buttons", "bit 0 = hold-to-drive")),
                "Joystick state (Player needs LEN >= 13).", "x = y = buttons = 0."),
    # SONAR -------------------------------------------------------------------------------------
    MessageSpec("SONAR_RUN", Port.SONAR, 0, C2B,
                (_u32("echo_delay", "µs to listen for an echo (30000)"),
                 _u32("ping_delay", "µs after an echo before the next ping (0 or 1250)"),
                 _u32("set_delay", "µs between full sweeps (0)"),
                 _u8("mode", "2 = on, 0 = off")),
                "Start or stop the sonar sweep.",
                "One ping slot = echo + ping delay; one SONAR_REPORT per slot with the "
                "transducer just fired; all zeros / mode 0 stops."),
    MessageSpec("SONAR_DIO_OFF_MISTAKE", Port.SONAR, 0, C2B,
                (_u32("period", "0"),),
                "CARMEN's and RHD's 'digital I/O off': a DIO_REPORTS_REQ sent on the sonar port.",
                "Accepted and ignored (sonar keeps its state)."),
    MessageSpec("SONAR_GET_UPDATE", Port.SONAR, 1, C2B, (_u32("arg", "1, or a timestamp"),),
                "Ask for an immediate report.",
                "Replies one SONAR_REPORT with the newest range of every transducer."),
    MessageSpec("SONAR_REPORT", Port.SONAR, 2, B2C, (_RETVAL, _TS),
                "Sonar ranges: 3 bytes per reading.",
                "One per ping slot while running; each id at most once; never more than 16.",
                repeat=(_u8("sonar_id", "bank x 16 + index: 0-7, 16-23 on a Magellan Pro"),
                        _u16("range", "raw units (1475 per metre); 32766 = no echo", N.NEAR)),
                max_repeat=16, repeat_name="reading"),
    # DIO ---------------------------------------------------------------------------------------
    MessageSpec("DIO_REPORTS_REQ", Port.DIO, 0, C2B, (_u32("period", "µs; 0 = off (100000)"),),
                "Enable bumper (digital I/O) event reports.",
                "Replies DIO_ACK; then reports each change, at most one burst per period."),
    MessageSpec("DIO_ACK", Port.DIO, 0, B2C, (_RETVAL, _TS),
                "Acknowledges DIO_REPORTS_REQ (per CARMEN's note).", "Sent once per request."),
    MessageSpec("DIO_REPORT", Port.DIO, 1, B2C,
                (_TS, _u8("address", "0x40, 0x41 (bit style) or 0x40+panel (addr style)"),
                 _u8("offset", "0"), _u8("state", "pressed bits", N.BITS)),
                "A bumper change; clients read offset and state as one u16.",
                "Sent on each change while reports are on; state 0 = released."),
    MessageSpec("DIO_GET_UPDATE", Port.DIO, 2, C2B, (_u32("arg"),),
                "Ask for the current inputs.", "Replies DIO_UPDATE_COUNT then one DIO_UPDATE "
                "per bumper address."),
    MessageSpec("DIO_UPDATE_COUNT", Port.DIO, 2, B2C,
                (_RETVAL, _TS, _u32("count", "DIO_UPDATE frames that follow")),
                "Reply to DIO_GET_UPDATE.", "count = bumper addresses."),
    MessageSpec("DIO_UPDATE", Port.DIO, 3, B2C,
                (_TS, _u8("address"), _u8("offset"), _u8("state", "pressed bits", N.BITS)),
                "Current state of one address (same layout as DIO_REPORT).",
                "After DIO_UPDATE_COUNT."),
    MessageSpec("DIO_SET", Port.DIO, 4, C2B,
                (_u8("address"), _u8("offset"), _u8("state"), _u8("mask")),
                "Set digital outputs.", "Replies DIO_SET_ACK (a Magellan drives no outputs)."),
    MessageSpec("DIO_SET_ACK", Port.DIO, 4, B2C, (_RETVAL, _TS),
                "Acknowledges DIO_SET.", "Sent once per DIO_SET."),
    # IR ----------------------------------------------------------------------------------------
    MessageSpec("IR_RUN", Port.IR, 0, C2B,
                (_u32("p0"), _u32("p1"), _u32("p2"), _u32("p3"), _u32("p4"),
                 _u8("mode", "2 = on")),
                "Start (0, 70, 10, 20, 150, mode 2) or stop (all zeros) the IR; "
                "the fields' meaning is unknown.",
                "Mode non-zero starts IR_REPORT every 100 ms; zero stops it."),
    MessageSpec("IR_REPORT", Port.IR, 1, B2C,
                (_u8("banks", "number of 13-byte bank blocks that follow"), _TS),
                "IR readings: bank b, sensor j is the byte at data offset 5 + 13 b + j.",
                "2 banks x 8 sensors (Magellan Pro); the testbed has no IR model, so readings "
                "are 0.",
                repeat=(Field("readings", "bytes", "8-bit readings, unused tail zero", N.NEAR,
                              size=13),),
                max_repeat=14, repeat_name="bank"),
)

BY_NAME: dict[str, MessageSpec] = {m.name: m for m in TABLE}
_BY_KEY: dict[tuple[Direction, int, int], list[MessageSpec]] = {}
for _m in TABLE:
    _BY_KEY.setdefault((_m.direction, int(_m.port), _m.opcode), []).append(_m)


def _check_table() -> None:
    if len(BY_NAME) != len(TABLE):
        raise LocalProtocolError("message names must be unique")
    for specs in _BY_KEY.values():
        seen: set[int] = set()
        for s in specs:
            lens = set(s.lengths())
            if lens & seen:
                raise LocalProtocolError(f"{s.name}: length overlaps a message of the same key")
            seen |= lens
        for s in specs:
            if ESC in (s.port, s.opcode) or any(n == ESC for n in s.lengths()):
                raise LocalProtocolError(f"{s.name}: port, opcode or a length is 0x1B")


_check_table()


def spec(name: str) -> MessageSpec:
    try:
        return BY_NAME[name]
    except KeyError:
        raise LocalProtocolError(f"no message named {name!r}") from None


def specs_for(direction: Direction, port: int, opcode: int) -> list[MessageSpec]:
    return _BY_KEY.get((direction, port, opcode), [])


def decode(frame: Frame, direction: Direction) -> Message:
    """Frame -> Message. Raises ``UnknownMessageError`` or ``BadLengthError``
    (both ``RemoteProtocolError``)."""
    candidates = specs_for(direction, frame.port, frame.opcode)
    if not candidates:
        raise UnknownMessageError(
            f"no {direction.value} message on port {frame.port} opcode {frame.opcode}")
    for s in candidates:
        if len(frame.data) in s.lengths():
            return s.unpack(frame.data)
    names = ", ".join(f"{s.name} ({_describe(s.lengths())})" for s in candidates)
    raise BadLengthError(f"port {frame.port} opcode {frame.opcode}: {len(frame.data)} data "
                         f"bytes fit none of {names}")
