"""The checker's clock, held to the vehicle's own.

A MissionClock runs `speedup` times the wall clock. Against a simulator on a
loaded machine, or in a checker that was itself descheduled, that clock can
run ahead of the vehicle: a timeout of 1 s of mission time may pass while the
vehicle has lived 0.1 s, and a check would fail a vehicle that did nothing
wrong. This clock never runs more than SLACK seconds ahead of the last time
the vehicle reported (time_boot_ms); a vehicle that stops reporting for
UNHELD_WALL wall seconds no longer holds it back, so a dead link still times
out. Against a real vehicle at speedup 1 the two agree.
"""
from __future__ import annotations

import asyncio
import time

from ..clock import MissionClock

SLACK = 1.0          # mission seconds the checker may run ahead of the vehicle's last report
UNHELD_WALL = 2.0    # wall seconds of silence after which the vehicle no longer holds the clock


class VehicleHeldClock(MissionClock):
    wall = staticmethod(time.monotonic)       # the wall clock (a test gives its own)

    def __post_init__(self) -> None:
        super().__post_init__()
        self._t = 0.0
        self._wall_last = self.wall()
        self._vehicle: float | None = None    # the vehicle's last report, on this clock
        self._offset: float | None = None
        self._heard_wall = 0.0

    def observe(self, time_boot_ms: int) -> None:
        """The vehicle said its own time (a message's time_boot_ms)."""
        now = self.now()
        v = time_boot_ms / 1000.0
        if self._offset is None or v + self._offset < (self._vehicle or 0.0) - 60.0:
            self._offset = now - v              # first report, or the vehicle rebooted
        self._vehicle = v + self._offset
        self._heard_wall = self.wall()

    def now(self) -> float:
        wall = self.wall()
        t = self._t + (wall - self._wall_last) * self.speedup
        if self._vehicle is not None and wall - self._heard_wall < UNHELD_WALL:
            t = min(t, max(self._vehicle + SLACK, self._t))
        self._t, self._wall_last = t, wall
        return t

    async def sleep(self, mission_seconds: float) -> None:
        await self.sleep_until(self.now() + mission_seconds)

    async def sleep_until(self, mission_time: float) -> None:
        while (left := mission_time - self.now()) > 0:
            await asyncio.sleep(min(left / self.speedup, 0.05))

    async def wait(self, fut: asyncio.Future, mission_seconds: float) -> bool:
        """Wait for `fut` at most `mission_seconds` of this clock; True if it completed."""
        deadline = self.now() + mission_seconds
        while not fut.done():
            left = deadline - self.now()
            if left <= 0:
                return False
            try:
                await asyncio.wait_for(asyncio.shield(fut), min(left / self.speedup, 0.05))
            except asyncio.TimeoutError:
                pass
        return True
