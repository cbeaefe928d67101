"""Autopilot + vehicle logic in-process (no sockets): missions, altitude change,
failures, copter guided flight, command semantics."""
import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from .sitl_sim import GEO, HOME, Sim  # noqa: F401  (HOME used by the tests below)


def ll(x, y):
    la, lo = GEO.to_latlon(x, y)
    return float(la), float(lo)


MISSION = [(22, 0, 0, 50, (0, 0, 0, 0)), (16, *ll(0, 500), 50, (0,) * 4), (16, *ll(500, 800), 60, (0,) * 4),
           (16, *ll(800, 300), 50, (0,) * 4), (17, *ll(400, 400), 50, (0, 0, 80, 0))]
LANDING = [(189, 0, 0, 0, (0,) * 4), (16, *ll(0, -400), 30, (0,) * 4), (21, *ll(0, 0), 0, (0,) * 4)]


def _reached(sim, sysid=1):
    return [m.seq for m in sim.msgs("MISSION_ITEM_REACHED", sysid)]


def test_plane_flies_mission_to_loiter():
    sim = Sim(["fixedwing"])
    sim.upload(MISSION)
    assert sim.cmd(176, 1, 10) == 0
    assert sim.cmd(400, 1) == 0
    assert sim.run(400, until=lambda: 5 in _reached(sim))
    assert _reached(sim) == [1, 2, 3, 4, 5]
    assert "Mission: 2 WP" in sim.texts() and any(t.startswith("Reached waypoint #2") for t in sim.texts())
    sim.run(60)
    v = sim.v()
    k = v.ap.kin
    r = math.hypot(k.x - 400, k.y - 400)
    assert abs(r - 80) < 15 and abs(k.z - 50) < 3        # circling the loiter point at its radius
    assert k.airspeed >= 10
    cur = [m.seq for m in sim.msgs("MISSION_CURRENT")]
    assert cur[-1] == 5 and sorted(set(cur)) == [1, 2, 3, 4, 5]


def test_do_change_altitude_plane_semantics():
    """ArduPlane: overrides next_WP_loc.alt only; the next waypoint restores its own altitude."""
    sim = Sim(["fixedwing"])
    sim.upload(MISSION)
    sim.cmd(176, 1, 10)
    sim.cmd(400, 1)
    sim.run(200, until=lambda: 2 in _reached(sim))          # now flying to seq 3 (alt 60)
    assert sim.cmd(186, 90, 3) == 0                          # 90 m relative to home
    sim.run(30)
    assert abs(sim.v().ap.kin.z - 90) < 5
    sim.run(200, until=lambda: 3 in _reached(sim))          # next WP (50 m) brings its altitude back
    sim.run(15)
    assert abs(sim.v().ap.kin.z - 50) < 5
    sim.run(200, until=lambda: 5 in _reached(sim))          # loitering forever: change sticks
    assert sim.cmd(186, 150 + 70, 0) == 0                    # AMSL frame
    sim.run(40)
    assert abs(sim.v().ap.kin.z - 70) < 5
    assert sim.cmd(186, 70, 8) == 2                          # unsupported frame -> DENIED


def test_battery_failure_plane_lands_via_do_land_start():
    sim = Sim(["fixedwing"])
    sim.upload(MISSION[:-1] + LANDING)
    sim.cmd(176, 1, 10)
    sim.cmd(400, 1)
    sim.run(200, until=lambda: 2 in _reached(sim))
    assert sim.cmd(420, 100, 1, 0) == 0
    v = sim.v()
    sim.run(2)
    assert sim.msgs("BATTERY_STATUS")[-1].charge_state == 5
    assert sim.msgs("HEARTBEAT")[-1].system_status == 5
    assert any("Battery 1 failed" in t for t in sim.texts())
    assert v.ap.mode == 10 and v.ap.current >= 5
    assert sim.run(400, until=lambda: not v.ap.armed)
    assert 7 in _reached(sim) and "Landed" in sim.texts()
    assert not v.ap.kin.airborne and math.hypot(v.ap.kin.x, v.ap.kin.y) < 150
    sim.run(3)
    assert sim.msgs("EXTENDED_SYS_STATE")[-1].landed_state == 1
    assert sim.msgs("HEARTBEAT")[-1].base_mode & 128 == 0
    assert sim.cmd(400, 1) == 2                             # refuses to arm while failed
    assert any(t.startswith("PreArm: Battery") for t in sim.texts())
    assert sim.cmd(420, 100, 0, 0) == 0                     # cleared: fresh battery
    assert sim.cmd(400, 1) == 0


def test_battery_failure_plane_without_landing_sequence_goes_home():
    sim = Sim(["fixedwing"])
    sim.upload(MISSION)
    sim.cmd(176, 1, 10)
    sim.cmd(400, 1)
    sim.run(200, until=lambda: 3 in _reached(sim))
    sim.cmd(420, 100, 1)
    v = sim.v()
    assert sim.run(500, until=lambda: not v.ap.armed)
    assert not v.ap.kin.airborne and math.hypot(v.ap.kin.x, v.ap.kin.y) < 150


