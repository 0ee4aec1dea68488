"""Bad input: >= 10^5 malformed datagrams at a live peer.

Nothing may crash, every datagram must be counted under a drop reason (the
reason its category predicts, where it predicts one), and no joint belief,
slot, membership or freshness state may change. Most go straight to the
core's receive path; a share goes through a real UDP socket to a running host.
"""

from __future__ import annotations

import random
import socket
import struct
import time
import zlib
from collections import Counter
from collections.abc import Iterator
from typing import Any

import pytest

from hivemind.drivers.clock import WallClock
from hivemind.drivers.net import open_transport
from hivemind.peer import (
    Drop,
    Peer,
    PeerConfig,
    PeerCore,
    ValueDecl,
    bindings,
    corridor_matrix,
    landmark_set,
    make_schema,
    raw_bytes,
    role_function,
    role_predicate,
    small_int,
)
from hivemind.peer.catalog import demo_values_77, peer_comm_77
from hivemind.peer.wire import (
    FLAG_CRC,
    HEADER,
    MAGIC,
    VERSION,
    Tagger,
    build,
    decode_body,
    encode_body,
)

KEY = b"fuzz-team"
TAGGER = Tagger(KEY)
SCHEMA = peer_comm_77(1).schema
MATES = (1, 2, 3)
RECEIVER = 5


def frame(
    body: bytes,
    *,
    sender: int = 2,
    inc: int = 102,  # robot 2's current incarnation; seq 10000 is newer than any it sent
    seq: int = 10_000,
    idx: int = 0,
    count: int = 1,
    schema_id: int = SCHEMA.schema_id,
    flags: int = 1,
    magic: bytes = MAGIC,
    version: int = VERSION,
    length: int | None = None,
    tag: bool = True,
) -> bytes:
    head = HEADER.pack(
        magic, version, flags, sender, inc, seq, idx, count, schema_id,
        len(body) if length is None else length,
    )  # fmt: skip
    data = head + body
    return data + (TAGGER.tag(data) if tag else struct.pack(">I", zlib.crc32(data)))


def live_team(now: float) -> tuple[PeerCore, dict[int, list[bytes]]]:
    """A receiver that has heard three teammates, one of them across a reboot."""
    rx = PeerCore(SCHEMA, PeerConfig(robot_id=RECEIVER, team_key=KEY), incarnation=7, now=now)
    history: dict[int, list[bytes]] = {}
    for robot in MATES:
        incs = (100 + robot, 200 + robot) if robot == 1 else (100 + robot,)
        for inc in incs:
            mate = PeerCore(
                SCHEMA, PeerConfig(robot_id=robot, team_key=KEY), incarnation=inc, now=now
            )
            for cycle in range(3):
                mate.set_values(demo_values_77(robot, cycle + inc))
                for d in mate.tick(now + cycle):
                    history.setdefault(robot, []).append(d)
                    assert rx.receive(d, now) is None
    return rx, history


def snapshot(rx: PeerCore) -> Any:
    return (
        rx.joint_beliefs(),
        [rx.storage(s.name) for s in SCHEMA.specs],
        rx.alive(),
        [(rx.last_heard(r), rx.incarnation_of(r)) for r in range(10)],
        [rx.hears_me(r) for r in range(10)],
    )


def valid_body(rng: random.Random) -> bytes:
    values = demo_values_77(2, rng.randrange(100))
    decls = SCHEMA.decls
    return encode_body([(RECEIVER, 3)], [d.canonical(values.get(d.name)) for d in decls], decls)


Case = tuple[str, bytes, Drop | None]
CATEGORIES = [
    "random",
    "short",
    "truncated",
    "magic",
    "version",
    "flags",
    "length",
    "sender",
    "fragment",
    "absurd",
    "body",
    "schema",
    "replay_old",
    "replay_current",
    "no_tag",
    "bad_tag",
    "flipped",
]


