"""The checker's connection to one vehicle: the planner's hub and transports,
a log of everything exchanged with that vehicle (the evidence of a FAIL), and
waits on conditions in mission time, so a check never sleeps blindly.

A second ground station (another sysid on the same link) is available for the
checks that need two clients at once; to the vehicle it is a different peer.
"""
from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass
from typing import Any, Callable

from ..clock import MissionClock
from ..errors import MavcoopError
from ..geo import GeoOrigin
from ..link.hub import Hub
from ..link.telemetry import FleetTelemetry, VehicleState
from ..link.wire import GCS_COMPID, MAV
from .vclock import VehicleHeldClock

SECOND_GCS_SYSID = 254          # a second ground station, e.g. QGroundControl on another PC
QUIET = {"ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "SYS_STATUS", "SYSTEM_TIME",
         "BATTERY_STATUS", "EXTENDED_SYS_STATE", "HOME_POSITION", "HEARTBEAT", "MISSION_CURRENT",
         "TIMESYNC", "PARAM_VALUE"}   # too chatty for evidence unless a check asks for them
NOISE = {"MISSION_CURRENT"}   # periodic, though its name matches the mission topic


class NoVehicle(MavcoopError):
    pass


@dataclass(frozen=True)
class Entry:
    t: float            # checker mission seconds since the probe opened
    direction: str      # "->" sent by us, "B->" sent by the second GCS, "<-" from the vehicle
    msg: Any


def describe(msg) -> str:
    """MISSION_COUNT(count=3, mission_type=0): the fields a reader needs."""
    fields = []
    for k, v in msg.to_dict().items():
        if k == "mavpackettype":
            continue
        if isinstance(v, float):
            v = "nan" if math.isnan(v) else f"{v:g}"
        elif isinstance(v, (bytes, bytearray)):
            v = bytes(v).rstrip(b"\0").decode(errors="replace")
        elif isinstance(v, list) and len(v) > 4:
            continue
        fields.append(f"{k}={v}")
    return f"{msg.get_type()}({', '.join(fields)})"


class _Sink:
    def __init__(self) -> None:
        self.buf = b""

    def write(self, data: bytes) -> None:
        self.buf = bytes(data)


