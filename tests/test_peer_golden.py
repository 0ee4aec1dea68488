"""The golden datagrams of docs/protocol.md: decoded here, and re-encoded byte for byte."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hivemind.peer import (
    Malformed,
    PeerConfig,
    PeerCore,
    make_schema,
    raw_bytes,
    role_function,
    small_int,
)
from hivemind.peer.catalog import FIND_GREEN, landmark_pair, peer_comm_77
from hivemind.peer.wire import Header, Tagger, build, decode_body, encode_body, parse

DOC = Path(__file__).resolve().parent.parent / "docs" / "protocol.md"


def golden() -> dict[str, list[bytes]]:
    blocks = re.findall(r"```hex (\w+)\n(.*?)```", DOC.read_text(), re.S)
    return {name: [bytes.fromhex(line) for line in body.split()] for name, body in blocks}


SCHEMA77 = peer_comm_77(1).schema
G2_VALUES = {
    "role_bindings": None,
    "searched": (0b10, 0b100) + (0,) * 9,
    "self_know_location": 1 << 3,
    "role_locations": tuple(landmark_pair(4, 5) if r == 3 else None for r in range(32)),
    "source_node": 4,
    "dest_node": 5,
    "base_x": 12345,
    "base_y": -678,
}


def test_doc_has_all_goldens() -> None:
    assert sorted(golden()) == ["g1", "g2", "g3", "g4", "g5"]


def test_schema_ids_in_doc() -> None:
    text = DOC.read_text()
    assert f"{SCHEMA77.schema_id:#010x}" in text
    assert SCHEMA77.signature in text
    assert peer_comm_77(0).schema.schema_id == SCHEMA77.schema_id


def test_g1() -> None:
    (data,) = golden()["g1"]
    schema = make_schema(["max"], [small_int("count")])
    assert schema.schema_id == 0xC013695F
    h, payload = parse(data, None)
    assert h == Header(3, 0x01020304, 5, 0, 1, 0xC013695F, False)
    assert decode_body(payload, schema.decls) == ({}, [7])
    # every bit is covered by the CRC: one flipped is dropped, never believed
    for i in range(len(data)):
        for bit in range(8):
            flipped = data[:i] + bytes([data[i] ^ (1 << bit)]) + data[i + 1 :]
            with pytest.raises(Malformed):
                parse(flipped, None)
    body = encode_body([], [7], schema.decls)
    assert build(body, sender=3, incarnation=0x01020304, sequence=5, schema_id=h.schema_id) == [
        data
    ]


def test_g2_tagged_robot() -> None:
    (data,) = golden()["g2"]
    tagger = Tagger(b"team-secret")
    h, payload = parse(data, tagger)
    assert h == Header(1, 0xCAFEF00D, 42, 0, 1, SCHEMA77.schema_id, True)
    tfa, values = decode_body(payload, SCHEMA77.decls)
    assert tfa == {0: 3, 2: 12}
    assert dict(zip([d.name for d in SCHEMA77.decls], values, strict=True)) == G2_VALUES
    # a wrong key or a flipped bit fails the tag
    with pytest.raises(Exception, match="bad_tag"):
        parse(data, Tagger(b"other"))
    with pytest.raises(Exception, match="bad_tag"):
        parse(data[:30] + bytes([data[30] ^ 1]) + data[31:], tagger)
    body = encode_body([(0, 3), (2, 12)], values, SCHEMA77.decls)
    out = build(
        body,
        sender=1,
        incarnation=0xCAFEF00D,
        sequence=42,
        schema_id=SCHEMA77.schema_id,
        tagger=tagger,
    )
    assert out == [data]


def test_g3_console_bindings_reach_a_robot() -> None:
    (data,) = golden()["g3"]
    h, payload = parse(data, None)
    assert (h.sender, h.incarnation, h.sequence) == (0, 1, 0)
    tfa, values = decode_body(payload, SCHEMA77.decls)
    assert tfa == {1: 5}
    assert values == [FIND_GREEN] + [None] * 7
    robot = PeerCore(SCHEMA77, PeerConfig(robot_id=1), incarnation=9, now=0.0)
    assert robot.receive(data, 0.1) is None
    assert robot.joint("role_bindings") == FIND_GREEN
    assert robot.hears_me(0)


def test_g4_fragments_reassemble_in_any_order() -> None:
    frames = golden()["g4"]
    schema = make_schema(["no_op"], [raw_bytes("blob", max_len=100)])
    assert schema.schema_id == 0x03CB12B4
    blob = b"0123456789abcdefghijklmnopqrstuvwxyz"
    body = encode_body([], [blob], schema.decls)
    framing = {"sender": 2, "incarnation": 7, "sequence": 1, "max_datagram": 40}
    assert build(body, schema_id=schema.schema_id, **framing) == frames
    for order in ([0, 1, 2], [2, 0, 1], [1, 2, 0]):
        core = PeerCore(schema, PeerConfig(robot_id=1), incarnation=1, now=0.0)
        for i in order:
            assert core.receive(frames[i], 0.0) is None
        assert core.storage("blob")[2] == blob
        assert core.stats.accepted == 1


def test_g5_floats_are_big_endian_binary32() -> None:
    (data,) = golden()["g5"]
    schema = make_schema(["no_op"], [role_function("speed", numeric="float")])
    assert schema.schema_id == 0xC8B87024
    h, payload = parse(data, None)
    tfa, (value,) = decode_body(payload, schema.decls)
    assert tfa == {} and value[0] == 1.5 and value[5] == -0.25
    assert all(v is None for r, v in enumerate(value) if r not in (0, 5))
    body = encode_body([], [value], schema.decls)
    assert build(body, sender=4, incarnation=16, sequence=2, schema_id=schema.schema_id) == [
        data
    ]
