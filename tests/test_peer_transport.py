"""One suite for every network transport: mem://, udp-broadcast:// and udp:// via the relay."""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from hil.devices.radio import RadioRelay
from hil.testing.net import free_udp_port
from hivemind.drivers.net import Transport, open_transport
from hivemind.peer import command as peer_command
from hivemind.peer.wire import build

WAIT = 2.0  # hang guard for a datagram that should arrive (not a sleep)


def datagram(sender: int, seq: int = 0) -> bytes:
    (d,) = build(b"\x00\x00", sender=sender, incarnation=1, sequence=seq, schema_id=0)
    return d


@pytest.fixture(params=["mem", "udp-broadcast", "udp-relay"])
def network(request: pytest.FixtureRequest) -> Iterator[Callable[[], Transport]]:
    opened: list[Transport] = []
    relay = None
    if request.param == "mem":
        url = f"mem://suite-{request.node.name}"
    elif request.param == "udp-broadcast":
        url = f"udp-broadcast://127.255.255.255:{free_udp_port()}"
    else:
        relay = RadioRelay().start()
        url = relay.peer_url()

    def make() -> Transport:
        t = open_transport(url)
        opened.append(t)
        return t

    try:
        yield make
    finally:
        for t in opened:
            t.close()
        if relay is not None:
            relay.stop()


def collect(t: Transport, want: set[bytes], ignore: set[bytes]) -> set[bytes]:
    """Receive until ``want`` is all in (or the hang guard fires); anything else is kept."""
    got: set[bytes] = set()
    while not want <= got:
        d = t.recv(WAIT)
        if d is None:
            break
        if d not in ignore:
            got.add(d)
    return got


def test_every_other_endpoint_gets_every_datagram(network: Callable[[], Transport]) -> None:
    ends = [network() for _ in range(3)]
    # with the relay a station is known once it has sent: everyone announces first
    hello = {datagram(i + 1, 0) for i in range(3)}
    for i, t in enumerate(ends):
        t.send(datagram(i + 1, 0))
    for i, t in enumerate(ends):
        t.send(datagram(i + 1, 1))
    for i, t in enumerate(ends):
        others = {datagram(j + 1, 1) for j in range(3) if j != i}
        own = {datagram(i + 1, 1)} if t.echoes_own else set()
        got = collect(t, others | own, ignore=hello)
        assert got == others | own
        assert t.recv(0.0) is None
    assert all(t.stats.sent == 2 for t in ends)


def test_recv_timeout_returns_none(network: Callable[[], Transport]) -> None:
    t = network()
    assert t.recv(0.0) is None
    assert t.recv(0.01) is None


def test_close_is_idempotent_and_final(network: Callable[[], Transport]) -> None:
    t = network()
    t.close()
    t.close()
    assert t.closed
    with pytest.raises(ValueError, match="closed"):
        t.send(b"x")
    with pytest.raises(ValueError, match="closed"):
        t.recv(0.0)


def test_oversize_datagram_is_refused(network: Callable[[], Transport]) -> None:
    t = network()
    with pytest.raises(ValueError, match="exceeds"):
        t.send(bytes(70000))


def test_unknown_url_lists_accepted_forms() -> None:
    with pytest.raises(ValueError, match="udp-broadcast://ADDR:PORT.*mem://NAME"):
        open_transport("tcp://1.2.3.4:5")
    with pytest.raises(ValueError, match="expected"):
        open_transport("udp-broadcast://127.255.255.255")
    with pytest.raises(ValueError, match="HOST:PORT"):
        open_transport("udp://127.0.0.1:9?listen=nonsense")


def test_send_to_nowhere_is_counted_not_raised() -> None:
    port = free_udp_port()  # nobody listens: ICMP unreachable comes back
    with open_transport(f"udp://127.0.0.1:{port}") as t:
        for _ in range(3):
            t.send(datagram(1))
            assert t.recv(0.01) is None
        assert t.stats.sent + t.stats.send_errors == 3


def _peer_examples() -> list[str]:
    """The --net URLs the README, docs/peer.md and ``hivemind peer --help`` give a peer."""
    root = Path(__file__).resolve().parent.parent
    docs = (root / "README.md").read_text() + (root / "docs" / "peer.md").read_text()
    subparsers = argparse.ArgumentParser().add_subparsers()
    peer_command.register(subparsers)
    help_text = subparsers.choices["peer"].format_help()
    return re.findall(r"hivemind peer [^\n]*?--net (\S+)", docs) + re.findall(
        r"(udp-broadcast://127\S+?|udp://127\S+?)[ ,]", help_text)


def test_the_documented_peer_examples_on_one_host_hear_each_other() -> None:
    """Two peers on the URL the docs give for one host hear each other (udp://127.0.0.1:4950,
    the example once, is a relay address: two peers on it never do)."""
    examples = _peer_examples()
    assert examples and all(u.startswith("udp-broadcast://127.255.255.255:") for u in examples)
    url = f"udp-broadcast://127.255.255.255:{free_udp_port()}"
    a, b = open_transport(url), open_transport(url)
    try:
        a.send(datagram(1))
        assert b.recv(WAIT) == datagram(1)
    finally:
        a.close()
        b.close()
