"""Byte transports under the hub: a small interface (send bytes to a peer,
deliver bytes received) with UDP, TCP and serial implementations, so the
hub's routing and the protocol clients above it never touch sockets.

Connection strings follow pymavlink: `udpin:HOST:PORT` listens (the planner's
default, one port for the whole fleet), `udpout:HOST:PORT` talks to one
endpoint, `tcp:HOST:PORT` connects (and reconnects) to a TCP server such as
ArduPilot SITL's 5760, `tcpin:HOST:PORT` accepts TCP clients, and a device
path `/dev/ttyUSB0[,BAUD]` (or `serial:/dev/ttyUSB0[:BAUD]`) opens a radio.
"""
from __future__ import annotations

import asyncio
import socket
from dataclasses import dataclass
from typing import Callable, Protocol

from ..errors import MavcoopError

Address = tuple[str, int]
RECEIVE_BUFFER = 4 << 20   # bytes (the kernel caps it at net.core.rmem_max)
RECONNECT_WALL = 1.0       # seconds between TCP reconnection attempts
DEFAULT_BAUD = 57600
Receiver = Callable[["Transport", bytes, "Address | None"], None]


class ConnectionStringError(MavcoopError):
    pass


@dataclass(frozen=True)
class Endpoint:
    kind: str   # "udpin" | "udpout" | "tcp" | "tcpin" | "serial"
    host: str   # host, or the device path for serial
    port: int   # port, or the baud rate for serial

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.host},{self.port}"
        return f"{self.kind}:{self.host}:{self.port}"


def _host_port(url: str, kind: str, rest: str) -> Endpoint:
    host, sep, port = rest.lstrip("/").rpartition(":")
    if not sep or not host:
        raise ConnectionStringError(f"connection {url!r}: expected {kind}:HOST:PORT")
    try:
        number = int(port)
    except ValueError:
        raise ConnectionStringError(f"connection {url!r}: port {port!r} is not a number") from None
    if not 0 <= number <= 65535:
        raise ConnectionStringError(f"connection {url!r}: port {number} out of range")
    return Endpoint(kind, host, number)


def _serial(url: str, device: str, baud: str | None) -> Endpoint:
    try:
        rate = int(baud) if baud else DEFAULT_BAUD
    except ValueError:
        raise ConnectionStringError(f"connection {url!r}: baud rate {baud!r} is not a number") from None
    if rate <= 0:
        raise ConnectionStringError(f"connection {url!r}: baud rate must be positive")
    return Endpoint("serial", device, rate)


def parse_connection(url: str) -> Endpoint:
    """A pymavlink-style connection string -> Endpoint, or a clear error."""
    text = url.strip()
    prefixes = {"udpin:": "udpin", "udp:": "udpin", "udpout:": "udpout",
                "tcpin:": "tcpin", "tcp:": "tcp"}
    for prefix, kind in prefixes.items():
        if text.startswith(prefix):
            return _host_port(url, kind, text[len(prefix):])
    if text.startswith("serial:"):
        device, _, baud = text[len("serial:"):].partition(":")
        return _serial(url, device, baud or None)
    if text.startswith("/dev/") or text.upper().startswith("COM"):
        device, _, baud = text.partition(",")
        return _serial(url, device, baud or None)
    raise ConnectionStringError(
        f"connection {url!r}: unsupported; use udpin:HOST:PORT, udpout:HOST:PORT, "
        f"tcp:HOST:PORT, tcpin:HOST:PORT or a serial device /dev/ttyX[,BAUD]")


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
        where = {"local_addr": (ep.host, ep.port)} if ep.kind == "udpin" else {
            "remote_addr": (ep.host, ep.port)}
        try:
            self._transport, _ = await loop.create_datagram_endpoint(
                lambda: _Datagrams(self), family=socket.AF_INET, **where)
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


class _Stream(asyncio.Protocol):
    def __init__(self, owner, address: Address | None) -> None:
        self.owner = owner
        self.address = address
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport
        self.owner._connected(self)

    def data_received(self, data: bytes) -> None:
        self.owner.receiver(self.owner, data, self.address)

    def connection_lost(self, exc) -> None:
        self.owner._lost(self)


