"""The planner's one clock: mission time in seconds, running `speedup` times
faster than the wall clock, so that every timeout, period and timestamp in the
planner scales together with the simulated fleet it talks to."""
from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field


@dataclass
class MissionClock:
    speedup: float = 1.0
    _wall0: float = field(default_factory=time.monotonic)
    _unix0: float = field(default_factory=time.time)

    def __post_init__(self) -> None:
        if not self.speedup > 0:
            raise ValueError("speedup must be positive")

    def now(self) -> float:
        """Mission seconds since the clock started."""
        return (time.monotonic() - self._wall0) * self.speedup

    def unix(self) -> float:
        """A Unix timestamp that advances at mission speed (for .tlog records),
        so a log replayed later shows mission time, not wall time."""
        return self._unix0 + self.now()

    def unix_wall(self) -> float:
        """Real Unix time, advancing at wall speed whatever the speedup: MAVLink
        signing timestamps must mean real time to every peer."""
        return self._unix0 + (time.monotonic() - self._wall0)

    def to_wall(self, mission_seconds: float) -> float:
        return mission_seconds / self.speedup

    async def sleep(self, mission_seconds: float) -> None:
        await asyncio.sleep(max(0.0, mission_seconds) / self.speedup)

    async def sleep_until(self, mission_time: float) -> None:
        await self.sleep(mission_time - self.now())
