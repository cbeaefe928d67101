"""LiPo battery model: charge counting, voltage curve vs state of charge with load
sag, current by flight phase, remaining %, time remaining. Pure functions.

Defaults give ~25 min of cruise at 1x so a 10 min mission completes with margin.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

# open-circuit cell voltage vs state of charge (typical LiPo)
_SOC = np.array([0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.95, 1.0])
_CELL_V = np.array([3.30, 3.45, 3.60, 3.70, 3.78, 3.86, 3.98, 4.12, 4.20])

# phase currents in amps (scaled from a 5000 mAh pack)
PHASE_CURRENT = {
    "plane": {"idle": 0.4, "armed": 1.0, "climb": 18.0, "cruise": 12.0, "descend": 7.0},
    "copter": {"idle": 0.4, "armed": 2.0, "climb": 16.0, "cruise": 12.5, "descend": 10.0},
}

CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY, CHARGE_FAILED = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class BatteryState:
    capacity_mah: float = 5000.0
    cells: int = 4
    consumed_mah: float = 0.0
    current_a: float = 0.0
    avg_current_a: float = 0.0   # filtered, for time remaining
    failed: bool = False
    resistance: float = 0.015    # ohm, load sag

    @property
    def soc(self) -> float:
        if self.failed:
            return 0.0
        return min(max(1.0 - self.consumed_mah / self.capacity_mah, 0.0), 1.0)   # np.clip: ~5 us on a float

    @property
    def remaining_pct(self) -> int:
        return int(round(self.soc * 100))

    @property
    def voltage(self) -> float:
        """Terminal voltage under the present load."""
        if self.failed:
            return 0.0
        v = float(np.interp(self.soc, _SOC, _CELL_V)) * self.cells
        return max(v - self.current_a * self.resistance, 0.0)

    @property
    def time_remaining_s(self) -> int:
        if self.failed:
            return 0
        i = max(self.avg_current_a, 0.5)
        return int(max(self.capacity_mah - self.consumed_mah, 0.0) / 1000.0 / i * 3600.0)


def phase_current(kind: str, armed: bool, airborne: bool, vz: float) -> float:
    """Current draw by phase: ground idle small, climb > cruise > descent."""
    t = PHASE_CURRENT[kind]
    if not armed:
        return t["idle"]
    if not airborne:
        return t["armed"]
    if vz > 0.5:
        return t["climb"]
    if vz < -0.5:
        return t["descend"]
    return t["cruise"]


def step(b: BatteryState, current_a: float, dt: float) -> BatteryState:
    """Integrate charge over dt seconds at current_a amps."""
    if b.failed:
        return replace(b, current_a=0.0, avg_current_a=0.0)
    alpha = min(dt / 30.0, 1.0)
    return replace(b, consumed_mah=b.consumed_mah + current_a * dt / 3.6, current_a=current_a,
                   avg_current_a=b.avg_current_a + (current_a - b.avg_current_a) * alpha
                   if b.avg_current_a > 0 else current_a)


@dataclass(frozen=True)
class BatteryMonitor:
    """ArduPilot-style threshold monitor: voltage must stay below BATT_LOW_VOLT /
    BATT_CRT_VOLT for BATT_LOW_TIMER seconds (or remaining mAh below BATT_LOW_MAH /
    BATT_CRT_MAH) before the level latches. Levels never go back down in flight."""
    level: int = CHARGE_OK
    low_since: float | None = None
    crt_since: float | None = None


def monitor(m: BatteryMonitor, b: BatteryState, now: float, low_volt: float, crt_volt: float,
            low_mah: float = 0.0, crt_mah: float = 0.0, timer: float = 10.0) -> BatteryMonitor:
    """Return the updated monitor; `level` is the charge_state to report."""
    if b.failed:
        return replace(m, level=CHARGE_FAILED)
    if m.level == CHARGE_FAILED:
        m = BatteryMonitor()
    v = b.voltage
    rem = b.capacity_mah - b.consumed_mah
    low = (low_volt > 0 and 0 < v < low_volt) or (low_mah > 0 and rem < low_mah)
    crt = (crt_volt > 0 and 0 < v < crt_volt) or (crt_mah > 0 and rem < crt_mah)
    low_since = (m.low_since if m.low_since is not None else now) if low else None
    crt_since = (m.crt_since if m.crt_since is not None else now) if crt else None
    level = m.level
    if crt_since is not None and now - crt_since >= timer:
        level = max(level, CHARGE_CRITICAL)
    elif low_since is not None and now - low_since >= timer:
        level = max(level, CHARGE_LOW)
    return BatteryMonitor(level, low_since, crt_since)
