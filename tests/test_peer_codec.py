"""Value kinds and the body codec: round trips, canonical values, garbage handling."""

from __future__ import annotations

import contextlib
import math
import struct
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hivemind.peer import (
    ROLES,
    Malformed,
    PeerMisuse,
    ValueDecl,
    bindings,
    corridor_matrix,
    landmark_set,
    raw_bytes,
    role_function,
    role_predicate,
    small_int,
)
from hivemind.peer.kinds import read_varint, unzigzag, write_varint, zigzag
from hivemind.peer.wire import decode_body, decode_tfa, decode_values, encode_body, tfa_age

int32 = st.integers(-(1 << 31), (1 << 31) - 1)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


def value_for(decl: ValueDecl) -> st.SearchStrategy[Any]:
    k = decl.kind.value
    n = decl.landmarks
    if k == "role_predicate":
        return st.integers(0, (1 << ROLES) - 1)
    if k == "role_function":
        num = f32 if decl.numeric == "float" else int32
        return st.lists(st.one_of(st.none(), num), min_size=ROLES, max_size=ROLES).map(tuple)
    if k == "landmark_set":
        return st.integers(0, (1 << n) - 1)
    if k == "corridor_matrix":
        return st.lists(st.integers(0, (1 << n) - 1), min_size=n, max_size=n).map(tuple)
    if k == "small_int":
        return int32
    if k == "bindings":
        entry = st.tuples(st.text(max_size=8), st.integers(0, (1 << 32) - 1))
        return st.lists(entry, max_size=4).map(tuple)
    return st.binary(max_size=decl.max_len)


DECLS = [
    role_predicate("p"),
    role_function("ff"),
    role_function("fi", numeric="int"),
    landmark_set("l1", 1),
    landmark_set("l11", 11),
    landmark_set("l64", 64),
    corridor_matrix("m3", 3),
    corridor_matrix("m11", 11),
    small_int("i"),
    bindings("b"),
    raw_bytes("raw", max_len=50),
]


@pytest.mark.parametrize("decl", DECLS, ids=lambda d: d.name)
@given(data=st.data())
def test_round_trip(decl: ValueDecl, data: st.DataObject) -> None:
    value = data.draw(value_for(decl))
    out = bytearray()
    decl.encode(value, out)
    decoded, pos = decl.decode(bytes(out) + b"tail", 0, len(out))
    assert pos == len(out)
    assert decoded == value
    assert decl.canonical(value) == value


@given(st.integers(0, (1 << 35) - 1))
def test_varint(n: int) -> None:
    out = bytearray()
    write_varint(out, n)
    assert read_varint(bytes(out), 0, len(out)) == (n, len(out))


@given(int32)
def test_zigzag(n: int) -> None:
    assert 0 <= zigzag(n) < 1 << 32
    assert unzigzag(zigzag(n)) == n


def test_varint_limits() -> None:
    with pytest.raises(Malformed, match="longer than 5"):
        read_varint(b"\xff" * 6, 0, 6)
    with pytest.raises(Malformed, match="truncated"):
        read_varint(b"\x80", 0, 1)


def test_canonical_rounds_floats_to_f32() -> None:
    decl = role_function("size_of")
    value = decl.canonical({2: 0.1})
    assert value[2] == struct.unpack(">f", struct.pack(">f", 0.1))[0]
    assert value[0] is None and len(value) == ROLES


@pytest.mark.parametrize(
    ("decl", "bad"),
    [
        (role_predicate("p"), 1 << 32),
        (role_predicate("p"), -1),
        (role_predicate("p"), "x"),
        (role_predicate("p"), True),
        (role_function("f"), (1.0,) * 31),
        (role_function("f"), {40: 1.0}),
        (role_function("f"), {1: math.inf}),
        (role_function("f", numeric="int"), {1: 1.5}),
        (landmark_set("l", 11), 1 << 11),
        (corridor_matrix("m", 3), (0, 0)),
        (corridor_matrix("m", 3), (8, 0, 0)),
        (small_int("i"), 1 << 31),
        (small_int("i"), 1.0),
        (bindings("b"), ((1, 2),)),
        (raw_bytes("r", max_len=3), b"abcd"),
        (raw_bytes("r"), "text"),
    ],
)
def test_bad_local_values_are_misuse(decl: ValueDecl, bad: Any) -> None:
    with pytest.raises(PeerMisuse, match=decl.name):
        decl.canonical(bad)