def make_case(category: str, rng: random.Random, history: dict[int, list[bytes]]) -> Case:
    """One malformed datagram of ``category``, with the drop reason it must get (None: any)."""
    good = rng.choice([d for ds in history.values() for d in ds])
    reason: Drop | None
    if category == "random":
        data, reason = rng.randbytes(rng.randrange(0, 1100)), None
    elif category == "short":
        data, reason = good[: rng.randrange(0, 22)], Drop.SHORT
    elif category == "truncated":
        data, reason = good[: rng.randrange(22, len(good))], Drop.BAD_LENGTH
    elif category == "magic":
        magic = rng.randbytes(2).replace(b"H", b"h")
        data, reason = frame(valid_body(rng), magic=magic), Drop.BAD_MAGIC
    elif category == "version":
        version = rng.choice([0, 1, 3, 255])  # 1: the format before the CRC
        data, reason = frame(valid_body(rng), version=version), Drop.BAD_VERSION
    elif category == "flags":
        data, reason = frame(valid_body(rng), flags=rng.randrange(2, 256) | 1), Drop.BAD_FLAGS
    elif category == "length":  # the length field lies (bad_length), or it is short by chance
        data, reason = frame(valid_body(rng), length=rng.randrange(0, 65536)), None
    elif category == "sender":
        data, reason = frame(valid_body(rng), sender=rng.randrange(10, 65536)), Drop.BAD_SENDER
    elif category == "fragment":
        count = rng.randrange(0, 256)
        data = frame(b"", idx=count + rng.randrange(0, 256 - count), count=count)
        reason = Drop.BAD_FRAGMENT
    elif category == "absurd":  # lengths and counts far beyond the datagram
        tfa_count = b"\xff\xff\x03"
        big_len = b"\x00" + b"\x01" + b"\xff\xff\xff\xff\x0f"  # bitmap, then a 4 GB word count
        data = frame(rng.choice([tfa_count, big_len]) + rng.randbytes(rng.randrange(0, 8)))
        reason = Drop.MALFORMED
    elif category == "body":
        data, reason = frame(rng.randbytes(rng.randrange(0, 200))), Drop.MALFORMED
    elif category == "schema":
        schema_id = SCHEMA.schema_id ^ rng.randrange(1, 1 << 32)
        data, reason = frame(valid_body(rng), schema_id=schema_id), Drop.SCHEMA
    elif category == "replay_old":  # robot 1's first incarnation, retired by its reboot
        data, reason = rng.choice(history[1][:3]), Drop.OLD_INCARNATION
    elif category == "replay_current":
        data, reason = rng.choice(history[2] + history[3]), Drop.STALE
    elif category == "no_tag":
        data, reason = frame(valid_body(rng), flags=FLAG_CRC, tag=False), Drop.MISSING_TAG
    elif category == "bad_tag":
        data, reason = good[:-8] + rng.randbytes(8), Drop.BAD_TAG
    elif category == "flipped":
        data, reason = flip(rng, good), None
    else:  # pragma: no cover
        raise AssertionError(category)
    return category, data, reason


def cases(rng: random.Random, history: dict[int, list[bytes]]) -> Iterator[Case]:
    while True:
        yield make_case(rng.choice(CATEGORIES), rng, history)


def flip(rng: random.Random, data: bytes) -> bytes:
    i = rng.randrange(len(data))
    return data[:i] + bytes([data[i] ^ (1 << rng.randrange(8))]) + data[i + 1 :]


def check(tally: Counter[tuple[str, Drop | None]], rx: PeerCore, sent: int) -> None:
    assert sum(rx.stats.drops.values()) == sent
    assert rx.stats.accepted == 0
    for (category, reason), n in tally.items():
        if reason is None:
            continue
        assert rx.stats.drops[reason] >= n, (category, reason)
    assert {c for c, _ in tally} == set(CATEGORIES)


