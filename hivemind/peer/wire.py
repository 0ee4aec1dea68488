"""The datagram format (version 2). ``docs/protocol.md`` is the normative text.

A datagram is a 22-byte header, a payload (one fragment of the *body*) and a check: an
8-byte tag when the team uses a key, else a 4-byte CRC-32::

    offset size field
    0      2    magic "HM" (0x48 0x4D)
    2      1    version (2)
    3      1    flags: exactly one of bit 0 (a tag follows) and bit 1 (a CRC follows)
    4      2    sender robot id (console = 0)
    6      4    incarnation (ordered: a robot's next boot has a larger one)
    10     4    sequence number (0, 1, 2, ... per incarnation, +1 per period it sends)
    14     1    fragment index (0-based)
    15     1    fragment count (>= 1)
    16     4    schema id
    20     2    payload length L
    22     L    payload: bytes [index*chunk, ...) of the body
    22+L   8    tag = HMAC-SHA256(team key, bytes 0 .. 22+L)[:8]   (flag bit 0)
    22+L   4    crc = CRC-32 (zlib.crc32) of bytes 0 .. 22+L          (flag bit 1)

All integers are big-endian. The body is the TFA block followed by the value
block; see ``encode_body``. This module is pure: bytes in, bytes out.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from hivemind.peer.errors import Drop, Malformed, PeerMisuse
from hivemind.peer.kinds import Kind, ValueDecl, read_int32, read_varint, write_varint

MAGIC = b"HM"
VERSION = 2
FLAG_TAG = 0x01
FLAG_CRC = 0x02
HEADER = struct.Struct(">2sBBHIIBBIH")
HEADER_LEN = HEADER.size  # 22
TAG_LEN = 8
CRC_LEN = 4
_CRC = struct.Struct(">I")
MAX_DATAGRAM = 1024  # the seed's UDP buffer: header + payload + tag
MAX_FRAGMENTS = 255
TFA_TICK = 0.1  # seconds per unit of a TFA age
TFA_MAX = 255  # an age of 255 means "25.5 s or more"


class Header(NamedTuple):  # a tuple: made for every datagram heard, at a third of the cost
    sender: int
    incarnation: int
    sequence: int
    frag_index: int
    frag_count: int
    schema_id: int
    tagged: bool


class Tagger:
    """Truncated HMAC-SHA256 under the team key (the keyed state is computed once)."""

    def __init__(self, key: bytes) -> None:
        if not key:
            raise PeerMisuse("an empty team key is no key; pass None")
        self._base = hmac.new(key, digestmod=hashlib.sha256)

    def tag(self, message: bytes) -> bytes:
        h = self._base.copy()
        h.update(message)
        return h.digest()[:TAG_LEN]

    def verify(self, message: bytes, tag: bytes) -> bool:
        return hmac.compare_digest(self.tag(message), tag)


def parse(data: bytes, tagger: Tagger | None) -> tuple[Header, bytes]:
    """Check a datagram's framing and its check (tag or CRC) and split it; raises
    ``Malformed``. Without a key a tag cannot be checked: it is skipped (docs/protocol.md)."""
    n = len(data)
    if n < HEADER_LEN:
        raise Malformed(Drop.SHORT, f"{n} bytes")
    if n > MAX_DATAGRAM:
        raise Malformed(Drop.TOO_LONG, f"{n} bytes")
    magic, version, flags, sender, inc, seq, idx, count, schema_id, length = HEADER.unpack_from(
        data
    )
    if magic != MAGIC:
        raise Malformed(Drop.BAD_MAGIC)
    if version != VERSION:
        raise Malformed(Drop.BAD_VERSION, f"version {version}")
    if flags not in (FLAG_TAG, FLAG_CRC):
        raise Malformed(Drop.BAD_FLAGS, f"flags {flags:#x}")
    tagged = flags == FLAG_TAG
    end = HEADER_LEN + length
    if end + (TAG_LEN if tagged else CRC_LEN) != n:
        raise Malformed(Drop.BAD_LENGTH, f"length field {length}, datagram {n} bytes")
    if not tagged and _CRC.unpack_from(data, end)[0] != zlib.crc32(data[:end]):
        raise Malformed(Drop.BAD_CRC)
    if tagger is not None:
        if not tagged:
            raise Malformed(Drop.MISSING_TAG)
        if not tagger.verify(data[:end], data[end:]):
            raise Malformed(Drop.BAD_TAG)
    if count == 0 or idx >= count:
        raise Malformed(Drop.BAD_FRAGMENT, f"fragment {idx} of {count}")
    return Header(sender, inc, seq, idx, count, schema_id, tagged), data[HEADER_LEN:end]


def peek_sender(data: bytes) -> int | None:
    """The sender id of something that looks like a datagram (for relays and taps)."""
    if len(data) >= HEADER_LEN and data[:2] == MAGIC and data[2] == VERSION:
        return int.from_bytes(data[4:6], "big")
    return None


def chunk_size(max_datagram: int, tagged: bool) -> int:
    size = max_datagram - HEADER_LEN - (TAG_LEN if tagged else CRC_LEN)
    if size < 1:
        raise PeerMisuse(f"max_datagram {max_datagram} leaves no room for a payload")
    return size


def build(
    body: bytes,
    *,
    sender: int,
    incarnation: int,
    sequence: int,
    schema_id: int,
    tagger: Tagger | None = None,
    max_datagram: int = MAX_DATAGRAM,
) -> list[bytes]:
    """Frame a body as one datagram, or as fragments when it does not fit."""
    size = chunk_size(max_datagram, tagger is not None)
    chunks = [body[i : i + size] for i in range(0, len(body), size)] or [b""]
    if len(chunks) > MAX_FRAGMENTS:
        raise PeerMisuse(f"{len(body)} bytes of shared state need more than 255 fragments")
    flags = FLAG_TAG if tagger is not None else FLAG_CRC
    out = []
    for idx, chunk in enumerate(chunks):
        head = HEADER.pack(
            MAGIC,
            VERSION,
            flags,
            sender,
            incarnation,
            sequence,
            idx,
            len(chunks),
            schema_id,
            len(chunk),
        )
        frame = head + chunk
        check = tagger.tag(frame) if tagger is not None else _CRC.pack(zlib.crc32(frame))
        out.append(frame + check)
    return out


# ---------------------------------------------------------------- body


def encode_body(
    tfa: Sequence[tuple[int, int]], values: Sequence[Any], decls: Sequence[ValueDecl]
) -> bytes:
    """TFA block then value block.

    TFA block: varint k, then k pairs (varint teammate id, u8 age in 0.1 s).
    Value block: a presence bitmap of ceil(V/8) bytes (value i is bit i % 8 of
    byte i // 8, least significant bit first), then each present value in
    schema order. A value is absent when it is invalid (the seed's ``#f``).
    """
    out = bytearray()
    write_varint(out, len(tfa))
    for robot, age in tfa:
        write_varint(out, robot)
        out.append(age)
    bitmap = bytearray((len(decls) + 7) // 8)
    present = bytearray()
    for i, (decl, value) in enumerate(zip(decls, values, strict=True)):
        if decl.is_invalid(value):
            continue
        bitmap[i >> 3] |= 1 << (i & 7)
        decl.encode(value, present)
    out += bitmap
    out += present
    return bytes(out)


@dataclass(frozen=True)
class DecodedBlock:
    """A value block and what it decoded to: each value's bytes ``[starts[i], ends[i])`` of
    ``block`` (empty when absent). Decoding is a pure function of the bytes, so the next
    block from the same sender reuses every value whose bytes have not moved or changed."""

    block: bytes
    values: list[Any]
    starts: list[int]
    ends: list[int]


def decode_body(body: bytes, decls: Sequence[ValueDecl]) -> tuple[dict[int, int], list[Any]]:
    """Inverse of ``encode_body``: ({teammate: age}, values with ``decl.invalid`` if absent)."""
    tfa, pos = decode_tfa(body)
    return tfa, decode_values(body[pos:], decls).values


def decode_tfa(body: bytes) -> tuple[dict[int, int], int]:
    """The TFA block at the start of ``body``: ({teammate: age}, where the values start)."""
    end = len(body)
    if end and body[0] < 0x80:  # fewer than 128 teammates heard: read_varint, inlined
        k, pos = body[0], 1
    else:
        k, pos = read_varint(body, 0, end)
    if 2 * k > end - pos:
        raise Malformed(Drop.MALFORMED, f"absurd TFA count {k}")
    ids = body[pos : pos + 2 * k : 2]
    if k == 0 or max(ids) < 0x80:  # ids under 128 take one byte each: C speed
        tfa = dict(zip(ids, body[pos + 1 : pos + 2 * k : 2], strict=True))
        return tfa, pos + 2 * k
    tfa = {}
    for _ in range(k):
        robot, pos = read_varint(body, pos, end)
        if pos >= end:
            raise Malformed(Drop.MALFORMED, "truncated TFA block")
        tfa[robot] = body[pos]
        pos += 1
    return tfa, pos


def decode_values(block: bytes, decls: Sequence[ValueDecl],
                  previous: DecodedBlock | None = None) -> DecodedBlock:
    """The value block (presence bitmap, then the present values). With ``previous`` (the
    sender's last block), a value whose bytes sit where they sat and read the same is taken
    from it rather than decoded again: a robot's values mostly repeat period to period.
    (A small integer is cheaper to read than to compare: it is always read.)"""
    end = len(block)
    count = len(decls)
    nbytes = (count + 7) // 8
    if nbytes > end:
        raise Malformed(Drop.MALFORMED, "truncated presence bitmap")
    bitmap = block[:nbytes]
    if count & 7 and bitmap[-1] >> (count & 7):
        raise Malformed(Drop.MALFORMED, "presence bit set for a value beyond the schema")
    pos = nbytes
    values: list[Any] = [None] * count
    starts = [0] * count
    ends = [0] * count
    small = Kind.SMALL_INT
    for i, decl in enumerate(decls):
        starts[i] = pos
        if not bitmap[i >> 3] >> (i & 7) & 1:
            values[i] = decl.invalid
        elif decl.kind is small:
            if pos < end and (z := block[pos]) < 0x80:
                values[i] = (z >> 1) ^ -(z & 1)  # unzigzag
                pos += 1
            else:
                values[i], pos = read_int32(block, pos, end, decl.name)
        elif previous is not None and previous.starts[i] == pos < (stop := previous.ends[i]) \
                and block[pos:stop] == previous.block[pos:stop]:
            values[i] = previous.values[i]  # the same bytes where they were: the same value
            pos = stop
        else:
            values[i], pos = decl.decode(block, pos, end)
        ends[i] = pos
    if pos != end:
        raise Malformed(Drop.MALFORMED, f"{end - pos} trailing bytes")
    return DecodedBlock(block, values, starts, ends)


def tfa_age(seconds: float) -> int:
    """Whole tenths of a second, counted on whole milliseconds (so 0.3 s is 3, not the 2 of
    ``floor(0.3 / 0.1)`` in floating point); 255 for 25.5 s or more."""
    return min(TFA_MAX, max(0, round(seconds * 1000) // 100))