class TcpClientTransport:
    """`tcp:HOST:PORT`: a TCP client that reconnects when the link drops (a
    radio bridge or an autopilot restarting), so the planner rides it out."""

    def __init__(self, endpoint: Endpoint, receiver: Receiver) -> None:
        self.endpoint = endpoint
        self.name = str(endpoint)
        self.receiver = receiver
        self._stream: _Stream | None = None
        self._task: asyncio.Task | None = None
        self._closing = False
        self._up = asyncio.Event()

    async def open(self) -> "TcpClientTransport":
        try:
            await self._connect()
        except OSError as exc:
            raise ConnectionStringError(f"connection {self.endpoint}: {exc.strerror or exc}") from None
        return self

    async def _connect(self) -> None:
        loop = asyncio.get_running_loop()
        await loop.create_connection(lambda: _Stream(self, None), self.endpoint.host,
                                     self.endpoint.port)

    def _connected(self, stream: _Stream) -> None:
        self._stream = stream
        self._up.set()

    def _lost(self, stream: _Stream) -> None:
        if self._stream is stream:
            self._stream = None
            self._up.clear()
        if not self._closing and self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._reconnect())

    async def _reconnect(self) -> None:
        try:
            while not self._closing and self._stream is None:
                await asyncio.sleep(RECONNECT_WALL)
                try:
                    await self._connect()
                except OSError:
                    continue
        finally:
            self._task = None

    def send(self, data: bytes, address: Address | None) -> None:
        if self._stream is not None and self._stream.transport is not None:
            self._stream.transport.write(data)

    def close(self) -> None:
        self._closing = True
        if self._task is not None:
            self._task.cancel()
        if self._stream is not None and self._stream.transport is not None:
            self._stream.transport.close()


class TcpServerTransport:
    """`tcpin:HOST:PORT`: accepts TCP clients; each is its own peer."""

    def __init__(self, endpoint: Endpoint, receiver: Receiver) -> None:
        self.endpoint = endpoint
        self.name = str(endpoint)
        self.receiver = receiver
        self._server: asyncio.base_events.Server | None = None
        self._streams: dict[Address, _Stream] = {}

    async def open(self) -> "TcpServerTransport":
        loop = asyncio.get_running_loop()

        def factory() -> _Stream:
            return _Stream(self, None)
        try:
            self._server = await loop.create_server(factory, self.endpoint.host, self.endpoint.port)
        except OSError as exc:
            raise ConnectionStringError(f"connection {self.endpoint}: {exc.strerror or exc}") from None
        return self

    def _connected(self, stream: _Stream) -> None:
        peer = stream.transport.get_extra_info("peername") if stream.transport else None
        stream.address = (peer[0], peer[1]) if peer else None
        if stream.address is not None:
            self._streams[stream.address] = stream

    def _lost(self, stream: _Stream) -> None:
        if stream.address is not None:
            self._streams.pop(stream.address, None)

    def send(self, data: bytes, address: Address | None) -> None:
        stream = self._streams.get(address) if address is not None else None
        if stream is not None and stream.transport is not None:
            stream.transport.write(data)

    def close(self) -> None:
        for stream in list(self._streams.values()):
            if stream.transport is not None:
                stream.transport.close()
        if self._server is not None:
            self._server.close()


class SerialTransport:
    """A serial radio or a USB autopilot, read without blocking the loop."""

    def __init__(self, endpoint: Endpoint, receiver: Receiver) -> None:
        self.endpoint = endpoint
        self.name = str(endpoint)
        self.receiver = receiver
        self._port = None

    async def open(self) -> "SerialTransport":
        try:
            import serial  # pyserial
        except ImportError:
            raise ConnectionStringError(
                f"connection {self.endpoint}: serial links need pyserial (pip install pyserial)") from None
        try:
            self._port = serial.Serial(self.endpoint.host, self.endpoint.port, timeout=0)
        except (OSError, serial.SerialException) as exc:
            raise ConnectionStringError(f"connection {self.endpoint}: {exc}") from None
        asyncio.get_running_loop().add_reader(self._port.fileno(), self._readable)
        return self

    def _readable(self) -> None:
        try:
            data = self._port.read(4096)
        except OSError:
            return
        if data:
            self.receiver(self, data, None)

    def send(self, data: bytes, address: Address | None) -> None:
        if self._port is not None:
            try:
                self._port.write(data)
            except OSError:
                pass

    def close(self) -> None:
        if self._port is not None:
            try:
                asyncio.get_running_loop().remove_reader(self._port.fileno())
            except (RuntimeError, ValueError):
                pass
            self._port.close()
            self._port = None


async def open_transport(url: str, receiver: Receiver) -> Transport:
    endpoint = parse_connection(url)
    kinds = {"udpin": UdpTransport, "udpout": UdpTransport, "tcp": TcpClientTransport,
             "tcpin": TcpServerTransport, "serial": SerialTransport}
    return await kinds[endpoint.kind](endpoint, receiver).open()
