"""Failure injection, watched only on the wire as a GCS sees it: the real `python -m sitl`
over UDP, pymavlink as the client. Battery OFF and cleared (MAV_CMD_INJECT_FAILURE),
low/critical voltage failsafes through BATT_* parameters, link loss with the GCS failsafe,
and the scheduled `--fault` option."""
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from .test_sitl_e2e import Sitl  # noqa: E402

PREARM = 0x10000000
COPTER_RTL, COPTER_LAND, PLANE_RTL = 6, 9, 11


@pytest.fixture
def sitl_run():
    made = []

    def start(*args):
        s = Sitl(list(args))
        made.append(s)
        return s
    yield start
    for s in made:
        s.close()


def param_set(s, sysid, name, value, ptype=9):
    s.send(sysid, mav.MAVLink_param_set_message(sysid, 1, name.encode(), value, ptype))
    pv = s.wait("PARAM_VALUE", sysid, lambda m: m.param_id == name, timeout=3)
    assert pv.param_value == pytest.approx(value)


def copter_up(s, sysid=1, alt=15):
    assert s.command(sysid, 176, 1, 4) == 0
    assert s.command(sysid, 400, 1) == 0
    assert s.command(sysid, 22, 0, 0, 0, 0, 0, 0, alt) == 0
    s.wait("GLOBAL_POSITION_INT", sysid, lambda m: m.relative_alt > (alt - 1) * 1000, timeout=10)


def test_battery_off_lands_and_disarms_then_cleared_battery_rearms(sitl_run):
    s = sitl_run("--vehicle", "multirotor")
    copter_up(s)
    mark = len(s.history)
    assert s.command(1, 420, 100, 1, 0) == 0                       # SYSTEM_BATTERY, OFF
    b = s.wait("BATTERY_STATUS", 1, lambda m: m.charge_state == 5, timeout=3)
    assert b.battery_remaining == 0 and b.voltages[0] in (0, 65535)
    s.wait("HEARTBEAT", 1, lambda m: m.system_status == 5 and m.base_mode & 128, timeout=3)   # CRITICAL
    s.wait("EXTENDED_SYS_STATE", 1, lambda m: m.landed_state == 4, timeout=3)                # landing
    assert any(m.get_type() == "STATUSTEXT" and m.get_srcSystem() == 1 and "Battery" in m.text and m.severity <= 2
               for m in s.history[mark:])
    s.wait("HEARTBEAT", 1, lambda m: not m.base_mode & 128 and m.custom_mode == COPTER_LAND, timeout=20)
    s.wait("EXTENDED_SYS_STATE", 1, lambda m: m.landed_state == 1, timeout=3)
    st = s.wait("SYS_STATUS", 1, timeout=3)
    assert st.onboard_control_sensors_enabled & PREARM and not st.onboard_control_sensors_health & PREARM
    assert not st.onboard_control_sensors_health & 0x02000000      # battery unhealthy
    assert s.command(1, 400, 1) == 2                               # DENIED: pre-arm fails
    assert s.command(1, 420, 100, 0, 0) == 0                       # failure cleared (OK)
    s.wait("BATTERY_STATUS", 1, lambda m: m.charge_state == 1 and m.battery_remaining > 95, timeout=3)
    s.wait("SYS_STATUS", 1, lambda m: m.onboard_control_sensors_health & PREARM, timeout=3)
    assert s.command(1, 176, 1, 4) == 0                            # GUIDED (LAND on the ground disarms)
    assert s.command(1, 400, 1) == 0                               # re-arms
    s.wait("HEARTBEAT", 1, lambda m: m.base_mode & 128 and m.system_status == 4, timeout=3)


