"""What a test borrows from the network stack: a UDP port nobody is using, on loopback."""

from __future__ import annotations

import socket


def free_udp_port() -> int:
    """A loopback UDP port free at this moment (the system picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
