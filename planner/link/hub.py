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
import struct
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from ..clock import MissionClock
from .fastpath import decode_single, peek_transfer
from .signing import Signing
from .tlog import TlogWriter
from .transport import Address, Transport, open_transport
from .wire import AUTOPILOT_COMPID, GCS_COMPID, GCS_SYSID, MAV, frame_crc, payload_v2

log = logging.getLogger(__name__)
TICK_WALL = 0.005   # how often transactions are ticked, wall seconds
# A ground station's HEARTBEAT, 1 Hz of mission time: ArduPilot's and PX4's
# GCS (datalink) failsafes watch for it once they have heard the GCS at all.
HEARTBEAT_PERIOD = 1.0
# A resend waits at least this long in wall time, whatever the speedup: the
# round trip it waits for is real time (scheduling, sockets), and at 20x a
# mission-time timeout of 1 s is only 50 ms, less than a loaded machine can
# promise. At 1x every protocol timeout is far longer than this.
MIN_RESEND_WALL = 0.15
# A transaction may set its own (`min_resend_wall`): TCAS's advisory
# commands do (planner.runtime.avoidance).
# Mission s a vehicle's route must have been silent before another address
# may take its sysid over (three missed heartbeats); until then the other
# sender's frames are ignored (Hub._learn_route).
ROUTE_HOLD = 3.0
# Answer a mission transfer's step before decoding the frame that asks for it
# (Hub._answer_early): the vehicle starts on it 5-8 us sooner, which pays when
# it runs on a core of its own. When every core is busy (2 cores, load 4-5)
# the scheduler puts the woken vehicle beside the planner's bookkeeping and
# 1000-item transfers measured 5-10 % slower; False restores the old order.
ANSWER_EARLY = True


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


_FRAME_HEADER = struct.Struct("<BBBBBBBHB")   # MAVLink 2: magic, len, flags x2, seq, sysid, compid, msgid
_CRC = struct.Struct("<H")


def frame_v2(msg, seq: int, sysid: int, compid: int) -> bytes:
    """The unsigned MAVLink 2 frame pymavlink's MAVLink.send() would write
    for `msg`: the message's own generated pack() builds the payload, the
    framing (zero truncation, header, CRC with CRC_EXTRA) is done here in a
    few C calls instead of pymavlink's Python loops. About a third of the
    CPU of a mission item's round trip through the planner went there.
    Byte for byte pymavlink's frame (tests/test_hub_framing.py)."""
    body = payload_v2(msg)
    kind = type(msg)   # the class's id: COLLISION has a field called id
    header = _FRAME_HEADER.pack(MAV.PROTOCOL_MARKER_V2, len(body), 0, 0, seq, sysid, compid,
                                kind.id & 0xFFFF, kind.id >> 16)
    return header + body + _CRC.pack(frame_crc(header[1:] + body + bytes((kind.crc_extra,))))


class _Capture:
    """File-like sink for pymavlink's encoder: `MAVLink.send()` writes here."""

    def __init__(self) -> None:
        self.buf = b""

    def write(self, data: bytes) -> None:
        self.buf = bytes(data)


def _one_remote_end(transport: Transport) -> bool:
    """A link that can send before it has heard anyone (not udpin/tcpin)."""
    endpoint = getattr(transport, "endpoint", None)
    return endpoint is not None and endpoint.kind not in ("udpin", "tcpin")


