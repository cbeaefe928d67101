"""One asyncio loop, three parts on real UDP sockets: an in-process SITL
fleet (its own sim clock and links, as `python -m sitl` builds them), the
loss proxy, and the planner's hub. Fast to start (no subprocess) and the
vehicles' own state is there to read, to prove what they really hold."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.hub import Hub
from sitl.clock import SimClock
from sitl.fleet import Fleet, run
from sitl.mavlink.endpoint import Link, send_all

from .lossproxy import Impairment, LossProxy
from .sitl_sim import GEO


class LinkRig:
    def __init__(self, kinds: list[str], up: Impairment = Impairment(),
                 down: Impairment = Impairment(), seed: int = 0, speedup: float = 10.0) -> None:
        self.kinds = kinds
        self.up, self.down, self.seed = up, down, seed
        self.speedup = speedup
        self.fleet = Fleet(GEO, kinds, spacing=30.0)
        self.links: dict[int, list[Link]] = {}
        self._stop = asyncio.Event()
        self._task: asyncio.Task | None = None

    async def __aenter__(self) -> "LinkRig":
        self.sim_clock = SimClock(self.speedup)
        self.clock = MissionClock(self.speedup)
        self.hub = Hub(self.clock)
        transport = await self.hub.connect("udpin:127.0.0.1:0")
        self.proxy = await LossProxy(transport.local_address, self.up, self.down, self.seed).start()
        loop = asyncio.get_running_loop()
        for v in self.fleet.vehicles:
            def on_message(m, link, v=v):
                out = v.handle(m, self.fleet.t)
                if out:
                    send_all(self.links[v.sysid], out)
            _, link = await loop.create_datagram_endpoint(
                lambda v=v, cb=on_message: Link("gcs", v.sysid, self.proxy.address, cb, self.sim_clock.wall),
                local_addr=("127.0.0.1", 0))
            self.links[v.sysid] = [link]
        self._task = loop.create_task(run(self.fleet, self.links, self.sim_clock, self._stop))
        await self.wait_for(lambda: all(v.sysid in self.hub.routes for v in self.fleet.vehicles),
                            what="a route to every vehicle")
        return self

    async def __aexit__(self, *exc) -> None:
        self._stop.set()
        if self._task is not None:
            await self._task
        for links in self.links.values():
            for link in links:
                if link.transport is not None:
                    link.transport.close()
        self.proxy.close()
        await self.hub.close()

    def vehicle(self, sysid: int):
        return self.fleet.by_sysid(sysid)

    async def wait_for(self, condition, timeout_wall: float = 30.0, what: str = "a condition") -> None:
        """Poll `condition` until true; a generous wall-clock bound for a loaded machine."""
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout_wall
        while not condition():
            if loop.time() > end:
                raise AssertionError(f"timed out after {timeout_wall:.0f} s waiting for {what}")
            await asyncio.sleep(0.01)

    def lossy(self, up: Impairment, down: Impairment) -> None:
        self.proxy.set_rates(up, down)
