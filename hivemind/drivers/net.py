"""The robot's network device: datagram transports picked by URL.

Modelled on python-can: ``Transport`` owns the public ``send``/``recv``
(argument checks, timeouts, counters, logging) and each backend fills in
``_send``/``_recv``/``_close``. Accepted URLs:

``udp-broadcast://ADDR:PORT[?bind=HOST][&rcvbuf=BYTES]``
    Real broadcast, as on the robots' wireless LAN: one socket bound to PORT
    with SO_REUSEADDR (so several robot processes on one host each get every
    broadcast) and SO_BROADCAST, sending to ADDR:PORT. On a robot ADDR is
    ``255.255.255.255``; on one host ``127.255.255.255``. The sender hears its
    own broadcasts (``echoes_own``).
``udp://RELAY:PORT?listen=HOST:PORT[&rcvbuf=BYTES]``
    Through the testbed's radio relay: bind ``listen`` (default
    ``127.0.0.1:0``), send every datagram to the relay, which decides who gets
    it. The relay learns our address from what we send.
``mem://NAME``
    In-process broadcast bus for tests: every transport opened on NAME gets
    what any of them sends (itself included, like broadcast). It is checked by
    the same test suite as the UDP transports.

Both UDP forms ask the kernel for a receive buffer of ``rcvbuf`` bytes (default
``RECEIVE_BUFFER``, 1 MiB: a tenth of a second of a 10,000 datagram/s flood, so that a
peer taking datagrams once a decision cycle loses none to a full buffer); the kernel grants
at most its ``net.core.rmem_max`` and reports what it gave (``receive_buffer``).

A transport never raises on a network error while sending or receiving (a
robot must outlive a dead access point); errors are logged and counted.
"""

from __future__ import annotations

import errno
import logging
import socket
import threading
from collections import deque
from dataclasses import dataclass
from urllib.parse import parse_qs, urlsplit

log = logging.getLogger(__name__)

MAX_UDP = 65507
RECEIVE_BUFFER = 1 << 20
ACCEPTED_FORMS = (
    "udp-broadcast://ADDR:PORT[?bind=HOST]",
    "udp://RELAY:PORT[?listen=HOST:PORT]",
    "mem://NAME",
)


@dataclass
class TransportStats:
    sent: int = 0
    received: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    send_errors: int = 0
    recv_errors: int = 0


class Transport:
    """A datagram transport. Subclasses implement the three underscore hooks."""

    echoes_own: bool = False

    def __init__(self, url: str) -> None:
        self.url = url
        self.stats = TransportStats()
        self._closed = False

    def send(self, data: bytes) -> None:
        if self._closed:
            raise ValueError(f"send on a closed transport {self.url}")
        if len(data) > MAX_UDP:
            raise ValueError(f"datagram of {len(data)} bytes exceeds {MAX_UDP}")
        try:
            self._send(bytes(data))
        except OSError as exc:
            self.stats.send_errors += 1
            log.warning("%s: send failed: %s", self.url, exc)
            return
        self.stats.sent += 1
        self.stats.bytes_sent += len(data)

    def recv(self, timeout: float | None = 0.0) -> bytes | None:
        """One datagram, waiting up to ``timeout`` seconds (None: forever); None if none came."""
        if self._closed:
            raise ValueError(f"recv on a closed transport {self.url}")
        if timeout is not None and timeout < 0:
            timeout = 0.0
        try:
            data = self._recv(timeout)
        except OSError as exc:
            self.stats.recv_errors += 1
            log.debug("%s: recv failed: %s", self.url, exc)
            return None
        if data is not None:
            self.stats.received += 1
            self.stats.bytes_received += len(data)
        return data

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.url!r})"

    # hooks
    def _send(self, data: bytes) -> None:
        raise NotImplementedError

    def _recv(self, timeout: float | None) -> bytes | None:
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError


# ---------------------------------------------------------------- UDP


class _UdpTransport(Transport):
    def __init__(self, url: str, sock: socket.socket, dest: tuple[str, int]) -> None:
        super().__init__(url)
        self._sock = sock
        self._dest = dest
        self._timeout: float | None = -1.0

    @property
    def receive_buffer(self) -> int:
        """The bytes of receive buffer the kernel granted (Linux reports twice the ask)."""
        return int(self._sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))

    @property
    def local_address(self) -> tuple[str, int]:
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def _send(self, data: bytes) -> None:
        self._sock.sendto(data, self._dest)

    def _recv(self, timeout: float | None) -> bytes | None:
        if timeout != self._timeout:
            self._sock.settimeout(timeout)
            self._timeout = timeout
        while True:
            try:
                data, _ = self._sock.recvfrom(MAX_UDP + 1)
                return data
            except (TimeoutError, BlockingIOError):
                return None
            except ConnectionRefusedError:
                # ICMP port unreachable from an earlier send (relay not up yet); ignore.
                continue
            except InterruptedError:  # pragma: no cover - PEP 475 retries for us
                continue

    def _close(self) -> None:
        self._sock.close()


