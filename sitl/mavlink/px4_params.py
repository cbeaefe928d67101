"""PX4 parameter set for a PX4-presenting vehicle: a small realistic subset of PX4
v1.15 names (defaults from the PX4 parameter reference), shown on the wire, plus the
translation to the ArduPilot names the core autopilot and physics read.

INT32 parameters go on the wire byte-wise encoded (the int32's bytes in the float field),
as PX4 does; REAL32 ones as floats.
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import ardupilotmega as mav

from .params import COPTER_DEFAULTS, INT32, PLANE_DEFAULTS, REAL32, ParamServer, ParamStore, _pid

_COMMON = [
    ("MAV_SYS_ID", 1, INT32), ("MAV_COMP_ID", 1, INT32),
    ("BAT1_CAPACITY", 5000.0, REAL32), ("BAT_LOW_THR", 0.15, REAL32), ("BAT_CRIT_THR", 0.07, REAL32),
    ("BAT_EMERGEN_THR", 0.05, REAL32),
    # PX4's default is 0 (warn only); see sitl/autopilot/px4.py for why the SITL ships 3
    ("COM_LOW_BAT_ACT", 3, INT32), ("COM_DL_LOSS_T", 10, INT32), ("NAV_DLL_ACT", 0, INT32),
    ("MIS_TAKEOFF_ALT", 2.5, REAL32), ("NAV_ACC_RAD", 10.0, REAL32), ("NAV_LOITER_RAD", 80.0, REAL32),
    ("RTL_RETURN_ALT", 60.0, REAL32),
    # PX4 SITL's battery simulator parameter: the sign that this is a simulator (not read here)
    ("SIM_BAT_DRAIN", 60.0, REAL32),
]
PX4_COPTER_DEFAULTS = _COMMON + [
    ("MPC_XY_CRUISE", 5.0, REAL32), ("MPC_Z_V_AUTO_UP", 3.0, REAL32), ("MPC_Z_V_AUTO_DN", 1.5, REAL32),
    ("MPC_LAND_SPEED", 0.7, REAL32),
]
PX4_PLANE_DEFAULTS = _COMMON + [
    ("FW_AIRSPD_TRIM", 15.0, REAL32), ("FW_AIRSPD_MIN", 10.0, REAL32), ("FW_AIRSPD_MAX", 20.0, REAL32),
    ("FW_R_LIM", 50.0, REAL32), ("FW_T_CLMB_MAX", 5.0, REAL32), ("FW_T_SINK_MAX", 5.0, REAL32),
]

# ArduPilot name the core reads -> (PX4 name, factor)
_ALIAS = {
    "SYSID_THISMAV": ("MAV_SYS_ID", 1.0), "BATT_CAPACITY": ("BAT1_CAPACITY", 1.0),
    "WPNAV_SPEED": ("MPC_XY_CRUISE", 100.0), "WPNAV_SPEED_UP": ("MPC_Z_V_AUTO_UP", 100.0),
    "WPNAV_SPEED_DN": ("MPC_Z_V_AUTO_DN", 100.0), "LAND_SPEED": ("MPC_LAND_SPEED", 100.0),
    "WPNAV_RADIUS": ("NAV_ACC_RAD", 100.0), "RTL_ALT": ("RTL_RETURN_ALT", 100.0),
    "AIRSPEED_CRUISE": ("FW_AIRSPD_TRIM", 1.0), "AIRSPEED_MIN": ("FW_AIRSPD_MIN", 1.0),
    "AIRSPEED_MAX": ("FW_AIRSPD_MAX", 1.0), "ROLL_LIMIT_DEG": ("FW_R_LIM", 1.0),
    "TECS_CLMB_MAX": ("FW_T_CLMB_MAX", 1.0), "TECS_SINK_MAX": ("FW_T_SINK_MAX", 1.0),
    "WP_RADIUS": ("NAV_ACC_RAD", 1.0), "WP_LOITER_RAD": ("NAV_LOITER_RAD", 1.0),
    "ALT_HOLD_RTL": ("RTL_RETURN_ALT", 100.0), "TKOFF_ALT": ("MIS_TAKEOFF_ALT", 1.0),
}
# ArduPilot names with no PX4 counterpart here: what the core should read instead
_FIXED = {"BATT_LOW_VOLT": 0.0, "BATT_CRT_VOLT": 0.0, "BATT_LOW_MAH": 0.0, "BATT_CRT_MAH": 0.0,
          "WPNAV_ACCEL": 300.0, "FS_GCS_ENABL": 0.0, "FS_GCS_ENABLE": 0.0}


def _f2i(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def _i2f(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


class Px4ParamStore(ParamStore):
    def __init__(self, is_plane: bool) -> None:
        super().__init__(PX4_PLANE_DEFAULTS if is_plane else PX4_COPTER_DEFAULTS)
        ap = PLANE_DEFAULTS if is_plane else COPTER_DEFAULTS
        self._ap_defaults = {n: float(v) for n, v, _ in ap}

    def get(self, name: str, default: float = 0.0) -> float:
        if name in self._vals:
            return self._vals[name]
        if name in _ALIAS:
            px4, k = _ALIAS[name]
            if px4 in self._vals:
                return self._vals[px4] * k
        if name in _FIXED:
            return _FIXED[name]
        return self._ap_defaults.get(name, default)

    def set(self, name: str, value: float) -> bool:
        if name not in self._vals and name in _ALIAS:
            px4, k = _ALIAS[name]
            return super().set(px4, value / k)
        return super().set(name, value)

    def value_msg(self, name: str):
        t = self._types[name]
        v = _i2f(int(self._vals[name])) if t == INT32 else self._vals[name]
        return mav.MAVLink_param_value_message(name.encode(), v, t, self.announced_count,
                                               self._names.index(name))


class Px4ParamServer(ParamServer):
    """PARAM_SET of an INT32 parameter carries its value byte-wise."""

    def handle(self, m, now: float) -> list:
        if m.get_type() == "PARAM_SET" and m.target_system in (self.sysid, 0) and m.target_component in (1, 0):
            name = _pid(m)
            st = self.store
            if name not in st._vals:
                return []
            raw = float(m.param_value)
            value = float(_f2i(raw)) if st._types[name] == INT32 else raw
            st.set(name, value)
            return [st.value_msg(name)]
        return super().handle(m, now)
