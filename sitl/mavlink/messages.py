"""Builders of outgoing telemetry messages from a vehicle snapshot (no state here)."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..autopilot.modes import base_mode
from . import telemetry as T

MAV_TYPE_FIXED_WING, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA = 1, 2, 3
STANDBY, ACTIVE, CRITICAL = 3, 4, 5
# sensors: gyro|accel|mag|baro|gps|angular rate|attitude|yaw|z|xy|motors|rc|ahrs|battery
SENSORS = (1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 4096 | 8192 | 16384 | 32768 | 65536 | 2097152 | 33554432)
SENSOR_BATTERY = 33554432
CAPABILITIES = 4 | 8 | 8192 | 16384 | 32768   # MISSION_INT | COMMAND_INT | MAVLINK2 | MISSION_FENCE | MISSION_RALLY
PREARM_CHECK = 0x10000000     # MAV_SYS_STATUS_PREARM_CHECK: present+enabled; healthy when the checks pass


def heartbeat(v):
    ap = v.ap
    if ap.in_failsafe and ap.armed:
        status = CRITICAL
    elif ap.battery_failed:
        status = CRITICAL
    elif ap.armed:
        status = ACTIVE
    else:
        status = STANDBY
    return mav.MAVLink_heartbeat_message(MAV_TYPE_FIXED_WING if v.is_plane else MAV_TYPE_QUADROTOR,
                                         MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode(v.is_plane, ap.mode, ap.armed),
                                         int(ap.mode), status, 3)


def build(v, mid: int, now: float):
    """Message `mid` for vehicle `v` at sim time `now`, or None if not a telemetry message."""
    ap, k, b, geo = v.ap, v.ap.kin, v.battery, v.geo
    ms = int(now * 1000) & 0xFFFFFFFF
    if mid == T.HEARTBEAT:
        return heartbeat(v)
    if mid == T.SYS_STATUS:
        health = SENSORS & ~(SENSOR_BATTERY if ap.battery_failed else 0)
        if ap.armed or ap.prearm_ok():
            health |= PREARM_CHECK
        return mav.MAVLink_sys_status_message(SENSORS | PREARM_CHECK, SENSORS | PREARM_CHECK, health, 200,
                                              int(b.voltage * 1000),
                                              int(b.current_a * 100), b.remaining_pct, 0, 0, 0, 0, 0, 0)
    if mid == T.BATTERY_STATUS:
        volts = [min(int(b.voltage * 1000), 65534)] + [65535] * 9
        return mav.MAVLink_battery_status_message(0, 1, 1, 32767, volts, int(b.current_a * 100),
                                                  int(b.consumed_mah), -1, b.remaining_pct,
                                                  b.time_remaining_s, v.charge_state)
    lat, lon = geo.to_e7(k.x, k.y)
    hdg = math.degrees(k.heading) % 360.0
    if mid == T.GLOBAL_POSITION_INT:
        return mav.MAVLink_global_position_int_message(
            ms, lat, lon, int((geo.alt0 + k.z) * 1000), int(k.z * 1000), int(k.vy * 100), int(k.vx * 100),
            int(-k.vz * 100), int(hdg * 100) % 36000)
    if mid == T.ATTITUDE:
        yaw = (k.heading + math.pi) % (2 * math.pi) - math.pi
        return mav.MAVLink_attitude_message(ms, k.roll, k.pitch, yaw, 0.0, 0.0, k.yawspeed)
    if mid == T.VFR_HUD:
        thr = 0 if not ap.armed else (60 if k.airborne else 5)
        return mav.MAVLink_vfr_hud_message(k.airspeed, k.groundspeed, int(hdg) % 360, thr, geo.alt0 + k.z, k.vz)
    if mid == T.GPS_RAW_INT:
        cog = math.degrees(math.atan2(k.vx, k.vy)) % 360 if k.groundspeed > 0.2 else hdg
        return mav.MAVLink_gps_raw_int_message(int(now * 1e6), 3, lat, lon, int((geo.alt0 + k.z) * 1000),
                                               80, 120, int(k.groundspeed * 100), int(cog * 100) % 36000, 12)
    if mid == T.HOME_POSITION:
        hlat, hlon = ap.home_e7()
        hx, hy = ap.home_x, ap.home_y
        return mav.MAVLink_home_position_message(hlat, hlon, int(ap.home_amsl * 1000), 0.0, 0.0, 0.0,
                                                 [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(now * 1e6))
    if mid == T.EXTENDED_SYS_STATE:
        return mav.MAVLink_extended_sys_state_message(0, ap.landed_state)
    if mid == T.SYSTEM_TIME:
        return mav.MAVLink_system_time_message(v.clock_unix_usec(now), ms)
    if mid == T.MISSION_CURRENT:
        total = max(len(ap.mission) - 1, 0)
        return mav.MAVLink_mission_current_message(ap.current, total, ap.mission_state, 0)
    if mid == T.AUTOPILOT_VERSION:
        return mav.MAVLink_autopilot_version_message(CAPABILITIES, (4 << 24) | (5 << 16) | (0 << 8) | 255, 0, 0, 0,
                                                     [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5740, v.sysid, [0] * 18)
    return None
