"""A lossy UDP link for tests: sits between the SITL fleet and the planner and
drops, duplicates, reorders and delays datagrams at set rates, separately in
each direction, from a seed.

Layout (the PX4 multi-vehicle convention, DESIGN.md "Ports"):

    vehicle 1 ─┐                      ┌─ upstream socket 1 ─┐
    vehicle 2 ─┼─► proxy listen port ─┼─ upstream socket 2 ─┼─► planner udpin port
    vehicle N ─┘   (the SITL's --gcs) └─ upstream socket N ─┘

Every vehicle sends its GCS link to the proxy's one listening port. The proxy
opens one upstream socket per vehicle address (per downstream peer), so the
planner still sees N distinct return addresses and keeps one route per sysid;
whatever the planner sends to upstream socket i goes back to vehicle i.

`Impairment` is the pure part (rates and a seeded RNG -> when each copy of a
datagram is delivered); `LossProxy` is the asyncio edge. Run it as its own
process too:

    python -m tests.lossproxy --listen 127.0.0.1:14551 --target 127.0.0.1:14550 \
        --drop 0.2 --dup 0.05 --reorder 0.1 --delay 0.005 --jitter 0.005 --seed 7

Times (delay, jitter, reorder hold) are wall seconds: the proxy has no clock of
its own to scale, and at --speedup 20 a 10 ms delay is 0.2 s of mission time.
"""
from __future__ import annotations

import argparse
import asyncio
import random
import signal
import sys
from dataclasses import dataclass, field

Address = tuple[str, int]


