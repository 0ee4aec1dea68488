"""The status page: a tornado server, live over a websocket.

``GET /``            the page (static/status.html), with the map and the current state
                     embedded so it draws at once, before the websocket connects
``GET /static/...``  its script and style
``GET /state.json``  the latest state (what the websocket pushes), ``GET /map.json`` the map
``WS  /ws``          on connect: ``{"type": "map", ...}`` then the state; then every state
                     the console publishes. A client may send ``{"command": "find green"}``
                     and gets ``{"type": "reply", "text": ..., "lines": [...]}``.

The server binds 127.0.0.1 unless told otherwise. Tornado's own origin check
refuses websocket connections from pages of other origins, so another web
site cannot command the team through a user's browser.
"""

from __future__ import annotations

import asyncio
import json
import logging
import socket
from pathlib import Path
from typing import Any

import tornado.web
import tornado.websocket
from tornado.httpserver import HTTPServer
from tornado.ioloop import IOLoop
from tornado.netutil import bind_sockets

from hivemind.console.service import Console

log = logging.getLogger(__name__)

STATIC = Path(__file__).resolve().parent / "static"
INITIAL_MARK = "/*HIVEMIND-INITIAL*/null"


def _embed(data: str) -> str:
    """JSON made safe inside a <script> element."""
    return data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


class _PageHandler(tornado.web.RequestHandler):
    def initialize(self, console: Console) -> None:
        self.console = console

    def get(self) -> None:
        page = (STATIC / "status.html").read_text(encoding="utf-8")
        initial = f'{{"map": {self.console.map_json()}, "state": {self.console.latest()}}}'
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(page.replace(INITIAL_MARK, _embed(initial)))


class _JsonHandler(tornado.web.RequestHandler):
    def initialize(self, console: Console, what: str) -> None:
        self.console = console
        self.what = what

    def get(self) -> None:
        self.set_header("Content-Type", "application/json")
        self.set_header("Cache-Control", "no-store")
        self.write(self.console.latest() if self.what == "state" else self.console.map_json())


class _SocketHandler(tornado.websocket.WebSocketHandler):
    def initialize(self, server: StatusServer) -> None:
        self.server = server

    def open(self, *args: str, **kwargs: str) -> None:
        self.server.clients.add(self)
        self.write_message(self.server.console.map_json())
        self.write_message(self.server.console.latest())

    async def on_message(self, message: str | bytes) -> None:
        try:
            data = json.loads(message)
            text = str(data["command"])
        except (ValueError, KeyError, TypeError):
            self.write_message(json.dumps({"type": "error",
                                           "error": 'send {"command": "<text>"}'}))
            return
        reply = await asyncio.wrap_future(self.server.console.submit(text, "page"))
        if self.ws_connection is not None:
            self.write_message(json.dumps({"type": "reply", "text": text,
                                           "lines": list(reply.lines)}))

    def on_close(self) -> None:
        self.server.clients.discard(self)


class StatusServer:
    """The page's web server on the current IOLoop; ``publish`` may be called from any thread."""

    def __init__(self, console: Console, host: str = "127.0.0.1", port: int = 0) -> None:
        self.console = console
        self.host = host
        self.port = port
        self.clients: set[_SocketHandler] = set()
        self.loop: IOLoop | None = None
        self._server: HTTPServer | None = None
        self._sockets: list[socket.socket] = []

    def app(self) -> tornado.web.Application:
        c: dict[str, Any] = {"console": self.console}
        return tornado.web.Application([
            (r"/", _PageHandler, c),
            (r"/state\.json", _JsonHandler, {**c, "what": "state"}),
            (r"/map\.json", _JsonHandler, {**c, "what": "map"}),
            (r"/ws", _SocketHandler, {"server": self}),
            (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": str(STATIC)}),
        ])

    def start(self) -> str:
        """Bind and serve (call on the IOLoop's thread); returns the page's URL."""
        self.loop = IOLoop.current()
        self._sockets = bind_sockets(self.port, self.host)
        self._server = HTTPServer(self.app())
        self._server.add_sockets(self._sockets)
        self.port = self._sockets[0].getsockname()[1]
        self.console.subscribe(self.publish)
        return self.url

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def publish(self, state: str) -> None:
        if self.loop is not None:
            self.loop.add_callback(self._send_all, state)

    def _send_all(self, state: str) -> None:
        for client in list(self.clients):
            try:
                client.write_message(state)
            except tornado.websocket.WebSocketClosedError:
                self.clients.discard(client)

    async def stop(self) -> None:
        for client in list(self.clients):
            client.close()
        self.clients.clear()
        if self._server is not None:
            self._server.stop()
            await self._server.close_all_connections()
            self._server = None
