"""Minimal parameter microservice: a typed store plus a pure request/response server.

Names follow ArduPilot 4.5 (AIRSPEED_CRUISE rather than TRIM_ARSPD_CM). The fleet
re-reads flight-relevant params every tick, so PARAM_SET really changes the flight.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..faults import FAULTS

REAL32, INT32, INT8 = 9, 6, 2

_COMMON = [
    ("SYSID_THISMAV", 1, INT32), ("SYSID_MYGCS", 255, INT32), ("SYSID_ENFORCE", 0, INT8),
    ("BATT_CAPACITY", 5000, INT32), ("BATT_LOW_VOLT", 14.4, REAL32), ("BATT_CRT_VOLT", 14.0, REAL32),
    ("BATT_LOW_MAH", 0, REAL32), ("BATT_CRT_MAH", 0, REAL32), ("BATT_LOW_TIMER", 10, INT32),
    # ArduPilot SITL's own simulator parameter (the fleet sets it to --speedup): what tells a
    # client, honestly, that this vehicle is a simulator (planner check --flight relies on it)
    ("SIM_SPEEDUP", 1.0, REAL32),
]
PLANE_DEFAULTS = _COMMON + [
    ("BATT_FS_LOW_ACT", 1, INT8), ("BATT_FS_CRT_ACT", 2, INT8),
    ("WP_RADIUS", 20, INT32), ("WP_LOITER_RAD", 60, INT32),
    ("AIRSPEED_CRUISE", 15.0, REAL32), ("AIRSPEED_MIN", 10, INT32), ("AIRSPEED_MAX", 25, INT32),
    ("ROLL_LIMIT_DEG", 45.0, REAL32), ("TECS_CLMB_MAX", 5.0, REAL32), ("TECS_SINK_MAX", 5.0, REAL32),
    ("ALT_HOLD_RTL", 10000, INT32), ("TKOFF_ALT", 50.0, REAL32), ("FS_GCS_ENABL", 1, INT8),
    ("RALLY_LIMIT_KM", 5.0, REAL32), ("RALLY_INCL_HOME", 0, INT8),
]
COPTER_DEFAULTS = _COMMON + [
    ("BATT_FS_LOW_ACT", 2, INT8), ("BATT_FS_CRT_ACT", 1, INT8),
    ("WPNAV_SPEED", 1000.0, REAL32), ("WPNAV_SPEED_UP", 250.0, REAL32), ("WPNAV_SPEED_DN", 150.0, REAL32),
    ("WPNAV_ACCEL", 250.0, REAL32), ("WPNAV_RADIUS", 200.0, REAL32), ("LAND_SPEED", 50, INT32),
    ("RTL_ALT", 1500, INT32), ("WP_LOITER_RAD", 0, INT32), ("FS_GCS_ENABLE", 1, INT8),
    ("RALLY_LIMIT_KM", 0.3, REAL32), ("RALLY_INCL_HOME", 1, INT8), ("CIRCLE_RATE", 20.0, REAL32),
]


class ParamStore:
    """Ordered name -> value with MAV_PARAM_TYPE; `version` bumps on every change."""

    def __init__(self, defaults: list[tuple[str, float, int]]) -> None:
        self._names = [n for n, _, _ in defaults]
        self._vals = {n: float(v) for n, v, _ in defaults}
        self._types = {n: t for n, _, t in defaults}
        self.version = 0

    def get(self, name: str, default: float = 0.0) -> float:
        return self._vals.get(name, default)

    def set(self, name: str, value: float) -> bool:
        """False for an unknown name, and for NaN/inf (ArduPilot's handle_param_set drops them)."""
        if name not in self._vals or not math.isfinite(value):
            return False
        if self._types[name] != REAL32:
            value = float(int(round(value)))
        if self._vals[name] != value:
            self._vals[name] = float(value)
            self.version += 1
        return True

    def __len__(self) -> int:
        return len(self._names)

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, i: int) -> str | None:
        return self._names[i] if 0 <= i < len(self._names) else None

    def value_msg(self, name: str):
        return mav.MAVLink_param_value_message(name.encode(), self._vals[name], self._types[name],
                                               self.announced_count, self._names.index(name))

    @property
    def announced_count(self) -> int:
        """param_count as sent (one too many under the test-only lying-param-count fault)."""
        return len(self._names) + (1 if FAULTS.lying_param_count else 0)


def _pid(m) -> str:
    pid = m.param_id
    if isinstance(pid, bytes):
        pid = pid.decode(errors="ignore")
    return pid.rstrip("\x00")


class ParamServer:
    def __init__(self, sysid: int, store: ParamStore) -> None:
        self.sysid, self.store = sysid, store

    def handle(self, m, now: float) -> list:
        t = m.get_type()
        if t not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return []
        if m.target_system not in (self.sysid, 0) or m.target_component not in (1, 0):
            return []
        st = self.store
        if t == "PARAM_REQUEST_LIST":
            return [st.value_msg(st.name_at(i)) for i in range(len(st))]
        if t == "PARAM_REQUEST_READ":
            name = st.name_at(m.param_index) if m.param_index >= 0 else _pid(m)
            return [st.value_msg(name)] if name in st._vals else []
        name = _pid(m)
        if not st.set(name, float(m.param_value)):
            return []
        return [st.value_msg(name)]