def test_bad_declarations() -> None:
    with pytest.raises(PeerMisuse):
        landmark_set("l", 0)
    with pytest.raises(PeerMisuse):
        role_function("f", numeric="complex")
    with pytest.raises(PeerMisuse):
        ValueDecl("", role_predicate("x").kind)


def test_invalid_values_are_absent_on_the_wire() -> None:
    decls = [small_int("a", invalid=-1), small_int("b"), bindings("c")]
    body = encode_body([], [-1, None, ()], decls)
    assert body == b"\x00\x04\x00"  # no TFA; only value 2 present; empty bindings
    assert decode_body(body, decls) == ({}, [-1, None, ()])


@given(
    st.lists(
        st.tuples(st.integers(0, 300), st.integers(0, 255)), max_size=20, unique_by=lambda x: x[0]
    ),
    st.data(),
)
def test_body_round_trip(tfa: list[tuple[int, int]], data: st.DataObject) -> None:
    values = [data.draw(st.one_of(st.none(), value_for(d))) for d in DECLS]
    body = encode_body(tfa, values, DECLS)
    got_tfa, got_values = decode_body(body, DECLS)
    assert got_tfa == dict(tfa)
    assert got_values == values


def _block(values: list[Any]) -> bytes:
    body = encode_body([], values, DECLS)
    return body[decode_tfa(body)[1]:]


@given(st.data())
def test_a_block_decoded_against_the_last_one_reads_the_same_and_reuses_what_repeats(
        data: st.DataObject) -> None:
    """A robot's values mostly repeat period to period: those whose bytes repeat where they
    were are the last block's objects, not decoded again, and the result is the same."""
    first = [data.draw(st.one_of(st.none(), value_for(d))) for d in DECLS]
    moved = data.draw(st.sets(st.sampled_from(range(len(DECLS)))))
    second = [data.draw(st.one_of(st.none(), value_for(d))) if i in moved else v
              for i, (d, v) in enumerate(zip(DECLS, first, strict=True))]
    before = decode_values(_block(first), DECLS)
    after = decode_values(_block(second), DECLS, previous=before)
    assert after.values == decode_values(_block(second), DECLS).values == second
    for i, decl in enumerate(DECLS):
        same_place = before.starts[i] == after.starts[i] < after.ends[i] == before.ends[i]
        if same_place and second[i] == first[i] and decl.kind.value != "small_int":
            assert after.values[i] is before.values[i], decl.name


def test_a_robot_driving_down_a_corridor_reuses_all_but_its_position() -> None:
    values: list[Any] = [1 << 5, tuple([0.5] * ROLES), tuple([7] * ROLES), 1, (1 << 11) - 1,
                         1 << 40, (1, 2, 4), tuple([3] * 11), 1000, (("find", 1), ("green", 2)),
                         b"abc"]
    before = decode_values(_block(values), DECLS)
    values[[d.name for d in DECLS].index("i")] = 1010  # a small int (base_x) moved
    after = decode_values(_block(values), DECLS, previous=before)
    assert after.values == values
    reused = [d.name for d, a, b in zip(DECLS, after.values, before.values, strict=True)
              if a is b and d.kind.value != "small_int"]
    assert reused == [d.name for d in DECLS if d.kind.value != "small_int"]


@given(st.binary(max_size=200))
def test_garbage_bodies_only_raise_malformed(blob: bytes) -> None:
    with contextlib.suppress(Malformed):
        decode_body(blob, DECLS)


@given(st.data())
def test_truncated_bodies_are_malformed(data: st.DataObject) -> None:
    values = [data.draw(value_for(d)) for d in DECLS]
    body = encode_body([(1, 2)], values, DECLS)
    cut = data.draw(st.integers(0, len(body) - 1))
    with pytest.raises(Malformed):
        decode_body(body[:cut], DECLS)
    with pytest.raises(Malformed, match="trailing"):
        decode_body(body + b"\x00", DECLS)


def test_tfa_age_units() -> None:
    assert [tfa_age(s) for s in (0.0, 0.09, 0.1, 1.25, 25.5, 1000.0, -1.0)] == [
        0,
        0,
        1,
        12,
        255,
        255,
        0,
    ]
