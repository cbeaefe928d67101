"""PX4 personality of the built-in SITL, without sockets: mode encoding, commands, the
PX4 mission protocol (seq 0 = first item), parameters, battery failsafe."""
from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.autopilot import px4 as X
from sitl.cli import parse_args
from sitl.fleet import Fleet
from sitl.geo import Geo
from sitl.mavlink.px4_mission import Px4MissionServer
from sitl.mission_item import MissionItem
from sitl.px4_vehicle import Px4Vehicle
from sitl.testing import FakeGCS
from sitl.vehicle import Vehicle

HOME = (43.5645, 1.4790, 150.0)
GEO = Geo(*HOME)
NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = 16, 21, 22


def e7(dlat, dlon):
    return int(round((HOME[0] + dlat) * 1e7)), int(round((HOME[1] + dlon) * 1e7))


class Rig:
    def __init__(self, kind="multirotor"):
        self.fleet = Fleet(GEO, [f"{kind}:px4"])
        self.v: Px4Vehicle = self.fleet.vehicles[0]
        self.gcs = FakeGCS()

    def send(self, msg):
        return self.v.handle(self.gcs.wire(msg), self.fleet.t)

    def cmd(self, command, *p):
        p = list(p) + [0.0] * (7 - len(p))
        out = self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))
        return out[0].result, out[1:]

    def cmd_int(self, command, frame, p, x, y, z):
        out = self.send(mav.MAVLink_command_int_message(1, 1, frame, command, 0, 0, *p, x, y, z))
        return out[0].result

    def run(self, seconds, until=None):
        out = []
        end = self.fleet.t + seconds
        while self.fleet.t < end:
            self.fleet.step(0.05)
            out += self.v.tick(self.fleet.t)
            if until is not None and until(self):
                break
        return out

    def upload(self, items):
        out = self.send(mav.MAVLink_mission_count_message(1, 1, len(items), 0))
        for it in items:
            assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].seq == it.seq
            out = self.send(it)
        assert out[0].get_type() == "MISSION_ACK", out
        return out[0].type

    def mode(self):
        hb = self.v.build(0, self.fleet.t)
        return X.decode(hb.custom_mode)


def wp(seq, dlat, dlon, alt, cmd=NAV_WAYPOINT, current=0):
    lat, lon = e7(dlat, dlon)
    return mav.MAVLink_mission_item_int_message(1, 1, seq, 6, cmd, current, 1, 0, 0, 0, 0, lat, lon, alt, 0)


MISSION = [wp(0, 0.0005, 0, 20), wp(1, 0.0005, 0.0007, 25), wp(2, 0, 0.0007, 25), wp(3, 0, 0.0010, 25)]


# ------------------------------------------------------------------ encoding
def test_custom_mode_encoding_matches_px4_custom_mode_h():
    assert X.encode(X.M_MISSION) == (4 << 16) | (4 << 24) == 67371008
    assert X.encode(X.M_POSCTL) == 3 << 16
    assert X.decode(X.encode(X.M_RTL)) == (4, 5)
    assert X.normalise(4, 0) == X.M_MISSION and X.normalise(3, 1) == X.M_POSCTL
    assert X.name(X.M_LOITER) == "AUTO.LOITER" and X.name(X.M_OFFBOARD) == "OFFBOARD"


def test_base_mode_flags_as_heartbeat_hpp():
    bm = X.base_mode(False, X.M_MISSION, True)
    assert bm == 1 | 4 | 8 | 16 | 128
    assert X.base_mode(False, X.M_POSCTL, False) == 1 | 64 | 16
    assert X.base_mode(True, X.M_MANUAL, False) == 1 | 64            # fixed-wing manual: no attitude control
    assert X.base_mode(False, X.M_OFFBOARD, True) == 1 | 16 | 128