def test_decode_path_survives_a_hundred_thousand_malformed_datagrams() -> None:
    rng = random.Random(20240605)
    now = 1000.0
    rx, history = live_team(now)
    # robot 1's reboot spoke while its first incarnation was live: its first datagram was held
    assert rx.stats.accepted == 11 and rx.stats.challenges == 1 and rx.alive() == set(MATES)
    assert rx.incarnation_of(1) == 201
    before = snapshot(rx)
    rx.stats = type(rx.stats)()
    tally: Counter[tuple[str, Drop | None]] = Counter()
    n = 100_000
    gen = cases(rng, history)
    for _ in range(n):
        category, data, expect = next(gen)
        got = rx.receive(data, now)
        assert got is not None, category
        if expect is not None:
            assert got is expect, (category, data.hex())
        tally[(category, expect)] += 1
    check(tally, rx, n)
    assert snapshot(rx) == before


LiveHost = tuple[Peer, tuple[str, int], dict[int, list[bytes]]]


@pytest.fixture
def live_host() -> Iterator[LiveHost]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        nowhere = s.getsockname()[1]  # the peer's own broadcasts go to a closed port
    clock = WallClock()
    transport = open_transport(f"udp://127.0.0.1:{nowhere}?listen=127.0.0.1:0")
    rx, history = live_team(clock.now())
    host = Peer(rx, transport, clock)
    try:
        yield host, transport.local_address, history  # type: ignore[attr-defined]
    finally:
        host.close()


def test_a_share_through_a_real_socket(live_host: LiveHost) -> None:
    host, address, history = live_host
    rng = random.Random(7)
    before = snapshot(host.core)
    host.core.stats = type(host.core.stats)()
    tally: Counter[tuple[str, Drop | None]] = Counter()
    gen = cases(rng, history)
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as fuzzer:
        for _ in range(50):
            batch = [next(gen) for _ in range(100)]  # small batches: no kernel buffer overflow
            for category, data, expect in batch:
                fuzzer.sendto(data, address)
                tally[(category, expect)] += 1
            sent += len(batch)
            deadline = time.monotonic() + 10.0  # hang guard
            while host.core.stats.received < sent and time.monotonic() < deadline:
                host.step(max_wait=0.05)
    assert host.core.stats.received == sent
    check(tally, host.core, sent)
    assert snapshot(host.core) == before


KINDS = {
    "role_predicate": role_predicate("p"),
    "role_function_float": role_function("f", numeric="float"),
    "role_function_int": role_function("i", numeric="int"),
    "landmark_set": landmark_set("s", 13),
    "corridor_matrix": corridor_matrix("m", 11),
    "small_int": small_int("n"),
    "bindings": bindings("b"),
    "bytes": raw_bytes("r", max_len=64),
}


def fuzz_kind(decl: ValueDecl, n: int, seed: int) -> Counter[str]:
    """``n`` datagrams with a valid header and CRC and a body of random bytes, or of a valid
    body with some bytes changed, at a keyless receiver: nothing may crash or be believed."""
    schema = make_schema(["no_op"], [decl])
    rx = PeerCore(schema, PeerConfig(robot_id=1), incarnation=1, now=0.0)
    rng = random.Random(seed)
    good = encode_body([(1, 3)], [decl.invalid], schema.decls)
    outcomes: Counter[str] = Counter()
    for k in range(n):
        if rng.random() < 0.5:
            body = rng.randbytes(rng.randrange(0, 60))
        else:
            body = bytearray(good + rng.randbytes(rng.randrange(0, 20)))
            for _ in range(rng.randrange(1, 4)):
                body[rng.randrange(len(body))] = rng.randrange(256)
            body = bytes(body)
        (datagram,) = build(body, sender=2, incarnation=5, sequence=k, schema_id=schema.schema_id)
        got = rx.receive(datagram, float(k))
        outcomes["accepted" if got is None else got.value] += 1
        if got is None:  # it decoded: then it is a value of the kind, stored as such
            assert rx.storage(decl.name)[2] == decode_body(body, schema.decls)[1][0]
    assert sum(outcomes.values()) == n
    return outcomes


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_survives_fuzzed_bodies(kind: str) -> None:
    outcomes = fuzz_kind(KINDS[kind], 10_000, seed=len(kind))
    assert outcomes["malformed"] > 0  # the fuzzer does reach the decoder


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_survives_a_hundred_thousand_fuzzed_bodies(kind: str) -> None:
    fuzz_kind(KINDS[kind], 100_000, seed=7 + len(kind))
