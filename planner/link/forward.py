"""`--forward URL`: share the fleet with another ground station.

Every frame a vehicle sends the planner goes on, byte for byte as received,
to the forward endpoint (QGroundControl, MAVProxy, a second planner), and
what comes back from there is relayed to the vehicle it is addressed to:
by target_system, or to every vehicle when it has none or it is 0 (a GCS
heartbeat), as MAVLink's routing rules say. So a second station can watch
and command the same fleet while the planner flies it, without a router.

The URL is a planner connection string with one change, as in MAVProxy's
`--out`: plain `udp:HOST:PORT` sends to HOST:PORT (udpout), because that is
where the other station listens (QGroundControl on 14550). `udpin:` waits
for the station to send first; `tcp:`, `tcpin:` and serial work as usual.
"""
from __future__ import annotations

import logging

from .hub import Hub
from .transport import Address, Transport, open_transport, parse_connection
from .wire import MAV

log = logging.getLogger(__name__)


def forward_url(url: str) -> str:
    """The forward connection string as the transports take it (checked)."""
    text = url.strip()
    if text.startswith("udp:"):
        text = "udpout:" + text[len("udp:"):]
    parse_connection(text)
    return text


class Forwarder:
    def __init__(self, hub: Hub, url: str) -> None:
        self.hub = hub
        self.url = forward_url(url)
        self.transport: Transport | None = None
        self._peers: list[Address | None] = []   # where the station answers from
        self._parsers: dict[Address | None, MAV.MAVLink] = {}
        self.forwarded = 0     # frames sent to the station
        self.relayed = 0       # frames from the station sent to vehicles
        self.unroutable = 0    # frames for a sysid the planner has no route to

    async def open(self) -> "Forwarder":
        self.transport = await open_transport(self.url, self._from_station)
        if not self.url.startswith(("udpin:", "tcpin:")):
            self._peers.append(None)   # one fixed peer: the transport knows where
        self.hub.tap(self._from_vehicle)
        return self

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()

    def _from_vehicle(self, msg) -> None:
        if self.transport is None:
            return
        data = msg.get_msgbuf()
        for peer in self._peers:
            self.transport.send(data, peer)
            self.forwarded += 1

    def _from_station(self, transport: Transport, data: bytes, address: Address | None) -> None:
        if address is not None and address not in self._peers:
            self._peers.append(address)
        parser = self._parsers.get(address)
        if parser is None:
            parser = self._parsers[address] = MAV.MAVLink(None)
            parser.robust_parsing = True
        try:
            messages = parser.parse_buffer(data) or []
        except Exception:   # pymavlink raises on some corrupt input even when robust
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                continue
            target = getattr(msg, "target_system", 0)
            raw = msg.get_msgbuf()
            if target:
                if self.hub.send_raw(target, raw):
                    self.relayed += 1
                else:
                    self.unroutable += 1
            elif self.hub.broadcast_raw(raw):
                self.relayed += 1
