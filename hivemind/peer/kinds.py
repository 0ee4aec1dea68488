"""The kinds of shared value and their wire encodings.

Every shared value (a *peerval* of the seed's ``define-default-peer``) has a
kind. The kind fixes three things: the Python type of the value, how it is
checked when the local program sets it, and its encoding in a datagram. All
encodings are self-delimiting given the declaration, so a receiver that shares
the schema walks the value block without per-value lengths.

=================  ===========================  ===========================================
kind               Python value                 encoding
=================  ===========================  ===========================================
role_predicate     int, bit r = role r (32)     u32 big-endian
role_function      32-tuple of number | None    u32 mask of roles with a value, then one
                                                number per set bit, lowest role first:
                                                f32 big-endian (numeric="float") or
                                                zigzag varint int32 (numeric="int")
landmark_set       int, bit i = landmark i      ceil(n/8) bytes, big-endian unsigned
corridor_matrix    n-tuple of row ints,         ceil(n*n/8) bytes, big-endian unsigned of
                   row i bit j = corridor i-j   sum(row[i] << (i*n))
small_int          int32                        zigzag varint
bindings           tuple of (word, roleset)     varint count, then per entry: varint byte
                                                length, UTF-8 word, u32 roleset
bytes              bytes (<= max_len)           varint length, the bytes
=================  ===========================  ===========================================

Varints are unsigned LEB128 (7 bits per byte, least significant group first,
high bit = more), at most 5 bytes. Zigzag maps n to ``(n << 1) ^ (n >> 31)``.

``canonical(value)`` returns what a receiver will decode (for instance f32
rounding), so a robot's own slot holds exactly what its teammates hold.
"""

from __future__ import annotations

import enum
import functools
import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hivemind.peer.errors import Drop, Malformed, PeerMisuse

ROLES = 32
"""Number of indexical roles; role predicates and functions have one bit/slot each."""

_U32 = struct.Struct(">I")
_INT32_MIN = -(1 << 31)
_INT32_MAX = (1 << 31) - 1
_F32_MAX = 3.4028234663852886e38


class Kind(enum.Enum):
    ROLE_PREDICATE = "role_predicate"
    ROLE_FUNCTION = "role_function"
    LANDMARK_SET = "landmark_set"
    CORRIDOR_MATRIX = "corridor_matrix"
    SMALL_INT = "small_int"
    BINDINGS = "bindings"
    BYTES = "bytes"


# ---------------------------------------------------------------- varints


def write_varint(out: bytearray, n: int) -> None:
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)


def read_varint(buf: bytes, pos: int, end: int) -> tuple[int, int]:
    if pos < end and buf[pos] < 0x80:  # most numbers on the wire fit one byte
        return buf[pos], pos + 1
    result = 0
    shift = 0
    while True:
        if pos >= end:
            raise Malformed(Drop.MALFORMED, "truncated varint")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            if b == 0 and shift:  # 0x80 0x00 for 0: one number, one encoding
                raise Malformed(Drop.MALFORMED, "non-minimal varint")
            return result, pos
        shift += 7
        if shift >= 35:
            raise Malformed(Drop.MALFORMED, "varint longer than 5 bytes")


def read_int32(buf: bytes, pos: int, end: int, what: str = "integer") -> tuple[int, int]:
    """A zigzag varint that must fit 32 bits, and where the next value starts."""
    z, pos = read_varint(buf, pos, end)
    if z > 0xFFFFFFFF:
        raise Malformed(Drop.MALFORMED, f"{what}: integer beyond int32")
    return unzigzag(z), pos


def zigzag(n: int) -> int:
    return (n << 1) ^ (n >> 31)


def unzigzag(z: int) -> int:
    return (z >> 1) ^ -(z & 1)


def _need(pos: int, size: int, end: int) -> None:
    if pos + size > end:
        raise Malformed(Drop.MALFORMED, "value runs past the end of the datagram")


# ---------------------------------------------------------------- declarations


