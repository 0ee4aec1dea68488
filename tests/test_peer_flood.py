"""A flood costs CPU, not membership: the receive buffer the transports ask for, the host
reading as datagrams come after a busy batch, and a real flood of a real peer process."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from hil.bench.peer_flood import FloodConfig, run_flood
from hil.testing.net import free_udp_port
from hivemind.drivers.clock import WallClock
from hivemind.drivers.net import RECEIVE_BUFFER, Transport, open_transport
from hivemind.peer import Peer, PeerConfig, PeerCore
from hivemind.peer.catalog import demo_values_77, peer_comm_77
from hivemind.peer.host import FLOOD_MARK

RMEM_MAX = Path("/proc/sys/net/core/rmem_max")


def _rmem_max() -> int:
    try:
        return int(RMEM_MAX.read_text())
    except (OSError, ValueError):
        return 0


@pytest.fixture
def broadcast() -> Iterator[tuple[Transport, int]]:
    port = free_udp_port()
    transport = open_transport(f"udp-broadcast://127.255.255.255:{port}")
    yield transport, port
    transport.close()


def _robot_datagrams(count: int) -> list[bytes]:
    """``count`` periods of robot 2 (valid, keyless, each the next number)."""
    c = PeerCore(peer_comm_77(2).schema, PeerConfig(robot_id=2, period=1e-6),
                 incarnation=5, now=0.0)
    out = []
    for n in range(count):
        c.set_values(demo_values_77(2, n))
        out += c.tick(n * 1e-6)
    return out


@pytest.mark.skipif(_rmem_max() < RECEIVE_BUFFER, reason="the kernel grants less (rmem_max)")
def test_the_udp_transports_ask_for_a_receive_buffer_of_a_tenth_of_a_second_of_flood(
        broadcast: tuple[Transport, int]) -> None:
    transport, port = broadcast
    assert transport.receive_buffer >= RECEIVE_BUFFER  # type: ignore[attr-defined]
    small = open_transport(f"udp-broadcast://127.255.255.255:{port}?rcvbuf=65536")
    try:
        assert small.receive_buffer < RECEIVE_BUFFER  # type: ignore[attr-defined]
    finally:
        small.close()
    with pytest.raises(ValueError, match="rcvbuf"):
        open_transport(f"udp-broadcast://127.255.255.255:{port}?rcvbuf=lots")


def test_a_busy_batch_makes_the_host_read_as_datagrams_come(
        broadcast: tuple[Transport, int]) -> None:
    transport, port = broadcast
    core = PeerCore(peer_comm_77(1).schema, PeerConfig(robot_id=1), incarnation=9,
                    now=WallClock().now())
    peer = Peer(core, transport, WallClock(), batch=0.01)
    flood = _robot_datagrams(FLOOD_MARK + 10)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        sender.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        peer.step()  # its own first datagram; a quiet batch
        assert not peer.flooded
        for d in flood:  # queued in the kernel while the host sleeps
            sender.sendto(d, ("127.255.255.255", port))
        for _ in range(50):  # bounded: the datagrams are on loopback already
            peer.step()
            if core.stats.received >= len(flood):
                break
        assert core.stats.accepted == len(flood)
        assert peer.flooded  # the next batch reads as datagrams come
        peer.step()  # ... and finds the socket quiet: back to sleeping through batches
        assert not peer.flooded and peer.flooded_batches == 1


def test_a_flood_of_replays_gets_no_live_teammate_declared_dead() -> None:
    """Two real peer processes; 10,000 replays a second of robot 2's own datagram for two
    seconds (no key needed to replay) at robot 1, which takes datagrams every 0.1 s and
    declares a teammate dead after 1 s of silence (five of its periods). Version 2 lost
    about two thirds of what arrived, the teammate's datagrams with the rest."""
    out = run_flood(FloodConfig(rate=10_000, flood_s=2.0, period=0.2, timeout=1.0,
                                team_key="team-secret", after_s=0.5))
    assert out["flood_sent"] >= 10_000  # the flood happened
    assert out["teammate_declared_dead"] == 0, out
    assert out["kernel_lost_share"] < 0.2, out
    assert out["drops"]["stale"] >= 0.8 * out["flood_sent"]  # replays: known bytes, dropped