@dataclass(frozen=True)
class Impairment:
    """Rates for one direction. Each datagram is dropped with `drop`; a kept
    one is sent twice with `dup`; each copy waits `delay` + U(0, `jitter`),
    and with `reorder` an extra `hold` so that later datagrams overtake it."""

    drop: float = 0.0
    dup: float = 0.0
    reorder: float = 0.0
    delay: float = 0.0
    jitter: float = 0.0
    hold: float = 0.02

    def __post_init__(self) -> None:
        for name in ("drop", "dup", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} rate must be within 0..1, got {value}")
        for name in ("delay", "jitter", "hold"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0 s, got {getattr(self, name)}")

    def schedule(self, rng: random.Random) -> list[float]:
        """Delays (s) of the copies to deliver of one datagram; [] = dropped."""
        if rng.random() < self.drop:
            return []
        copies = 2 if rng.random() < self.dup else 1
        out = []
        for _ in range(copies):
            wait = self.delay + (rng.random() * self.jitter if self.jitter else 0.0)
            if self.reorder and rng.random() < self.reorder:
                wait += self.hold * (1.0 + rng.random())
            out.append(wait)
        return out


@dataclass
class Counters:
    received: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    held: int = 0


@dataclass
class Direction:
    """One direction's impairment, its own seeded RNG and its counters."""

    impairment: Impairment
    rng: random.Random
    counters: Counters = field(default_factory=Counters)

    def plan(self) -> list[float]:
        delays = self.impairment.schedule(self.rng)
        c = self.counters
        c.received += 1
        if not delays:
            c.dropped += 1
        c.duplicated += len(delays) > 1
        c.held += sum(d > self.impairment.delay + self.impairment.jitter for d in delays)
        return delays


class _Listen(asyncio.DatagramProtocol):
    def __init__(self, proxy: "LossProxy") -> None:
        self.proxy = proxy

    def datagram_received(self, data: bytes, addr) -> None:
        self.proxy._from_downstream(data, (addr[0], addr[1]))

    def error_received(self, exc) -> None:   # ICMP: a vehicle gone; keep going
        pass


class _Upstream(asyncio.DatagramProtocol):
    def __init__(self, proxy: "LossProxy", peer: Address) -> None:
        self.proxy = proxy
        self.peer = peer
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        self.proxy._from_upstream(self.peer, data)

    def error_received(self, exc) -> None:   # the planner not listening yet
        pass


class LossProxy:
    """`up` impairs vehicle -> planner datagrams, `down` planner -> vehicle."""

    def __init__(self, target: Address, up: Impairment = Impairment(),
                 down: Impairment = Impairment(), seed: int = 0,
                 listen: Address = ("127.0.0.1", 0), drop_types: frozenset[str] = frozenset()) -> None:
        self.target = target
        # vehicle -> planner datagrams holding one of these MAVLink messages
        # are all lost (e.g. MISSION_ITEM_REACHED, which ArduPilot sends once)
        self.drop_types = drop_types
        self.type_dropped = 0
        self._sniffer = None
        self.listen_on = listen
        # Independent streams per direction: changing one direction's rates
        # does not change what happens in the other for the same seed.
        self.up = Direction(up, random.Random(f"{seed}:up"))
        self.down = Direction(down, random.Random(f"{seed}:down"))
        self._listen: asyncio.DatagramTransport | None = None
        self._upstream: dict[Address, _Upstream] = {}
        self._pending: dict[Address, list[bytes]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self.blocked = False   # True: a total outage in both directions
        self.in_flight = 0     # copies waiting out their delay
        self.max_late = 0.0    # wall s a delayed copy went out after its time (this process starved)

    async def start(self) -> "LossProxy":
        self._loop = asyncio.get_running_loop()
        self._listen, _ = await self._loop.create_datagram_endpoint(
            lambda: _Listen(self), local_addr=self.listen_on)
        return self

    @property
    def address(self) -> Address:
        """Where the vehicles must send (the SITL's --gcs)."""
        assert self._listen is not None
        host, port = self._listen.get_extra_info("sockname")[:2]
        return host, port

    @property
    def peers(self) -> list[Address]:
        return list(self._upstream)

    def set_rates(self, up: Impairment | None = None, down: Impairment | None = None) -> None:
        if up is not None:
            self.up.impairment = up
        if down is not None:
            self.down.impairment = down

    def close(self) -> None:
        for u in self._upstream.values():
            if u.transport is not None:
                u.transport.close()
        if self._listen is not None:
            self._listen.close()

    # -- vehicle -> planner -------------------------------------------------
    def _carries_dropped_type(self, data: bytes) -> bool:
        if self._sniffer is None:
            from pymavlink.dialects.v20 import ardupilotmega as mav
            self._sniffer = mav.MAVLink(None)
            self._sniffer.robust_parsing = True
        try:
            msgs = self._sniffer.parse_buffer(data) or []
        except Exception:
            return False
        return any(m.get_type() in self.drop_types for m in msgs)

    def _from_downstream(self, data: bytes, peer: Address) -> None:
        if self.blocked:
            return
        if self.drop_types and self._carries_dropped_type(data):
            self.type_dropped += 1
            return
        up = self._upstream.get(peer)
        if up is None:
            # A new vehicle: give it its own upstream socket (its own
            # return address at the planner); hold its first datagrams
            # until the socket exists.
            self._upstream[peer] = up = _Upstream(self, peer)
            self._pending[peer] = [data]
            assert self._loop is not None
            self._loop.create_task(self._open_upstream(up))
            return
        if up.transport is None:
            self._pending[peer].append(data)
            return
        self._forward(self.up, data, lambda d, t=up.transport: t.sendto(d))

    async def _open_upstream(self, up: _Upstream) -> None:
        assert self._loop is not None
        await self._loop.create_datagram_endpoint(lambda: up, remote_addr=self.target,
                                                  local_addr=("127.0.0.1", 0))
        for data in self._pending.pop(up.peer, []):
            self._forward(self.up, data, lambda d, t=up.transport: t.sendto(d))

    # -- planner -> vehicle -------------------------------------------------
    def _from_upstream(self, peer: Address, data: bytes) -> None:
        if self.blocked or self._listen is None:
            return
        self._forward(self.down, data, lambda d, t=self._listen: t.sendto(d, peer))

    def _forward(self, direction: Direction, data: bytes, send) -> None:
        assert self._loop is not None
        for wait in direction.plan():
            direction.counters.delivered += 1
            if wait <= 0:
                self._safe(send, data)
            else:
                self.in_flight += 1
                self._loop.call_later(wait, self._deliver, send, data, self._loop.time() + wait)

    def _deliver(self, send, data: bytes, due: float) -> None:
        self.in_flight -= 1
        assert self._loop is not None
        self.max_late = max(self.max_late, self._loop.time() - due)
        self._safe(send, data)

    @staticmethod
    def _safe(send, data: bytes) -> None:
        try:
            send(data)
        except (OSError, AttributeError):   # socket closed meanwhile
            pass

    async def drained(self, timeout: float = 10.0) -> None:
        """Wait until no delayed copy is still on its way (stale answers
        overtaken on the link have all arrived)."""
        end = asyncio.get_running_loop().time() + timeout
        while self.in_flight and asyncio.get_running_loop().time() < end:
            await asyncio.sleep(0.005)

    def summary(self) -> str:
        def one(name: str, d: Direction) -> str:
            c = d.counters
            return (f"{name}: {c.received} in, {c.dropped} dropped, {c.duplicated} duplicated, "
                    f"{c.held} held back, {c.delivered} delivered")
        return f"lossproxy: {len(self._upstream)} peers; " + "; ".join(
            (one("vehicle->planner", self.up), one("planner->vehicle", self.down))) + \
            (f"; {self.type_dropped} with {', '.join(sorted(self.drop_types))} lost"
             if self.drop_types else "") + f"; worst lateness {self.max_late * 1000:.0f} ms"


def impairment(rate: float, *, dup: float | None = None, reorder: float | None = None,
               delay: float = 0.003, jitter: float = 0.004) -> Impairment:
    """A typical bad radio at drop `rate`: duplicates and reordering at a
    third of it unless given, a few ms of delay and jitter."""
    return Impairment(drop=rate, dup=rate / 3 if dup is None else dup,
                      reorder=rate / 3 if reorder is None else reorder, delay=delay, jitter=jitter)


# -- command line --------------------------------------------------------------
def _address(text: str) -> Address:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def _rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be within 0..1")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m tests.lossproxy", description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", type=_address, required=True, help="HOST:PORT the vehicles send to")
    p.add_argument("--target", type=_address, required=True, help="HOST:PORT of the planner (udpin)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--drop-type", action="append", default=[], metavar="MSG",
                   help="lose every vehicle -> planner datagram carrying this message (repeat)")
    for direction in ("", "up-", "down-"):
        what = {"": "both directions", "up-": "vehicle -> planner", "down-": "planner -> vehicle"}[direction]
        p.add_argument(f"--{direction}drop", type=_rate, default=None, help=f"drop rate, {what}")
        p.add_argument(f"--{direction}dup", type=_rate, default=None, help=f"duplicate rate, {what}")
        p.add_argument(f"--{direction}reorder", type=_rate, default=None, help=f"reorder rate, {what}")
        p.add_argument(f"--{direction}delay", type=_seconds, default=None, help=f"delay s, {what}")
        p.add_argument(f"--{direction}jitter", type=_seconds, default=None, help=f"jitter s, {what}")
    return p.parse_args(argv)


def impairments(ns: argparse.Namespace) -> tuple[Impairment, Impairment]:
    def side(prefix: str) -> Impairment:
        kw = {}
        for key in ("drop", "dup", "reorder", "delay", "jitter"):
            value = getattr(ns, f"{prefix}{key}")
            if value is None:
                value = getattr(ns, key)
            if value is not None:
                kw[key] = value
        return Impairment(**kw)
    return side("up_"), side("down_")


async def _serve(ns: argparse.Namespace) -> None:
    up, down = impairments(ns)
    proxy = await LossProxy(ns.target, up, down, ns.seed, ns.listen,
                            frozenset(t.upper() for t in ns.drop_type)).start()
    host, port = proxy.address
    print(f"lossproxy: listening on {host}:{port} -> {ns.target[0]}:{ns.target[1]} "
          f"up={up} down={down} seed={ns.seed}", flush=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await stop.wait()
    print(proxy.summary(), flush=True)
    proxy.close()


def main(argv: list[str] | None = None) -> int:
    try:
        ns = parse_args(argv)
        asyncio.run(_serve(ns))
    except OSError as exc:
        print(f"lossproxy: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