def test_copter_guided_takeoff_hover_land():
    sim = Sim(["multirotor"])
    v = sim.v()
    assert sim.cmd(22, 0, 0, 0, 0, 0, 0, 20) == 4           # not GUIDED/armed: FAILED
    assert sim.cmd(176, 1, 4) == 0
    assert sim.cmd(400, 1) == 0
    assert sim.cmd(22, 0, 0, 0, 0, 0, 0, 20) == 0
    sim.run(25)
    assert abs(v.ap.kin.z - 20) < 0.5 and v.ap.kin.groundspeed < 0.1
    sim.run(10)
    assert abs(v.ap.kin.z - 20) < 0.5                        # hovering
    assert sim.cmd(186, 40, 3) == 3                          # ArduCopter: no handler -> UNSUPPORTED
    # DO_REPOSITION (COMMAND_INT) in GUIDED
    la, lo = ll(100, 50)
    out = sim.send(mav.MAVLink_command_int_message(1, 1, 6, 192, 0, 0, -1, 0, 0, 0,
                                                   int(la * 1e7), int(lo * 1e7), 30))
    assert out[0].result == 0
    sim.run(40)
    assert math.hypot(v.ap.kin.x - 100, v.ap.kin.y - 50) < 1 and abs(v.ap.kin.z - 30) < 0.5
    assert sim.cmd(176, 1, 9) == 0                           # LAND
    assert sim.run(120, until=lambda: not v.ap.armed)
    assert not v.ap.kin.airborne and "Landed" in sim.texts()


def test_copter_auto_mission_and_battery_failure_lands_here():
    sim = Sim(["multirotor"])
    sim.upload([(22, 0, 0, 20, (0,) * 4), (16, *ll(0, 100), 20, (0,) * 4), (16, *ll(100, 100), 25, (0,) * 4)])
    sim.cmd(176, 1, 3)
    sim.cmd(400, 1)
    assert sim.run(100, until=lambda: 3 in _reached(sim))
    assert _reached(sim) == [1, 2, 3]
    sim.run(5)
    v = sim.v()
    assert math.hypot(v.ap.kin.x - 100, v.ap.kin.y - 100) < 2.5 and v.ap.kin.airborne   # hovers at the end
    sim.cmd(420, 100, 1)
    assert v.ap.mode == 9
    assert sim.run(100, until=lambda: not v.ap.armed)
    assert math.hypot(v.ap.kin.x - 100, v.ap.kin.y - 100) < 3


def test_command_semantics_duplicates_unknown_and_addressing():
    sim = Sim(["fixedwing", "multirotor"])
    assert sim.cmd(400, 1) == 0
    n_texts = len(sim.texts())
    assert sim.cmd(400, 1, confirmation=1) == 0               # duplicate: ACK again, no second "armed"
    assert len(sim.texts()) == n_texts
    assert sim.cmd(31337) == 3                                # unknown -> UNSUPPORTED
    assert sim.send(mav.MAVLink_command_long_message(9, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)) == []
    assert sim.send(mav.MAVLink_command_long_message(1, 42, 400, 0, 1, 0, 0, 0, 0, 0, 0)) == []
    ack = sim.send(mav.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
    assert ack[0].target_system == 255 and ack[0].target_component == 190
    assert ack[1].get_type() == "AUTOPILOT_VERSION" and ack[1].capabilities & (4 | 8 | 8192) == 4 | 8 | 8192
    assert sim.cmd(511, 33, 1e6) == 0                         # GLOBAL_POSITION_INT at 1 Hz
    sim.log[1].clear()
    sim.run(10)
    assert 9 <= len(sim.msgs("GLOBAL_POSITION_INT")) <= 11
    assert sim.cmd(21) == 2                                   # plane NAV_LAND without DO_LAND_START: DENIED
    hb = sim.msgs("HEARTBEAT")[-1]
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.system_status) == (1, 3, 0, 4)
    hb2 = sim.msgs("HEARTBEAT", 2) or []
    sim.run(1)
    hb2 = sim.msgs("HEARTBEAT", 2)[-1]
    assert (hb2.type, hb2.custom_mode, hb2.system_status, hb2.base_mode & 128) == (2, 0, 3, 0)


def test_param_set_changes_flight():
    sim = Sim(["fixedwing"])
    g = sim.g
    out = sim.send(mav.MAVLink_param_request_list_message(1, 1))
    assert len(out) >= 15 and all(m.get_type() == "PARAM_VALUE" for m in out)
    assert out[0].param_count == len(out) and [m.param_index for m in out] == list(range(len(out)))
    out = sim.send(mav.MAVLink_param_set_message(1, 1, b"AIRSPEED_CRUISE", 20.0, 9))
    assert out[0].param_id == "AIRSPEED_CRUISE" and out[0].param_value == 20.0
    out = sim.send(mav.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1))
    assert out[0].param_value == 20
    sim.cmd(176, 1, 13)                                      # TAKEOFF mode
    sim.cmd(400, 1)
    sim.run(60)
    assert abs(sim.v().ap.kin.airspeed - 20) < 0.5


def test_link_failure_goes_silent_flies_rtl_and_recovers():
    sim = Sim(["multirotor"])
    v = sim.v()
    sim.cmd(176, 1, 4)
    sim.cmd(400, 1)
    sim.cmd(22, 0, 0, 0, 0, 0, 0, 10)
    sim.run(15)
    assert sim.cmd(420, 105, 1, 0, 30) == 0                 # ACK still goes out, then silence for 30 s
    sim.log[1].clear()
    sim.run(10)
    assert sim.log[1] == [] and v.ap.mode == 6              # silent; GCS failsafe -> RTL after 5 s
    assert sim.send(mav.MAVLink_command_long_message(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0)) == []
    sim.run(25)
    assert sim.msgs("HEARTBEAT")                            # link back after p4 seconds