def test_cli_autopilot_flag_and_per_vehicle_suffix():
    ns = parse_args(["--autopilot", "px4", "--multirotor", "2", "--vehicle", "fixedwing:ardupilot"])
    assert ns.vehicles == ["multirotor:px4", "multirotor:px4", "fixedwing"]
    ns = parse_args(["--vehicle", "multirotor:px4", "--vehicle", "plane"])
    assert ns.vehicles == ["multirotor:px4", "fixedwing"]
    fl = Fleet(GEO, ns.vehicles)
    assert isinstance(fl.vehicles[0], Px4Vehicle) and not isinstance(fl.vehicles[1], Px4Vehicle)
    assert fl.vehicles[0].kind == "multirotor"
    with pytest.raises(SystemExit):
        parse_args(["--vehicle", "multirotor:inav"])


def test_heartbeat_and_autopilot_version():
    r = Rig()
    hb = r.v.build(0, 0.0)
    assert (hb.type, hb.autopilot, hb.system_status) == (2, 12, 3)
    assert X.decode(hb.custom_mode) == X.M_POSCTL and hb.base_mode & 1 and not hb.base_mode & 128
    res, extra = r.cmd(512, 148)
    assert res == 0
    av = extra[0]
    assert av.get_type() == "AUTOPILOT_VERSION"
    assert av.flight_sw_version >> 16 == (1 << 8) | 15 and av.flight_sw_version & 0xFF == 255
    assert av.capabilities & (4 | 8 | 8192) == 4 | 8 | 8192
    assert Rig("fixedwing").v.build(0, 0.0).type == 1


# ------------------------------------------------------------------ modes and commands
def test_do_set_mode_main_sub_and_rejections():
    r = Rig()
    assert r.cmd(176, 1, 4, 3)[0] == 0 and r.mode() == X.M_LOITER
    assert r.cmd(176, 1, 3, 0)[0] == 0 and r.mode() == X.M_POSCTL
    assert r.cmd(176, 1, 4, 4)[0] == 1                               # no mission: TEMPORARILY_REJECTED
    assert r.cmd(176, 1, 4, 8)[0] == 1                               # FOLLOW_TARGET: nothing to follow
    assert r.cmd(176, 1, 4, 42)[0] == 1                              # unknown sub-mode
    assert r.cmd(176, 1, 6, 0)[0] == 1                               # OFFBOARD without setpoints
    r.upload(MISSION)
    assert r.cmd(176, 1, 4, 0)[0] == 0 and r.mode() == X.M_MISSION   # AUTO sub 0 = MISSION
    assert r.cmd(176, 1, 4, 6)[0] == 0 and r.mode() == X.M_LAND
    # SET_MODE with the packed custom_mode
    r.send(mav.MAVLink_set_mode_message(1, 1, X.encode(X.M_RTL)))
    assert r.mode() == X.M_RTL
    # base_mode only: AUTO flag -> MISSION
    assert r.cmd(176, 4 | 64)[0] == 0 and r.mode() == X.M_MISSION


def test_takeoff_then_hold_reposition_and_change_altitude():
    r = Rig()
    assert r.cmd(400, 1)[0] == 0
    res, _ = r.cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, HOME[2] + 12)
    assert res == 0 and r.mode() == X.M_TAKEOFF
    r.run(30, until=lambda r: r.mode() == X.M_LOITER)
    assert r.mode() == X.M_LOITER and r.v.ap.kin.z == pytest.approx(12, abs=1)
    # DO_REPOSITION needs exactly the change-mode flag
    lat, lon = e7(0.0003, 0)
    assert r.cmd_int(192, 6, (-1, 0, 0, math.nan), lat, lon, 20) == 3
    assert r.cmd_int(192, 6, (-1, 1, 0, math.nan), lat, lon, 20) == 0
    r.run(40)
    k = r.v.ap.kin
    assert r.mode() == X.M_LOITER and k.z == pytest.approx(20, abs=1)
    assert GEO.to_e7(k.x, k.y)[0] == pytest.approx(lat, abs=30)
    # altitude only (lat/lon unset): keeps the position
    assert r.cmd_int(192, 6, (-1, 1, 0, math.nan), 0x7FFFFFFF, 0x7FFFFFFF, 30) == 0
    r.run(20)
    assert r.v.ap.kin.z == pytest.approx(30, abs=1) and GEO.to_e7(r.v.ap.kin.x, 0)[0] != 0
    assert math.hypot(r.v.ap.kin.x - k.x, r.v.ap.kin.y - k.y) < 3
    # DO_CHANGE_ALTITUDE: accepted, AUTO.LOITER, p1 AMSL
    assert r.cmd(186, HOME[2] + 15, 3)[0] == 0 and r.mode() == X.M_LOITER
    r.run(20)
    assert r.v.ap.kin.z == pytest.approx(15, abs=1)


