"""The live map's server: the page over HTTP and its updates over a
websocket, on one port, bound to loopback unless told otherwise.

`websockets` (>= 13, its asyncio server) does both: `process_request`
answers plain GETs with the page, and `/ws` upgrades to the websocket. It is
small, pure Python, has no dependencies and runs in the planner's own event
loop, next to the MAVLink hub, with no thread and no second framework.
"""
from __future__ import annotations

import asyncio
import json
import logging
from importlib.resources import files
from typing import Any

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from ..errors import MavcoopError
from .feed import LiveFeed

log = logging.getLogger(__name__)
PUSH_WALL = 0.25          # wall seconds between updates to the pages
WS_PATH = "/ws"


class LiveMapError(MavcoopError):
    pass


def _page() -> bytes:
    return files("planner.web").joinpath("static/index.html").read_bytes()


def _response(status: int, reason: str, body: bytes, content_type: str) -> Response:
    headers = Headers([("Content-Type", content_type), ("Content-Length", str(len(body))),
                       ("Cache-Control", "no-store"), ("Connection", "close")])
    return Response(status, reason, headers, body)


class LiveMapServer:
    """Serves one run's live map; every page gets the same deltas."""

    def __init__(self, feed: LiveFeed, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.feed = feed
        self.host = host
        self.port = port
        self._page = _page()
        self._clients: set[ServerConnection] = set()
        self._server: Server | None = None
        self._pusher: asyncio.Task | None = None

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    async def start(self) -> "LiveMapServer":
        try:
            self._server = await serve(self._session, self.host, self.port,
                                       process_request=self._http)
        except OSError as exc:
            raise LiveMapError(f"--http {self.host}:{self.port}: {exc.strerror or exc}") from None
        self.port = self._server.sockets[0].getsockname()[1]   # port 0: the one the OS chose
        self._pusher = asyncio.get_running_loop().create_task(self._push_loop())
        return self

    async def close(self) -> None:
        if self._pusher is not None:
            self._pusher.cancel()
            await asyncio.gather(self._pusher, return_exceptions=True)
        await self._push()   # the pages see how the run ended
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        path = request.path.split("?", 1)[0]
        if path == WS_PATH:
            return None   # go on with the websocket handshake
        if path in ("/", "/index.html"):
            return _response(200, "OK", self._page, "text/html; charset=utf-8")
        if path == "/state.json":   # the same snapshot, for scripts and curl
            return _response(200, "OK", json.dumps(self.feed.snapshot()).encode(),
                             "application/json")
        return _response(404, "Not Found", f"no page {path}\n".encode(), "text/plain; charset=utf-8")

    async def _session(self, ws: ServerConnection) -> None:
        await ws.send(json.dumps(self.feed.snapshot()))
        self._clients.add(ws)
        try:
            async for raw in ws:
                await ws.send(json.dumps(self._request(raw)))
        except ConnectionClosed:
            pass
        finally:
            self._clients.discard(ws)

    def _request(self, raw: str | bytes) -> dict[str, Any]:
        try:
            request = json.loads(raw)
        except ValueError:
            return {"type": "reply", "ok": False, "text": "not JSON"}
        if not isinstance(request, dict) or request.get("type") != "operator":
            return {"type": "reply", "ok": False, "text": f"unknown request {request!r}"}
        reply = self.feed.operator(request)
        log.info("page operator %s %s: %s", request.get("action"), request.get("aircraft"),
                 reply["text"])
        return reply

    async def _push(self) -> None:
        delta = self.feed.delta()
        if delta is None or not self._clients:
            return
        text = json.dumps(delta)
        await asyncio.gather(*(self._send(ws, text) for ws in list(self._clients)))

    async def _send(self, ws: ServerConnection, text: str) -> None:
        try:
            await ws.send(text)
        except ConnectionClosed:
            self._clients.discard(ws)

    async def _push_loop(self) -> None:
        while True:
            await asyncio.sleep(PUSH_WALL)
            await self._push()