@dataclass(frozen=True)
class ValueDecl:
    """One shared value: its name, kind and kind parameters.

    ``invalid`` is the storage vector's "nogood" value (the seed's ``#f``):
    slots holding it are ignored by aggregation, and a sender whose local value
    is invalid sends nothing for it (its presence bit is clear).
    """

    name: str
    kind: Kind
    landmarks: int = 0
    numeric: str = "float"
    max_len: int = 900
    invalid: Any = None

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise PeerMisuse("a shared value needs a name")
        landmarked = self.kind in (Kind.LANDMARK_SET, Kind.CORRIDOR_MATRIX)
        if landmarked and not 1 <= self.landmarks <= 256:
            raise PeerMisuse(f"{self.name}: landmarks must be 1..256, got {self.landmarks}")
        if self.kind is Kind.ROLE_FUNCTION and self.numeric not in ("float", "int"):
            raise PeerMisuse(f"{self.name}: numeric must be 'float' or 'int'")
        if self.kind is Kind.BYTES and not 0 <= self.max_len <= 65535:
            raise PeerMisuse(f"{self.name}: max_len must be 0..65535")

    def signature(self) -> str:
        """The wire-relevant part of the declaration (feeds the schema id)."""
        k = self.kind
        name = str(k.value)
        if k in (Kind.LANDMARK_SET, Kind.CORRIDOR_MATRIX):
            return f"{name}/{self.landmarks}"
        if k is Kind.ROLE_FUNCTION:
            return f"{name}/{self.numeric}"
        if k is Kind.BYTES:
            return f"{name}/{self.max_len}"
        return name

    def is_invalid(self, value: Any) -> bool:
        return value is None or (self.invalid is not None and value == self.invalid)

    # ------------------------------------------------------------ local values

    def canonical(self, value: Any) -> Any:
        """Check a locally set value and return it as receivers will decode it."""
        if self.is_invalid(value):
            return self.invalid
        try:
            out = bytearray()
            self.encode(value, out)
            decoded, _ = self.decode(bytes(out), 0, len(out))
        except (TypeError, ValueError, OverflowError, struct.error, Malformed) as exc:
            raise PeerMisuse(f"{self.name}: bad {self.kind.value} value {value!r}: {exc}") from exc
        return decoded

    # ------------------------------------------------------------ encoding

    def encode(self, value: Any, out: bytearray) -> None:
        k = self.kind
        if k is Kind.ROLE_PREDICATE:
            out += _U32.pack(_check_bits(value, ROLES))
        elif k is Kind.ROLE_FUNCTION:
            _encode_role_function(value, self.numeric, out)
        elif k is Kind.LANDMARK_SET:
            n = self.landmarks
            out += _check_bits(value, n).to_bytes((n + 7) // 8, "big")
        elif k is Kind.CORRIDOR_MATRIX:
            n = self.landmarks
            rows = tuple(value)
            if len(rows) != n:
                raise ValueError(f"corridor matrix needs {n} rows, got {len(rows)}")
            packed = 0
            for i, row in enumerate(rows):
                packed |= _check_bits(row, n) << (i * n)
            out += packed.to_bytes((n * n + 7) // 8, "big")
        elif k is Kind.SMALL_INT:
            write_varint(out, zigzag(_check_int32(value)))
        elif k is Kind.BINDINGS:
            entries = list(value)
            write_varint(out, len(entries))
            for word, roles in entries:
                if not isinstance(word, str):
                    raise TypeError("binding words are strings")
                raw = word.encode("utf-8")
                write_varint(out, len(raw))
                out += raw
                out += _U32.pack(_check_bits(roles, ROLES))
        elif k is Kind.BYTES:
            if not isinstance(value, bytes | bytearray | memoryview):
                raise TypeError("bytes value must be bytes")
            raw = bytes(value)
            if len(raw) > self.max_len:
                raise ValueError(f"{len(raw)} bytes exceed max_len {self.max_len}")
            write_varint(out, len(raw))
            out += raw
        else:  # pragma: no cover - enum is closed
            raise AssertionError(k)

    def decode(self, buf: bytes, pos: int, end: int) -> tuple[Any, int]:
        k = self.kind
        if k is Kind.ROLE_PREDICATE:
            _need(pos, 4, end)
            return _U32.unpack_from(buf, pos)[0], pos + 4
        if k is Kind.ROLE_FUNCTION:
            return _decode_role_function(buf, pos, end, self.numeric)
        if k is Kind.LANDMARK_SET:
            n = self.landmarks
            size = (n + 7) // 8
            _need(pos, size, end)
            bits = int.from_bytes(buf[pos : pos + size], "big")
            if bits >> n:
                raise Malformed(Drop.MALFORMED, f"{self.name}: landmark bit >= {n} set")
            return bits, pos + size
        if k is Kind.CORRIDOR_MATRIX:
            n = self.landmarks
            size = (n * n + 7) // 8
            _need(pos, size, end)
            packed = int.from_bytes(buf[pos : pos + size], "big")
            if packed >> (n * n):
                raise Malformed(Drop.MALFORMED, f"{self.name}: matrix padding bits set")
            mask = (1 << n) - 1
            return tuple([(packed >> at) & mask for at in range(0, n * n, n)]), pos + size
        if k is Kind.SMALL_INT:
            return read_int32(buf, pos, end, self.name)
        if k is Kind.BINDINGS:
            count, pos = read_varint(buf, pos, end)
            if count > end - pos:  # every entry takes at least 5 bytes
                raise Malformed(Drop.MALFORMED, f"{self.name}: absurd binding count {count}")
            entries = []
            for _ in range(count):
                size, pos = read_varint(buf, pos, end)
                _need(pos, size + 4, end)
                try:
                    word = buf[pos : pos + size].decode("utf-8")
                except UnicodeDecodeError as exc:
                    raise Malformed(Drop.MALFORMED, f"{self.name}: word not UTF-8") from exc
                pos += size
                entries.append((word, _U32.unpack_from(buf, pos)[0]))
                pos += 4
            return tuple(entries), pos
        if k is Kind.BYTES:
            size, pos = read_varint(buf, pos, end)
            if size > self.max_len:
                raise Malformed(Drop.MALFORMED, f"{self.name}: {size} bytes > max_len")
            _need(pos, size, end)
            return bytes(buf[pos : pos + size]), pos + size
        raise AssertionError(k)  # pragma: no cover


def _check_bits(value: Any, n: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"bit vector must be an int, got {type(value).__name__}")
    if value < 0 or value >> n:
        raise ValueError(f"bit vector {value:#x} does not fit {n} bits")
    return value


def _check_int32(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"small_int must be an int, got {type(value).__name__}")
    if not _INT32_MIN <= value <= _INT32_MAX:
        raise ValueError(f"{value} is outside int32")
    return value


def _role_items(value: Any) -> list[tuple[int, Any]]:
    if isinstance(value, Mapping):
        items = sorted(value.items())
        for role, _ in items:
            if not (isinstance(role, int) and 0 <= role < ROLES):
                raise ValueError(f"role index {role!r} outside 0..{ROLES - 1}")
        return [(r, v) for r, v in items if v is not None]
    if isinstance(value, Sequence) and not isinstance(value, str | bytes):
        if len(value) != ROLES:
            raise ValueError(f"role function needs {ROLES} entries, got {len(value)}")
        return [(r, v) for r, v in enumerate(value) if v is not None]
    raise TypeError("role function must be a 32-sequence or a {role: number} mapping")


def _encode_role_function(value: Any, numeric: str, out: bytearray) -> None:
    items = _role_items(value)
    mask = 0
    for role, _ in items:
        mask |= 1 << role
    out += _U32.pack(mask)
    if numeric == "float":
        nums = []
        for _, v in items:
            f = float(v)
            if not math.isfinite(f) or abs(f) > _F32_MAX:
                raise ValueError(f"{v!r} is not a finite f32")
            nums.append(f)
        out += struct.pack(f">{len(nums)}f", *nums)
    else:
        for _, v in items:
            write_varint(out, zigzag(_check_int32(v)))


@functools.lru_cache(maxsize=4096)
def _roles_in(mask: int) -> tuple[int, ...]:
    """The roles a presence mask names, in order (masks repeat: a team's roles change slowly)."""
    return tuple(r for r in range(ROLES) if mask >> r & 1)


def _decode_role_function(buf: bytes, pos: int, end: int, numeric: str) -> tuple[Any, int]:
    _need(pos, 4, end)
    mask = _U32.unpack_from(buf, pos)[0]
    pos += 4
    out: list[Any] = [None] * ROLES
    roles = _roles_in(mask)
    if numeric == "float":
        _need(pos, 4 * len(roles), end)
        nums = struct.unpack_from(f">{len(roles)}f", buf, pos)
        for r, f in zip(roles, nums, strict=True):
            if not math.isfinite(f):
                raise Malformed(Drop.MALFORMED, "role function number is not finite")
            out[r] = f
        pos += 4 * len(roles)
    else:
        for r in roles:
            if pos < end and (z := buf[pos]) < 0x80:  # one byte, inlined: 32 a datagram
                out[r] = (z >> 1) ^ -(z & 1)  # unzigzag
                pos += 1
            else:
                out[r], pos = read_int32(buf, pos, end, "role function")
    return tuple(out), pos


# ---------------------------------------------------------------- constructors


def role_predicate(name: str, *, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.ROLE_PREDICATE, invalid=invalid)


def role_function(name: str, *, numeric: str = "float", invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.ROLE_FUNCTION, numeric=numeric, invalid=invalid)


def landmark_set(name: str, landmarks: int, *, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.LANDMARK_SET, landmarks=landmarks, invalid=invalid)


def corridor_matrix(name: str, landmarks: int, *, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.CORRIDOR_MATRIX, landmarks=landmarks, invalid=invalid)


def small_int(name: str, *, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.SMALL_INT, invalid=invalid)


def bindings(name: str, *, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.BINDINGS, invalid=invalid)


def raw_bytes(name: str, *, max_len: int = 900, invalid: Any = None) -> ValueDecl:
    return ValueDecl(name, Kind.BYTES, max_len=max_len, invalid=invalid)
