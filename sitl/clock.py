"""One clock per process: sim seconds since start, scaled from wall time by `speedup`.

Only this module reads the wall clock, so the rest of the simulator is pure and a
run at 20x behaves like a run at 1x.
"""
from __future__ import annotations

import time
from typing import Callable


class SimClock:
    """Sim time = (wall - wall0) * speedup. The wall source is injectable for tests."""

    def __init__(self, speedup: float = 1.0, wall: Callable[[], float] = time.monotonic,
                 unix: Callable[[], float] = time.time) -> None:
        if speedup <= 0:
            raise ValueError("speedup must be > 0")
        self.speedup = float(speedup)
        self._wall = wall
        self._wall0 = wall()
        self._unix0 = unix()

    def wall(self) -> float:
        """Wall seconds (monotonic) since the clock started; for peer expiry and pacing."""
        return self._wall() - self._wall0

    def unix_wall(self) -> float:
        """Real Unix time at wall speed (MAVLink signing timestamps mean real time)."""
        return self._unix0 + self.wall()

    def now(self) -> float:
        """Sim seconds since start."""
        return self.wall() * self.speedup

    def wall_to_sim(self, dt_wall: float) -> float:
        return dt_wall * self.speedup

    def sim_to_wall(self, dt_sim: float) -> float:
        return dt_sim / self.speedup

    def unix_usec(self, sim_t: float) -> int:
        """Unix time for SYSTEM_TIME: wall epoch at start plus elapsed *sim* time."""
        return int((self._unix0 + sim_t) * 1e6)