def test_mission_start_arms_and_denies_without_mission():
    r = Rig()
    res, extra = r.cmd(300, 0, 0)
    assert res == 2
    assert "Mission start denied! No valid mission" in [m.text for m in extra if m.get_type() == "STATUSTEXT"]
    r.upload(MISSION)
    assert r.cmd(300, 7, 0)[0] == 2                                    # first item out of range
    assert r.cmd(300, 0, 0)[0] == 0
    assert r.v.ap.armed and r.mode() == X.M_MISSION


# ------------------------------------------------------------------ mission protocol
def test_mission_seq0_is_first_item_and_download_returns_upload():
    r = Rig()
    assert r.upload(MISSION) == 0
    assert r.v.missions.count == 4
    assert len(r.v.ap.mission) == 5 and r.v.ap.mission[1].x == MISSION[0].x   # core shape: home + items
    cnt = r.send(mav.MAVLink_mission_request_list_message(1, 1, 0))[0]
    assert cnt.get_type() == "MISSION_COUNT" and cnt.count == 4
    for i, want in enumerate(MISSION):
        got = r.send(mav.MAVLink_mission_request_int_message(1, 1, i, 0))[0]
        assert (got.seq, got.command, got.frame, got.x, got.y, got.z) == (i, want.command, 6, want.x, want.y, want.z)
        assert got.current == (1 if i == 0 else 0)
    got = r.send(mav.MAVLink_mission_request_message(1, 1, 1, 0))[0]    # float request -> float item
    assert got.get_type() == "MISSION_ITEM" and got.x == pytest.approx(MISSION[1].x * 1e-7)
    assert r.send(mav.MAVLink_mission_request_int_message(1, 1, 4, 0))[0].get_type() == "MISSION_ACK"
    mc = r.v.build(42, 0.0)
    assert (mc.seq, mc.total) == (0, 4)
    # clear
    assert r.send(mav.MAVLink_mission_clear_all_message(1, 1, 0))[0].type == 0
    assert r.send(mav.MAVLink_mission_request_list_message(1, 1, 0))[0].count == 0


def test_mission_server_retries_at_250ms_and_times_out_after_5s():
    srv = Px4MissionServer(1, lambda: MissionItem(0, 0, 16))
    g = FakeGCS()
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].seq == 0
    assert srv.tick(0.2) == []
    again = srv.tick(0.3)
    assert again[0].get_type() == "MISSION_REQUEST_INT" and again[0].seq == 0
    out = srv.handle(g.wire(wp(0, 0, 0, 10)), 0.4)
    assert out[0].seq == 1
    assert srv.handle(g.wire(wp(0, 0, 0, 10)), 0.45) == []          # duplicate ignored
    end = srv.tick(5.5)
    assert [m.get_type() for m in end] == ["STATUSTEXT"] and end[0].text == "Operation timeout"
    assert srv.upload is None and srv.count == 0                      # old (empty) mission kept


