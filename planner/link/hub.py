"""The planner's MAVLink hub: every link, one parser per peer, one return
address per vehicle sysid, and the protocol transactions in flight.

pymavlink's `mavutil` keeps one peer per `udpin` socket and locks onto the
first heartbeat's sysid; a fleet planner needs the opposite: many vehicles on
one port, each addressed explicitly. The hub learns each sysid's route from
the autopilot's own packets and sends every message addressed to one vehicle
back along that vehicle's route only.
"""
from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from ..clock import MissionClock
from .tlog import TlogWriter
from .transport import Address, Transport, open_transport
from .wire import AUTOPILOT_COMPID, GCS_COMPID, GCS_SYSID, MAV

log = logging.getLogger(__name__)
TICK_WALL = 0.005   # how often transactions are ticked, wall seconds
# A resend waits at least this long in wall time, whatever the speedup: the
# round trip it waits for is real time (scheduling, sockets), and at 20x a
# mission-time timeout of 1 s is only 50 ms, less than a loaded machine can
# promise. At 1x every protocol timeout is far longer than this.
MIN_RESEND_WALL = 0.15


class Transaction(Protocol):
    target_system: int
    outcome: Any

    @property
    def done(self) -> bool: ...
    def start(self, now: float) -> list: ...
    def handle(self, msg, now: float) -> list: ...
    def tick(self, now: float) -> list: ...


@dataclass
class Route:
    transport: Transport
    address: Address | None
    last_heard: float


class _Capture:
    """File-like sink for pymavlink's encoder: `MAVLink.send()` writes here."""

    def __init__(self) -> None:
        self.buf = b""

    def write(self, data: bytes) -> None:
        self.buf = bytes(data)


class Hub:
    def __init__(self, clock: MissionClock, tlog: TlogWriter | None = None,
                 sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.clock = clock
        self.tlog = tlog
        self._sink = _Capture()
        self.encoder = MAV.MAVLink(self._sink, srcSystem=sysid, srcComponent=compid)
        self.transports: list[Transport] = []
        self.routes: dict[int, Route] = {}
        self._parsers: dict[tuple[int, Address], MAV.MAVLink] = {}
        self._subscribers: list[Callable[[Any], None]] = []
        self._active: list[tuple[Transaction, asyncio.Future]] = []
        self._last_sent: dict[int, float] = {}   # id(transaction) -> wall time it last sent
        self._ticker: asyncio.Task | None = None
        self.sent = 0
        self.received = 0
        self.bad_packets = 0

    # -- links -------------------------------------------------------------
    async def connect(self, url: str) -> Transport:
        transport = await open_transport(url, self._on_datagram)
        self.transports.append(transport)
        if self._ticker is None:
            self._ticker = asyncio.get_running_loop().create_task(self._tick_loop())
        return transport

    async def close(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
            try:
                await self._ticker
            except asyncio.CancelledError:
                pass
            self._ticker = None
        for t in self.transports:
            t.close()
        for _, fut in self._active:
            if not fut.done():
                fut.cancel()
        self._active.clear()

    def subscribe(self, callback: Callable[[Any], None]) -> None:
        self._subscribers.append(callback)

    # -- receive -----------------------------------------------------------
    def _parser(self, transport: Transport, address: Address | None) -> MAV.MAVLink:
        key = (id(transport), address)
        parser = self._parsers.get(key)
        if parser is None:
            parser = MAV.MAVLink(None)
            parser.robust_parsing = True
            self._parsers[key] = parser
        return parser

    def _on_datagram(self, transport: Transport, data: bytes, address: Address | None) -> None:
        try:
            messages = self._parser(transport, address).parse_buffer(data) or []
        except Exception:   # pymavlink raises on some corrupt input even when robust
            self.bad_packets += 1
            return
        now = self.clock.now()
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                self.bad_packets += 1
                continue
            self.received += 1
            if self.tlog is not None:
                self.tlog.write(msg.get_msgbuf())
            src = msg.get_srcSystem()
            if msg.get_srcComponent() == AUTOPILOT_COMPID and 0 < src < 255:
                route = self.routes.get(src)
                if route is None or route.transport is not transport or route.address != address:
                    if route is not None:
                        log.info("sysid %d moved to %s %s", src, transport.name, address)
                    self.routes[src] = Route(transport, address, now)
                else:
                    route.last_heard = now
            for txn, _ in list(self._active):
                if txn.target_system == src and not txn.done:
                    self._send_all(src, txn.handle(msg, now))
            for callback in self._subscribers:
                callback(msg)
        self._reap()

    # -- send --------------------------------------------------------------
    def pack(self, msg) -> bytes:
        self.encoder.send(msg)
        return self._sink.buf

    def send(self, sysid: int, msg) -> bool:
        """Send `msg` to vehicle `sysid` along its learned route."""
        route = self.routes.get(sysid)
        if route is None:
            return False
        data = self.pack(msg)
        route.transport.send(data, route.address)
        self.sent += 1
        if self.tlog is not None:
            self.tlog.write(data)
        return True

    def _send_all(self, sysid: int, messages: list) -> None:
        for m in messages:
            self.send(sysid, m)

    # -- transactions ----------------------------------------------------------
    async def run(self, txn: Transaction):
        """Start a protocol transaction and wait for its outcome."""
        fut: asyncio.Future = asyncio.get_running_loop().create_future()
        self._active.append((txn, fut))
        self._last_sent[id(txn)] = time.monotonic()
        self._send_all(txn.target_system, txn.start(self.clock.now()))
        self._reap()
        return await fut

    def in_flight(self, kind: type) -> int:
        """How many transactions of this kind are still running."""
        return sum(1 for txn, _ in self._active if isinstance(txn, kind) and not txn.done)

    def _reap(self) -> None:
        still = []
        for txn, fut in self._active:
            if txn.done:
                if not fut.done():
                    fut.set_result(txn.outcome)
                self._last_sent.pop(id(txn), None)
            else:
                still.append((txn, fut))
        self._active = still

    async def _tick_loop(self) -> None:
        while True:
            await asyncio.sleep(TICK_WALL)
            if not self._active:
                continue
            now, wall = self.clock.now(), time.monotonic()
            for txn, _ in list(self._active):
                if not txn.done and wall - self._last_sent.get(id(txn), 0.0) >= MIN_RESEND_WALL:
                    out = txn.tick(now)
                    if out:
                        self._last_sent[id(txn)] = wall
                    self._send_all(txn.target_system, out)
            self._reap()
