"""Byte transports under the hub: a small interface (send a datagram to a peer,
deliver datagrams received) with UDP implementations, so that the hub's routing
and the protocol clients above it never touch sockets.

Connection strings follow pymavlink: `udpin:HOST:PORT` listens (the planner's
default, one port for the whole fleet), `udpout:HOST:PORT` talks to one
endpoint.
"""
from __future__ import annotations

import asyncio
import socket
from dataclasses import dataclass
from typing import Callable, Protocol

from ..errors import MavcoopError

Address = tuple[str, int]
RECEIVE_BUFFER = 4 << 20   # bytes (the kernel caps it at net.core.rmem_max)
Receiver = Callable[["Transport", bytes, Address], None]


class ConnectionStringError(MavcoopError):
    pass


@dataclass(frozen=True)
class Endpoint:
    kind: str   # "udpin" | "udpout"
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_connection(url: str) -> Endpoint:
    """`udpin:127.0.0.1:14550` -> Endpoint; a clear error names what is wrong."""
    text = url.strip()
    for prefix in ("udpin:", "udpout:", "udp:"):
        if text.startswith(prefix):
            kind = "udpout" if prefix == "udpout:" else "udpin"
            rest = text[len(prefix):].lstrip("/")
            host, sep, port = rest.rpartition(":")
            if not sep or not host:
                raise ConnectionStringError(f"connection {url!r}: expected {kind}:HOST:PORT")
            try:
                number = int(port)
            except ValueError:
                raise ConnectionStringError(f"connection {url!r}: port {port!r} is not a number") from None
            if not 0 <= number <= 65535:
                raise ConnectionStringError(f"connection {url!r}: port {number} out of range")
            return Endpoint(kind, host, number)
    raise ConnectionStringError(
        f"connection {url!r}: unsupported; use udpin:HOST:PORT or udpout:HOST:PORT")


class Transport(Protocol):
    name: str

    def send(self, data: bytes, address: Address | None) -> None: ...
    def close(self) -> None: ...


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, owner: "UdpTransport") -> None:
        self.owner = owner

    def datagram_received(self, data: bytes, addr) -> None:
        self.owner.receiver(self.owner, data, (addr[0], addr[1]))

    def error_received(self, exc: Exception) -> None:  # ICMP port unreachable etc.
        self.owner.errors += 1


class UdpTransport:
    """One UDP socket. `udpin` binds and answers each peer at its address;
    `udpout` sends to its one remote endpoint."""

    def __init__(self, endpoint: Endpoint, receiver: Receiver) -> None:
        self.endpoint = endpoint
        self.name = str(endpoint)
        self.receiver = receiver
        self.errors = 0
        self._transport: asyncio.DatagramTransport | None = None

    async def open(self) -> "UdpTransport":
        loop = asyncio.get_running_loop()
        ep = self.endpoint
        try:
            if ep.kind == "udpin":
                self._transport, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagrams(self), local_addr=(ep.host, ep.port),
                    family=socket.AF_INET)
            else:
                self._transport, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagrams(self), remote_addr=(ep.host, ep.port),
                    family=socket.AF_INET)
        except OSError as exc:
            raise ConnectionStringError(f"connection {ep}: {exc.strerror or exc}") from None
        sock = self._transport.get_extra_info("socket")
        if sock is not None:
            # A whole fleet's telemetry arrives on this one socket: give the
            # kernel room to hold a burst while the event loop is busy.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
        return self

    @property
    def local_address(self) -> Address:
        assert self._transport is not None
        host, port = self._transport.get_extra_info("sockname")[:2]
        return host, port

    def send(self, data: bytes, address: Address | None) -> None:
        if self._transport is None or self._transport.is_closing():
            return
        if self.endpoint.kind == "udpout":
            self._transport.sendto(data)
        elif address is not None:
            self._transport.sendto(data, address)

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
