"""Failsafe decisions (pure): which action a battery level or a lost link calls for.

Actions: "none", "rtl", "land" (copter: LAND here; plane: mission landing sequence
from DO_LAND_START, else RTL), "forced_land" (battery failed: plane landing
sequence, else a direct approach to home; copter LAND here).
"""
from __future__ import annotations

from ..physics.battery import CHARGE_CRITICAL, CHARGE_FAILED, CHARGE_LOW

# BATT_FS_*_ACT as the ArduPilot docs define them (unsupported ones mapped to the nearest)
_PLANE_ACT = {0: "none", 1: "rtl", 2: "land", 3: "land", 4: "land", 5: "land", 6: "land"}
_COPTER_ACT = {0: "none", 1: "land", 2: "rtl", 3: "rtl", 4: "land", 5: "land", 6: "land"}


def battery_action(is_plane: bool, level: int, low_act: int, crt_act: int) -> str:
    if level >= CHARGE_FAILED:
        return "forced_land"
    table = _PLANE_ACT if is_plane else _COPTER_ACT
    if level >= CHARGE_CRITICAL:
        return table.get(int(crt_act), "land")
    if level >= CHARGE_LOW:
        return table.get(int(low_act), "rtl")
    return "none"


def gcs_action(is_plane: bool, enabled: int) -> str:
    """GCS failsafe (FS_GCS_ENABL / FS_GCS_ENABLE != 0): both families return home."""
    return "rtl" if enabled else "none"