def test_low_then_critical_voltage_failsafes_follow_the_parameters(sitl_run):
    s = sitl_run("--vehicle", "multirotor", "--vehicle", "fixedwing")
    copter_up(s)
    # copter: low -> BATT_FS_LOW_ACT 2 = RTL; critical -> BATT_FS_CRT_ACT 1 = LAND
    param_set(s, 1, "BATT_LOW_TIMER", 1, 6)
    mark = len(s.history)
    param_set(s, 1, "BATT_LOW_VOLT", 30.0)                         # far above the pack: fires at once
    s.wait("BATTERY_STATUS", 1, lambda m: m.charge_state == 2, timeout=3)
    s.wait("HEARTBEAT", 1, lambda m: m.custom_mode == COPTER_RTL and m.system_status == 5, timeout=3)
    assert any(m.get_type() == "STATUSTEXT" and m.get_srcSystem() == 1 and "Battery 1 is low" in m.text
               for m in s.history[mark:])
    param_set(s, 1, "BATT_CRT_VOLT", 29.0)
    s.wait("BATTERY_STATUS", 1, lambda m: m.charge_state == 3, timeout=3)
    s.wait("HEARTBEAT", 1, lambda m: m.custom_mode == COPTER_LAND, timeout=3)
    s.wait("HEARTBEAT", 1, lambda m: not m.base_mode & 128, timeout=30)
    st = s.wait("SYS_STATUS", 1, timeout=3)
    assert not st.onboard_control_sensors_health & PREARM          # low battery fails pre-arm
    # plane: BATT_FS_LOW_ACT set to 1 (RTL) by PARAM_SET, then low voltage in flight
    param_set(s, 2, "BATT_FS_LOW_ACT", 1, 2)
    param_set(s, 2, "BATT_LOW_TIMER", 1, 6)
    assert s.command(2, 22, 0, 0, 0, 0, 0, 0, 40) == 0 and s.command(2, 400, 1) == 0
    s.wait("GLOBAL_POSITION_INT", 2, lambda m: m.relative_alt > 30000, timeout=10)
    param_set(s, 2, "BATT_LOW_VOLT", 30.0)
    s.wait("BATTERY_STATUS", 2, lambda m: m.charge_state == 2, timeout=3)
    s.wait("HEARTBEAT", 2, lambda m: m.custom_mode == PLANE_RTL and m.system_status == 5, timeout=3)


def test_link_failure_goes_silent_gcs_failsafe_rtl_and_comes_back(sitl_run):
    s = sitl_run("--vehicle", "multirotor", "--speedup", "10")
    copter_up(s)
    assert s.command(1, 420, 105, 1, 0, 12) == 0                   # SYSTEM_MAVLINK_SIGNAL, OFF, 12 s
    times = [[m.time_boot_ms for m in s.history if m.get_type() == "GLOBAL_POSITION_INT"
              and m.get_srcSystem() == 1][-1]]                     # last heard before the ACK
    after = []
    back_on_air = False
    end = time.time() + 10   # bounded; breaks at the first heartbeat after the outage
    while time.time() < end:
        m = s.conn.recv_match(blocking=True, timeout=0.2)
        if m is None or m.get_srcSystem() != 1:
            continue
        if m.get_type() == "GLOBAL_POSITION_INT":
            times.append(m.time_boot_ms)
            # the first position after a gap of more than 5 s: the link is back
            back_on_air = back_on_air or (len(times) >= 2 and times[-1] - times[-2] > 5000)
        if back_on_air:
            after.append(m)
            if m.get_type() == "HEARTBEAT":
                break
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert max(gaps) >= 11500, gaps                                # silent for the whole outage
    back = after[-1]
    assert back.get_type() == "HEARTBEAT" and back.custom_mode == COPTER_RTL   # GCS failsafe (5 s): RTL
    # it answers commands again
    assert s.command(1, 176, 1, 5) == 0
    s.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 5, timeout=3)


def test_scheduled_faults_from_the_command_line(sitl_run):
    s = sitl_run("--vehicle", "multirotor", "--vehicle", "multirotor", "--speedup", "10",
                 "--fault", "3:1:link:6", "--fault", "4:2:battery", "--fault", "9:2:battery-clear")
    seen1 = []
    batt2 = []
    end = time.time() + 4
    while time.time() < end:
        m = s.conn.recv_match(type=["GLOBAL_POSITION_INT", "BATTERY_STATUS"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == 1:
            seen1.append(m.time_boot_ms)
        if m.get_type() == "BATTERY_STATUS" and m.get_srcSystem() == 2:
            batt2.append(m.charge_state)
        if seen1 and seen1[-1] > 12000 and 1 in batt2[-3:] and 5 in batt2:
            break
    assert seen1 and seen1[-1] > 10000
    assert not [t for t in seen1 if 3300 < t < 8700], seen1          # sysid 1 silent from 3 s to 9 s
    assert any(t < 3100 for t in seen1) and any(t > 9000 for t in seen1)
    i = batt2.index(5)
    assert 1 in batt2[i:]                                            # failed at 4 s, cleared at 9 s
