"""UDP link: one socket per (vehicle, destination), MAVLink 2 framing on send, one
parser per peer address, and learned peers (whoever sent us a valid MAVLink
datagram recently also gets everything we send)."""
from __future__ import annotations

import asyncio
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from .signing import VehicleSigning

PEER_TTL_WALL = 10.0   # wall seconds a silent peer stays subscribed


def _parser() -> mav.MAVLink:
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    return parser


def _parse(entry: list, data: bytes) -> list:
    """Parse one datagram with the peer's parser (entry[0]). A frame may span
    datagrams, so the parser keeps state; but when it still waits for the rest
    of a frame (perhaps a forged length byte) and a datagram that starts a frame
    parses on its own, the wait was for garbage: start afresh, or hostile
    input could swallow the next few hundred bytes of real commands."""
    if entry[0].buf_len() and data[:1] in (b"\xfd", b"\xfe"):
        fresh = _parser()
        msgs = fresh.parse_buffer(data) or []
        if any(m.get_type() != "BAD_DATA" for m in msgs):
            entry[0] = fresh
            return msgs
    return entry[0].parse_buffer(data) or []


class Link(asyncio.DatagramProtocol):
    def __init__(self, name: str, sysid: int, dest: tuple[str, int] | None,
                 on_message: Callable[[object, "Link"], None], wall: Callable[[], float],
                 signing: VehicleSigning | None = None) -> None:
        self.name, self.sysid, self.dest = name, sysid, dest
        self.signing = signing     # shared by the vehicle's links: one stream table
        self.on_message = on_message
        self.wall = wall
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.peers: dict[tuple, list] = {}     # addr -> [parser, last_seen_wall]
        self.transport: asyncio.DatagramTransport | None = None
        self.local: tuple | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport
        self.local = transport.get_extra_info("sockname")

    def datagram_received(self, data: bytes, addr) -> None:
        entry = self.peers.get(addr)
        if entry is None:
            entry = [_parser(), None]
        try:
            msgs = _parse(entry, data)
        except Exception:
            return
        # unknown ids come up CRC-unchecked (no CRC_EXTRA): garbage, as MAVLink's C library treats them
        valid = [m for m in msgs if m.get_type() != "BAD_DATA" and not isinstance(m, mav.MAVLink_unknown)]
        if self.signing is not None:   # unsigned, forged or replayed: as if never heard, peer not learned
            valid = [m for m in valid if self.signing.allows(m)]
        if not valid:
            return
        entry[1] = self.wall()
        self.peers[addr] = entry
        for m in valid:
            self.on_message(m, self)

    def error_received(self, exc) -> None:   # ICMP port unreachable etc.: nobody listening yet
        pass

    def targets(self) -> set:
        now = self.wall()
        out = {self.dest} if self.dest else set()
        for addr, (_, seen) in list(self.peers.items()):
            if seen is not None and now - seen <= PEER_TTL_WALL:
                out.add(addr)
            elif seen is not None:
                del self.peers[addr]
        return out

    def send(self, msgs: list) -> None:
        if not msgs or self.transport is None:
            return
        tg = self.targets()
        for m in msgs:
            if self.signing is not None:
                self.signing.sign_next(self.mav)
            buf = m.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
            for t in tg:
                try:
                    self.transport.sendto(buf, t)
                except OSError:
                    pass

    def describe(self) -> str:
        loc = f"{self.local[0]}:{self.local[1]}" if self.local else "?"
        return f"{self.name}={loc}->{self.dest[0]}:{self.dest[1]}" if self.dest else f"{self.name}={loc}"


def send_all(links: list[Link], msgs: list, first: Link | None = None) -> None:
    """Send msgs on every link of one vehicle, packing each message once.

    The links of a vehicle share one header (sysid, compid 1, MAVLink 2, signed or not),
    so the same bytes go to every link and peer; the sequence number is the first
    link's and counts per vehicle, not per link (MAVLink allows this; a receiver
    sees no gaps on any link because every message goes to all of them).
    `first`: the link an answer's request came in on goes first (ArduPilot
    answers on that channel alone), so a client on a later link does not wait
    for sends to the others, to a port nobody may be listening on."""
    if not msgs or not links:
        return
    order = links if first is None or first is links[0] else [first] + [ln for ln in links if ln is not first]
    sinks = [(ln.transport.sendto, t) for ln in order if ln.transport is not None for t in ln.targets()]
    if not sinks:
        return
    packer, signing = links[0].mav, links[0].signing
    for m in msgs:
        if signing is not None:
            signing.sign_next(packer)
        buf = m.pack(packer)
        packer.seq = (packer.seq + 1) % 256
        for sendto, t in sinks:
            try:
                sendto(buf, t)
            except OSError:
                pass