class UdpBroadcastTransport(_UdpTransport):
    echoes_own = True


class UdpRelayTransport(_UdpTransport):
    echoes_own = False


def _hostport(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"{what} must be HOST:PORT, got {text!r}")
    return host, int(port)


def _ask_receive_buffer(sock: socket.socket, query: dict[str, list[str]]) -> None:
    text = query.get("rcvbuf", [str(RECEIVE_BUFFER)])[0]
    if not text.isdigit() or int(text) < 1:
        raise ValueError(f"rcvbuf must be a positive number of bytes, got {text!r}")
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, int(text))


def _open_udp_broadcast(url: str) -> Transport:
    parts = urlsplit(url)
    if not parts.hostname or parts.port is None:
        raise ValueError(f"{url!r}: expected udp-broadcast://ADDR:PORT")
    query = parse_qs(parts.query)
    bind = query.get("bind", [""])[0]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _ask_receive_buffer(sock, query)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        sock.bind((bind, parts.port))
    except OSError:
        sock.close()
        raise
    return UdpBroadcastTransport(url, sock, (parts.hostname, parts.port))


def _open_udp_relay(url: str) -> Transport:
    parts = urlsplit(url)
    if not parts.hostname or parts.port is None:
        raise ValueError(f"{url!r}: expected udp://RELAY:PORT?listen=HOST:PORT")
    query = parse_qs(parts.query)
    listen = _hostport(query.get("listen", ["127.0.0.1:0"])[0], "listen")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _ask_receive_buffer(sock, query)
        sock.bind(listen)
    except OSError:
        sock.close()
        raise
    return UdpRelayTransport(url, sock, (parts.hostname, parts.port))


# ---------------------------------------------------------------- in-process


class _MemBus:
    def __init__(self, name: str) -> None:
        self.name = name
        self.members: list[MemTransport] = []


_BUSES: dict[str, _MemBus] = {}
_BUSES_LOCK = threading.Lock()


class MemTransport(Transport):
    """Endpoint on an in-process bus; its queue holds at most ``queue_limit`` datagrams."""

    echoes_own = True
    queue_limit = 4096

    def __init__(self, url: str, name: str) -> None:
        super().__init__(url)
        self._queue: deque[bytes] = deque()
        self._cond = threading.Condition()
        self.overflows = 0
        with _BUSES_LOCK:
            bus = _BUSES.get(name)
            if bus is None:
                bus = _BUSES[name] = _MemBus(name)
            bus.members.append(self)
            self._bus = bus

    def _deliver(self, data: bytes) -> None:
        with self._cond:
            if len(self._queue) >= self.queue_limit:
                self._queue.popleft()
                self.overflows += 1
            self._queue.append(data)
            self._cond.notify()

    def _send(self, data: bytes) -> None:
        with _BUSES_LOCK:
            members = list(self._bus.members)
        for m in members:
            m._deliver(data)

    def _recv(self, timeout: float | None) -> bytes | None:
        with self._cond:
            if not self._queue and timeout != 0:
                self._cond.wait_for(lambda: bool(self._queue), timeout)
            return self._queue.popleft() if self._queue else None

    def _close(self) -> None:
        with _BUSES_LOCK:
            self._bus.members.remove(self)
            if not self._bus.members:
                _BUSES.pop(self._bus.name, None)


def _open_mem(url: str) -> Transport:
    name = url[len("mem://") :]
    if not name:
        raise ValueError(f"{url!r}: expected mem://NAME")
    return MemTransport(url, name)


_SCHEMES = {
    "udp-broadcast": _open_udp_broadcast,
    "udp": _open_udp_relay,
    "mem": _open_mem,
}


def open_transport(url: str) -> Transport:
    """Open the network device named by ``url`` (see the module docstring)."""
    scheme = url.partition("://")[0] if "://" in url else ""
    opener = _SCHEMES.get(scheme)
    if opener is None:
        raise ValueError(
            f"unknown network URL {url!r}; accepted forms: {', '.join(ACCEPTED_FORMS)}"
        )
    try:
        return opener(url)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise OSError(exc.errno, f"{url}: address in use") from exc
        raise