def test_upload_current_flag_restarts_there():
    r = Rig()
    items = [wp(i, 0.0001 * i, 0, 20, current=1 if i == 2 else 0) for i in range(4)]
    r.upload(items)
    assert r.v.wire_current() == 2


def test_multirotor_flies_mission_with_item_reached_for_every_item():
    r = Rig()
    r.upload(MISSION)
    assert r.cmd(400, 1)[0] == 0
    assert r.cmd(176, 1, 4, 4)[0] == 0
    out = r.run(120, until=lambda r: r.v.ap.mission_state == 5)
    reached = [m.seq for m in out if m.get_type() == "MISSION_ITEM_REACHED"]
    firsts = sorted(set(reached))
    assert firsts == [0, 1, 2, 3]
    assert r.mode() == X.M_MISSION                                      # stays in mission, loitering
    texts = [m.text for m in out if m.get_type() == "STATUSTEXT"]
    assert "Mission finished, loitering" in texts and "Takeoff detected" in texts
    assert not any(t.startswith(("Mode ", "Mission: ", "Reached")) for t in texts)
    curs = [m.seq for m in out if m.get_type() == "MISSION_CURRENT"]
    assert curs == sorted(curs) and curs[-1] == 3


def test_fixedwing_takes_off_from_mission_takeoff_item_and_loiters_at_end():
    r = Rig("fixedwing")
    items = [wp(0, 0.001, 0, 40, NAV_TAKEOFF), wp(1, 0.004, 0, 50), wp(2, 0.004, 0.004, 50)]
    r.upload(items)
    assert r.cmd(300, 0, 0)[0] == 0                                    # MISSION_START arms too
    out = r.run(200, until=lambda r: r.v.ap.mission_state == 5)
    assert sorted({m.seq for m in out if m.get_type() == "MISSION_ITEM_REACHED"}) == [0, 1, 2]
    assert r.mode() == X.M_MISSION
    r.run(20)
    assert r.mode() == X.M_MISSION and r.v.ap.kin.z > 30


# ------------------------------------------------------------------ params
def test_px4_parameter_names_and_bytewise_ints():
    r = Rig()
    out = r.send(mav.MAVLink_param_request_list_message(1, 1))
    names = {m.param_id for m in out}
    assert {"MAV_SYS_ID", "COM_LOW_BAT_ACT", "BAT_CRIT_THR", "BAT_LOW_THR", "MIS_TAKEOFF_ALT", "NAV_ACC_RAD",
            "MPC_XY_CRUISE"} <= names
    assert not any(n.startswith(("WPNAV_", "SYSID_", "BATT_")) for n in names)
    sysid = next(m for m in out if m.param_id == "MAV_SYS_ID")
    assert sysid.param_type == 6 and struct.unpack("<i", struct.pack("<f", sysid.param_value))[0] == 1
    assert "FW_AIRSPD_TRIM" in {m.param_id for m in Rig("fixedwing").send(mav.MAVLink_param_request_list_message(1, 1))}
    # PARAM_SET drives the flight: MPC_XY_CRUISE -> copter speed limit
    ack = r.send(mav.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 8.0, 9))
    assert ack[0].param_value == pytest.approx(8.0) and r.v.params.get("WPNAV_SPEED") == pytest.approx(800)
    raw = struct.unpack("<f", struct.pack("<i", 2))[0]
    r.send(mav.MAVLink_param_set_message(1, 1, b"COM_LOW_BAT_ACT", raw, 6))
    assert r.v.params.get("COM_LOW_BAT_ACT") == 2


# ------------------------------------------------------------------ battery
def _airborne(r, alt=15):
    r.cmd(400, 1)
    r.cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, HOME[2] + alt)
    r.run(30, until=lambda r: r.mode() == X.M_LOITER)
    assert r.v.ap.kin.airborne