class Probe:
    def __init__(self, url: str, sysid: int, clock: MissionClock) -> None:
        self.url = url
        self.sysid = sysid
        self.clock = clock
        self.hub = Hub(clock)
        self.log: list[Entry] = []
        self.state: VehicleState = VehicleState(sysid)
        self.telemetry = FleetTelemetry(GeoOrigin(0.0, 0.0, 0.0), clock.now)
        self.position = None            # the last GLOBAL_POSITION_INT
        self.vehicle_ms: int | None = None   # the vehicle's own time_boot_ms, latest seen
        self._waiters: list[tuple[Callable[[Any], bool], asyncio.Future]] = []
        self._sink = _Sink()
        self._second = MAV.MAVLink(self._sink, srcSystem=SECOND_GCS_SYSID, srcComponent=GCS_COMPID)
        self.t0 = clock.now()

    # -- connection --------------------------------------------------------------
    async def open(self, timeout: float) -> None:
        await self.hub.connect(self.url)
        self._hub_send = self.hub.send
        self.hub.send = self._logged_send       # type: ignore[method-assign]
        self.hub.subscribe(self._on_message)
        self.state = self.telemetry.get(self.sysid)
        hb = await self.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.type != MAV.MAV_TYPE_GCS,
                                 timeout)
        if hb is None:
            raise NoVehicle(f"{self.url}: no HEARTBEAT from sysid {self.sysid} within {timeout:g} s "
                            f"(is the vehicle sending to this address? is --sysid right?)")
        if self.sysid not in self.hub.routes:   # heartbeats, but none from compid 1
            await self.wait_for(lambda m: m.get_srcComponent() == 1, timeout)

    async def close(self) -> None:
        await self.hub.close()

    def now(self) -> float:
        return self.clock.now() - self.t0

    # -- receive -----------------------------------------------------------------
    def _on_message(self, msg) -> None:
        if msg.get_srcSystem() != self.sysid:
            return
        self.log.append(Entry(self.now(), "<-", msg))
        self.telemetry.on_message(msg)
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT" and msg.get_srcComponent() == 1:
            self.position = msg
        ms = getattr(msg, "time_boot_ms", None)
        if ms is not None and msg.get_srcComponent() == 1 and kind in (
                "SYSTEM_TIME", "ATTITUDE", "GLOBAL_POSITION_INT"):
            self.vehicle_ms = ms
            if isinstance(self.clock, VehicleHeldClock):
                self.clock.observe(ms)
        for pred, fut in list(self._waiters):
            if not fut.done() and pred(msg):
                fut.set_result(msg)

    async def wait_for(self, pred: Callable[[Any], bool], timeout: float):
        """The first message from the vehicle for which `pred` holds, or None
        after `timeout` mission seconds."""
        fut: asyncio.Future = asyncio.get_running_loop().create_future()
        entry = (pred, fut)
        self._waiters.append(entry)
        try:
            if isinstance(self.clock, VehicleHeldClock):
                return fut.result() if await self.clock.wait(fut, timeout) else None
            return await asyncio.wait_for(fut, self.clock.to_wall(timeout))
        except asyncio.TimeoutError:
            return None
        finally:
            self._waiters.remove(entry)
            if not fut.done():
                fut.cancel()

    async def collect(self, pred: Callable[[Any], bool], duration: float) -> list:
        """Every message for which `pred` holds during `duration` mission seconds."""
        start = len(self.log)
        await self.clock.sleep(duration)
        return [e.msg for e in self.log[start:] if e.direction == "<-" and pred(e.msg)]

    async def until(self, cond: Callable[[], bool], timeout: float, step: float = 0.1) -> bool:
        """Poll a condition on the vehicle's state (after each message) until it holds."""
        deadline = self.clock.now() + timeout
        while not cond():
            left = deadline - self.clock.now()
            if left <= 0:
                return False
            await self.wait_for(lambda m: True, min(left, max(step, 0.01)))
        return True

    def mark(self) -> int:
        return len(self.log)

    def since(self, mark: int, pred: Callable[[Any], bool] = lambda m: True) -> list:
        return [e.msg for e in self.log[mark:] if e.direction == "<-" and pred(e.msg)]

    # -- send --------------------------------------------------------------------
    def send(self, msg) -> None:
        if not self.hub.send(self.sysid, msg):
            raise NoVehicle(f"no route to sysid {self.sysid}")

    def send_second_gcs(self, msg) -> None:
        """Send as another ground station (sysid 254) along the same route."""
        route = self.hub.routes.get(self.sysid)
        if route is None:
            raise NoVehicle(f"no route to sysid {self.sysid}")
        self._second.send(msg)
        route.transport.send(self._sink.buf, route.address)
        self.log.append(Entry(self.now(), "B->", msg))

    async def run(self, txn):
        """Run one of the planner's protocol transactions (what it sends is logged).
        Cancelled (Ctrl-C), the transaction is abandoned so it stops sending."""
        try:
            return await self.hub.run(txn)
        except asyncio.CancelledError:
            if txn.outcome is None:
                txn.outcome = "abandoned"
            raise

    def _logged_send(self, sysid: int, msg) -> bool:
        ok = self._hub_send(sysid, msg)
        if ok and sysid == self.sysid:
            self.log.append(Entry(self.now(), "->", msg))
        return ok

    # -- evidence ------------------------------------------------------------------
    def evidence(self, mark: int, topics: tuple[str, ...], limit: int = 16) -> list[str]:
        """The exchange since `mark`, restricted to message types starting with
        one of `topics` (all but the chatty telemetry when empty)."""
        lines = []
        for e in self.log[mark:]:
            kind = e.msg.get_type()
            if topics and (not kind.startswith(topics) or (kind in NOISE and kind not in topics)):
                continue
            if not topics and kind in QUIET:
                continue
            if e.direction == "<-" and e.msg.get_srcComponent() != 1 and kind == "HEARTBEAT":
                continue
            lines.append(f"t={e.t:8.3f}s {e.direction:>3} {describe(e.msg)}")
        if len(lines) > limit:
            head, tail = lines[:limit // 2], lines[-(limit - limit // 2):]
            lines = head + [f"... {len(lines) - limit} more messages ..."] + tail
        return lines