class Hub:
    def __init__(self, clock: MissionClock, tlog: TlogWriter | None = None,
                 sysid: int = GCS_SYSID, compid: int = GCS_COMPID,
                 signing: Signing | None = None) -> None:
        self.clock = clock
        self.tlog = tlog
        self.sysid, self.compid = sysid, compid
        self.signing = signing   # when set: sign everything, drop what is not signed by the key
        self._sink = _Capture()
        self.encoder = MAV.MAVLink(self._sink, srcSystem=sysid, srcComponent=compid)
        self.sysid, self.compid = sysid, compid
        self.transports: list[Transport] = []
        self.routes: dict[int, Route] = {}
        self._parsers: dict[tuple[int, Address], MAV.MAVLink] = {}
        self._subscribers: list[Callable[[Any], None]] = []
        self._taps: list[Callable[[Any], None]] = []
        self._active: list[tuple[Transaction, asyncio.Future]] = []
        # the same transactions by vehicle: each message is offered only to its own
        self._by_target: dict[int, list[Transaction]] = {}
        self._last_sent: dict[int, float] = {}   # id(transaction) -> wall time it last sent
        self._ticker: asyncio.Task | None = None
        self._beater: asyncio.Task | None = None
        self.sent = 0
        self.received = 0
        self.bad_packets = 0
        self.unauthenticated = 0   # frames dropped by signing (unsigned, wrong key, replayed)
        self.not_for_us = 0   # addressed to another system or component: ignored
        self.sysid_conflicts = 0   # frames from a second sender of a live vehicle's sysid: ignored
        self._impostors: set[tuple[int, int, Address | None]] = set()   # (sysid, transport, address)

    # -- links -------------------------------------------------------------
    async def connect(self, url: str) -> Transport:
        transport = await open_transport(url, self._on_datagram)
        self.transports.append(transport)
        if self._ticker is None:
            loop = asyncio.get_running_loop()
            self._ticker = loop.create_task(self._tick_loop(), name="Hub._tick_loop")
            self._beater = loop.create_task(self._heartbeat_loop(), name="Hub._heartbeat_loop")
        return transport

    @property
    def loops(self) -> tuple[asyncio.Task, ...]:
        """The hub's own background tasks (resends and timeouts, heartbeats),
        for a caller that must notice when one dies."""
        return tuple(t for t in (self._ticker, self._beater) if t is not None)

    async def close(self) -> None:
        for task in (self._ticker, self._beater):
            if task is not None:
                task.cancel()
        # a loop that died of an exception was reported by whoever watched it
        await asyncio.gather(*self.loops, return_exceptions=True)
        self._ticker = self._beater = None
        active = list(self._active)
        for txn, _ in active:
            self.cancel(txn, "the planner closed its links")   # told on the wire while it still can
        for t in self.transports:
            t.close()
        for _, fut in active:
            if not fut.done():
                fut.cancel()
        self._active.clear()
        self._by_target.clear()

    def tap(self, callback: Callable[[Any], None]) -> None:
        """`callback(msg)` for every authenticated frame heard, including
        those addressed to another ground station (a forwarder relays them)."""
        self._taps.append(callback)

    def subscribe(self, callback: Callable[[Any], None]) -> None:
        self._subscribers.append(callback)

    # -- receive -----------------------------------------------------------
    @staticmethod
    def _new_parser() -> MAV.MAVLink:
        parser = MAV.MAVLink(None)
        parser.robust_parsing = True
        return parser

    def _parse(self, transport: Transport, address: Address | None, data: bytes) -> list:
        """One parser per peer, as frames may span datagrams (or TCP reads). When the
        parser still waits for the rest of a frame (a forged length byte, say) and
        this chunk starts a frame that parses on its own, the wait was for garbage:
        start afresh rather than let it swallow the next few hundred real bytes."""
        key = (id(transport), address)
        parser = self._parsers.get(key)
        if self.signing is None and (parser is None or not parser.buf_len()):
            hot = decode_single(data)
            if hot is not None:
                return [hot]
        if parser is None:
            parser = self._parsers[key] = self._new_parser()
        elif parser.buf_len() and data[:1] in (b"\xfd", b"\xfe"):
            fresh = self._new_parser()
            messages = fresh.parse_buffer(data) or []
            if any(m.get_type() != "BAD_DATA" for m in messages):
                self._parsers[key] = fresh
                return messages
        # parse_buffer() without its second parse_char() when the datagram
        # held exactly one frame (nearly always on UDP): the same messages
        first = parser.parse_char(data)
        if first is None:
            return []
        messages = [first]
        while parser.buf_len():
            more = parser.parse_char(b"")
            if more is None:
                break
            messages.append(more)
        return messages

    def _answer_early(self, transport: Transport, data: bytes, address: Address | None):
        """Send a transfer's next step before the datagram that asks for it is
        decoded, when every check that must come before acting on it can be
        made on its bytes: one unsigned frame with a good CRC (no signing
        configured), from the autopilot at its vehicle's route, addressed to
        us, for the one transaction in flight with that vehicle, whose answer
        prefetch has packed (`quick`). Returns (message, frame) sent, or
        None: then nothing was sent and the datagram takes the usual path,
        which runs in full either way (routes, tlog, taps, handle, prefetch,
        subscribers). The vehicle's round trip starts ~10 us sooner."""
        peek = peek_transfer(data)
        if peek is None:
            return None
        msgid, src, comp, seq, target_system, target_component, mission_type = peek
        txns = self._by_target.get(src)
        route = self.routes.get(src)
        if (txns is None or len(txns) != 1 or route is None or comp != AUTOPILOT_COMPID
                or route.transport is not transport or route.address != address
                or target_system not in (0, self.sysid) or target_component not in (0, self.compid)):
            return None
        parser = self._parsers.get((id(transport), address))
        if parser is not None and parser.buf_len():
            return None   # the peer's parser holds part of a frame: let it decide
        quick = getattr(txns[0], "quick", None)
        reply = quick(msgid, seq, src, comp, mission_type) if quick is not None else None
        if reply is None:
            return None
        frame = self.pack(reply)
        transport.send(frame, address)
        self.sent += 1
        return reply, frame

    def _on_datagram(self, transport: Transport, data: bytes, address: Address | None) -> None:
        early = self._answer_early(transport, data, address) if (
            ANSWER_EARLY and self.signing is None and self._by_target) else None
        try:
            messages = self._parse(transport, address, data)
        except Exception:   # pymavlink raises on some corrupt input even when robust
            self.bad_packets += 1
            messages = []
        now = self.clock.now()
        finished = False
        for msg in messages:
            if msg.get_type() == "BAD_DATA" or isinstance(msg, MAV.MAVLink_unknown):
                # an id this dialect lacks has no CRC_EXTRA, so pymavlink hands it up
                # unchecked: garbage could claim any sysid (the C library drops it)
                self.bad_packets += 1
                continue
            if self.signing is not None and not self.signing.accept(msg):
                self.unauthenticated += 1   # before routes, tlog and subscribers: as if never heard
                continue
            src = msg.get_srcSystem()
            if not self._learn_route(msg, src, transport, address, now):
                self.sysid_conflicts += 1   # before tlog and subscribers: as if never heard
                continue
            self.received += 1
            if self.tlog is not None:
                self.tlog.write(msg.get_msgbuf())
            for tap in self._taps:
                tap(msg)     # every vehicle frame, whoever it is for (--forward)
            if not self._for_us(msg):
                # Another GCS's conversation with a vehicle (MAVLink routing
                # forwards it to every link): never ours to answer or act on.
                self.not_for_us += 1
                continue
            for txn in tuple(self._by_target.get(src, ())):
                if not txn.done:
                    out = txn.handle(msg, now)
                    if early is not None and out and out[0] is early[0]:
                        # sent already: recorded now, after the frame it answers
                        if self.tlog is not None:
                            self.tlog.write(early[1])
                        out, early = out[1:], None
                    self._send_all(src, out)
                    finished |= txn.done
                    # the answer is out: ready the next one while the vehicle works
                    ahead = getattr(txn, "prefetch", None)
                    if ahead is not None and not txn.done:
                        ahead()
            for callback in self._subscribers:
                callback(msg)
        if early is not None:   # quick() promised handle()'s answer: a bug if not
            log.error("answered %s early but the transaction did not", early[0].get_type())
            if self.tlog is not None:
                self.tlog.write(early[1])
        if finished:
            self._reap()

    def _learn_route(self, msg, src: int, transport: Transport, address: Address | None,
                     now: float) -> bool:
        """Learn or keep `src`'s route from its autopilot's frames; False
        for a frame claiming a sysid whose vehicle is live at another
        address. Two senders with one sysid (a second fleet's vehicle on a
        reused port, a misconfigured vehicle) would otherwise pull the route
        to and fro, and an upload's items would go half to each. The route
        moves only once its old address has been silent for ROUTE_HOLD s
        (a vehicle that really moved: a new link, a restarted router)."""
        key = (src, id(transport), address)
        if msg.get_srcComponent() != AUTOPILOT_COMPID or not 0 < src < 255:
            return key not in self._impostors
        route = self.routes.get(src)
        if route is not None and route.transport is transport and route.address == address:
            route.last_heard = now
            return True
        if route is not None and now - route.last_heard < ROUTE_HOLD:
            if key not in self._impostors:
                log.warning("sysid %d also heard from %s %s while live at %s %s: ignored",
                            src, transport.name, address, route.transport.name, route.address)
                self._impostors.add(key)
            return False
        if route is not None:
            log.info("sysid %d moved to %s %s", src, transport.name, address)
        self._impostors.discard(key)
        self._impostors = {k for k in self._impostors if k[0] != src} | (
            {(src, id(route.transport), route.address)} if route is not None else set())
        self.routes[src] = Route(transport, address, now)
        return True

    def _for_us(self, msg) -> bool:
        """Broadcast (target 0) or addressed to this GCS; messages without a
        target (telemetry) are for everyone. MAVSDK drops a COMMAND_ACK whose
        non-zero target ids are not its own; the same holds for every reply."""
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.sysid):
            return False
        return getattr(msg, "target_component", 0) in (0, self.compid)

    # -- send --------------------------------------------------------------
    def pack(self, msg) -> bytes:
        if self.signing is not None:
            self.signing.prepare(self.encoder)
            self.encoder.send(msg)
            return self._sink.buf
        enc = self.encoder
        data = frame_v2(msg, enc.seq, enc.srcSystem, enc.srcComponent)
        enc.seq = (enc.seq + 1) % 256
        return data

    def send(self, sysid: int, msg) -> bool:
        """Send `msg` to vehicle `sysid` along its learned route."""
        if sysid not in self.routes:
            return False
        return self.send_raw(sysid, self.pack(msg))

    def send_raw(self, sysid: int, data: bytes) -> bool:
        """Send a packed frame (ours, or one relayed from a forwarded
        ground station) to vehicle `sysid` along its learned route."""
        route = self.routes.get(sysid)
        if route is None:
            return False
        route.transport.send(data, route.address)
        self.sent += 1
        if self.tlog is not None:
            self.tlog.write(data)
        return True

    def broadcast(self, msg) -> int:
        """Send `msg` once along every distinct route; see broadcast_raw."""
        return self.broadcast_raw(self.pack(msg))

    def broadcast_raw(self, data: bytes) -> int:
        """Send a frame with no target (or target 0) once along every
        distinct route (vehicles behind one router share one), as MAVLink
        routing forwards broadcasts, and down every link to one fixed remote
        end (`udpout`, `tcp`, serial) that has no route yet: a vehicle or
        router that only listens learns where the planner is from this.
        Returns how many datagrams went out."""
        places = {(id(r.transport), r.address): (r.transport, r.address) for r in self.routes.values()}
        routed = {id(r.transport) for r in self.routes.values()}
        for t in self.transports:
            if id(t) not in routed and _one_remote_end(t):
                places[(id(t), None)] = (t, None)
        for transport, address in places.values():
            transport.send(data, address)
        self.sent += len(places)
        if places and self.tlog is not None:
            self.tlog.write(data)
        return len(places)

    async def _heartbeat_loop(self) -> None:
        beat = MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0,
                                             MAV.MAV_STATE_ACTIVE, 3)
        while True:
            self.broadcast(beat)
            await self.clock.sleep(HEARTBEAT_PERIOD)

    def _send_all(self, sysid: int, messages: list) -> None:
        for m in messages:
            self.send(sysid, m)

    # -- transactions ----------------------------------------------------------
    async def run(self, txn: Transaction):
        """Start a protocol transaction and wait for its outcome."""
        fut: asyncio.Future = asyncio.get_running_loop().create_future()
        self._track(txn, fut)
        self._send_all(txn.target_system, txn.start(self.clock.now()))
        self._reap()
        try:
            return await fut
        except asyncio.CancelledError:
            self.cancel(txn, "its caller was cancelled")
            raise

    def cancel(self, txn: Transaction, why: str) -> None:
        """Stop a transaction in flight: it is no longer ticked nor offered
        messages, and one that can tell its vehicle (a mission transfer's
        MISSION_ACK CANCELLED) does. Left running, a cancelled caller's
        upload went on unseen and could complete (or stop half-way) with
        nobody to record it."""
        if not txn.done:
            stop = getattr(txn, "cancel", None)
            if stop is not None:
                self._send_all(txn.target_system, stop(self.clock.now(), why))
        self._active = [(t, f) for t, f in self._active if t is not txn]
        self._last_sent.pop(id(txn), None)
        mine = self._by_target.get(txn.target_system)
        if mine is not None and txn in mine:
            mine.remove(txn)
            if not mine:
                del self._by_target[txn.target_system]

    def _track(self, txn: Transaction, fut: asyncio.Future) -> None:
        """Hold `txn` in flight: ticked, offered its vehicle's messages, and
        `fut` given its outcome."""
        self._active.append((txn, fut))
        self._by_target.setdefault(txn.target_system, []).append(txn)
        self._last_sent[id(txn)] = time.monotonic()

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
                mine = self._by_target.get(txn.target_system)
                if mine is not None:
                    mine.remove(txn)
                    if not mine:
                        del self._by_target[txn.target_system]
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
                floor = getattr(txn, "min_resend_wall", MIN_RESEND_WALL)
                if not txn.done and wall - self._last_sent.get(id(txn), 0.0) >= floor:
                    out = txn.tick(now)
                    if out:
                        self._last_sent[id(txn)] = wall
                    self._send_all(txn.target_system, out)
            self._reap()