def test_battery_levels_warn_then_rtl_then_land():
    r = Rig()
    _airborne(r)
    v = r.v
    texts = []
    for soc, mode in ((0.14, X.M_LOITER), (0.06, X.M_RTL), (0.04, X.M_LAND)):
        v.battery = type(v.battery)(capacity_mah=v.battery.capacity_mah, consumed_mah=(1 - soc) * v.battery.capacity_mah)
        out = r.run(0.5)
        texts += [m.text for m in out if m.get_type() == "STATUSTEXT"]
        assert r.mode() == mode, (soc, X.name(r.mode()))
    assert texts[:3] == ["Low battery level! Return advised", "Critical battery level!, executing RTL",
                         "Dangerous battery level!, landing"]
    assert v.build(147, r.fleet.t).charge_state == 4
    assert v.build(0, r.fleet.t).system_status == 5                    # CRITICAL: armed in failsafe


def test_warning_only_when_com_low_bat_act_is_zero():
    r = Rig()
    r.v.params.set("COM_LOW_BAT_ACT", 0)
    _airborne(r)
    v = r.v
    v.battery = type(v.battery)(capacity_mah=v.battery.capacity_mah, consumed_mah=0.96 * v.battery.capacity_mah)
    out = r.run(0.5)
    assert r.mode() == X.M_LOITER
    assert "Dangerous battery level!, please land!" in [m.text for m in out if m.get_type() == "STATUSTEXT"]


def test_injected_battery_failure_lands():
    r = Rig()
    _airborne(r)
    res, extra = r.cmd(420, 100, 1)
    assert res == 0
    texts = [m.text for m in extra if m.get_type() == "STATUSTEXT"]
    assert "Battery failure detected" in texts
    assert r.mode() == X.M_LAND
    out = r.run(60, until=lambda r: not r.v.ap.armed)
    assert not r.v.ap.armed and r.v.ap.kin.z < 0.1
    texts = [m.text for m in out if m.get_type() == "STATUSTEXT"]
    assert "Landing detected" in texts and "Disarmed by landing" in texts
    assert r.cmd(400, 1)[0] == 1                                        # no arming with a dead battery


def test_ardupilot_default_is_unchanged():
    fl = Fleet(GEO, ["multirotor"])
    v = fl.vehicles[0]
    assert type(v) is Vehicle and v.build(0, 0.0).autopilot == 3


def test_fixedwing_takeoff_hold_and_land_command():
    r = Rig("fixedwing")
    assert r.cmd(400, 1)[0] == 0
    assert r.cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, HOME[2] + 40)[0] == 0
    assert r.mode() == X.M_TAKEOFF
    r.run(120, until=lambda r: r.mode() == X.M_LOITER)
    assert r.mode() == X.M_LOITER and r.v.ap.kin.z == pytest.approx(40, abs=2)
    res, extra = r.cmd(21)
    assert res == 0 and r.mode() == X.M_LAND
    assert "Landing at current position" in [m.text for m in extra if m.get_type() == "STATUSTEXT"]
    out = r.run(400, until=lambda r: not r.v.ap.armed)
    assert not r.v.ap.armed and r.v.ap.kin.z < 0.5
    assert {X.decode(m.custom_mode) for m in out if m.get_type() == "HEARTBEAT"} == {X.M_LAND}


def test_datalink_loss_uses_com_dl_loss_t_and_nav_dll_act():
    r = Rig()
    _airborne(r)
    r.v.fail_link(r.fleet.t, None)
    r.v.handle_pending_link()
    r.run(9)
    assert r.mode() == X.M_LOITER                                       # NAV_DLL_ACT 0 (PX4 default): nothing
    r.v.clear_link(r.fleet.t)
    r.v.params.set("NAV_DLL_ACT", 2)
    r.v.fail_link(r.fleet.t, None)
    r.v.handle_pending_link()
    r.run(9)
    assert r.mode() == X.M_LOITER                                       # COM_DL_LOSS_T = 10 s
    r.run(2)
    assert r.mode() == X.M_RTL
