"""A run's control socket: ask a running testbed questions, and tell it to do things.

A UNIX stream socket in the run directory (``control.sock``). A request is one
line of JSON, ``{"cmd": NAME, ...}``; the answer is one line of JSON with
``"ok": true`` and the result, or ``"ok": false`` and an ``"error"``. The
testbed serves it from its loop (``ControlServer.poll``), so a command runs
between two world steps and never races the physics.

Commands are registered by the testbed (``status``, ``poses``, and the fault
commands). ``ControlClient`` is what ``hil view --attach``, ``hil ps`` and
``hil fault`` use.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import selectors
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hivemind.drivers.unix_socket import reachable

log = logging.getLogger(__name__)

Handler = Callable[[dict[str, Any]], Any]


class ControlServer:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.handlers: dict[str, Handler] = {}
        self._sel = selectors.DefaultSelector()
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        if path.exists():
            path.unlink()
        with reachable(path) as address:
            self._listener.bind(address)
        self._listener.listen(16)
        self._listener.setblocking(False)
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._buffers: dict[socket.socket, bytes] = {}

    def handle(self, name: str, handler: Handler) -> None:
        self.handlers[name] = handler

    def poll(self, timeout: float = 0.0) -> None:
        for key, _ in self._sel.select(timeout):
            if key.data is None:
                with contextlib.suppress(BlockingIOError):
                    conn, _ = self._listener.accept()
                    conn.setblocking(False)
                    self._buffers[conn] = b""
                    self._sel.register(conn, selectors.EVENT_READ, "client")
            else:
                self._read(key.fileobj)  # type: ignore[arg-type]

    def _read(self, conn: socket.socket) -> None:
        try:
            data = conn.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._close(conn)
            return
        buf = self._buffers[conn] + data
        *lines, rest = buf.split(b"\n")
        self._buffers[conn] = rest
        for line in lines:
            if line.strip():
                reply = self._dispatch(line)
                try:
                    conn.setblocking(True)
                    conn.sendall(json.dumps(reply).encode() + b"\n")
                    conn.setblocking(False)
                except OSError:
                    self._close(conn)
                    return

    def _dispatch(self, line: bytes) -> dict[str, Any]:
        try:
            request = json.loads(line)
            if not isinstance(request, dict) or not isinstance(request.get("cmd"), str):
                raise ValueError("a request is a JSON object with a 'cmd'")
        except ValueError as exc:
            return {"ok": False, "error": f"bad request: {exc}"}
        handler = self.handlers.get(request["cmd"])
        if handler is None:
            known = ", ".join(sorted(self.handlers))
            return {"ok": False, "error": f"unknown command {request['cmd']!r} (known: {known})"}
        try:
            return {"ok": True, "result": handler(request)}
        except (KeyError, ValueError, TypeError, LookupError) as exc:
            return {"ok": False, "error": str(exc)}

    def _close(self, conn: socket.socket) -> None:
        with contextlib.suppress(KeyError, ValueError):
            self._sel.unregister(conn)
        self._buffers.pop(conn, None)
        conn.close()

    def close(self) -> None:
        for conn in list(self._buffers):
            self._close(conn)
        with contextlib.suppress(KeyError, ValueError):
            self._sel.unregister(self._listener)
        self._listener.close()
        self._sel.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)


class ControlError(RuntimeError):
    pass


class Refused(ControlError):
    """The testbed understood the request and said no (a fault the run cannot have)."""


class ControlClient:
    def __init__(self, path: Path | str, timeout: float = 10.0) -> None:
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(timeout)
        try:
            with reachable(Path(path)) as address:
                self._sock.connect(address)
        except OSError as exc:
            self._sock.close()
            raise ControlError(f"no testbed answers at {path}: {exc}") from exc
        self._file = self._sock.makefile("rb")

    def call(self, cmd: str, **args: Any) -> Any:
        self._sock.sendall(json.dumps({"cmd": cmd, **args}).encode() + b"\n")
        line = self._file.readline()
        if not line:
            raise ControlError("the testbed closed the control connection")
        reply = json.loads(line)
        if not reply.get("ok"):
            raise Refused(reply.get("error", "failed"))
        return reply.get("result")

    def close(self) -> None:
        self._file.close()
        self._sock.close()

    def __enter__(self) -> ControlClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
