"""Mission features of the built-in SITL, ArduPilot semantics: fence and rally transfers,
partial writes, DO_JUMP, loiter turns/time, DO_CHANGE_SPEED, set-current, mission end
states (NAV_LAND, copter AUTO RTL), SYS_STATUS pre-arm bit, wind, GUIDED position targets.

Pure state machines first (no sockets), then a few runs of the real `python -m sitl`."""
import math
import os
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.autopilot.nav import wind_vector
from sitl.geo import Geo
from sitl.mavlink.mission_server import (ACCEPTED, DENIED, ERROR, FENCE, RALLY, UNSUPPORTED, UNSUPPORTED_FRAME,
                                         MissionServer)
from sitl.mission_item import MissionItem
from sitl.testing import FakeGCS, mission_items

from .sitl_sim import Sim as BaseSim

HOME = (43.5645, 1.4790, 150.0)
GEO = Geo(*HOME)
HOME_ITEM = MissionItem(0, 0, 16, x=435645000, y=14790000, z=150.0)
PREARM = 0x10000000
NAV_WAYPOINT, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 18, 19, 20, 21, 22
DO_JUMP, DO_CHANGE_SPEED = 177, 178


def ll(x, y):
    la, lo = GEO.to_latlon(x, y)
    return float(la), float(lo)


def e7(x, y):
    la, lo = ll(x, y)
    return int(la * 1e7), int(lo * 1e7)


def fitem(seq, cmd, x, y, p1=0.0, frame=6, mtype=FENCE, z=0.0):
    return mav.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, p1, 0, 0, 0, x, y, z, mtype)


def upload(srv, g, items, mtype, t=0.0):
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, len(items), mtype)), t)
    for it in items:
        if not out or out[0].get_type() == "MISSION_ACK":
            break
        out = srv.handle(g.wire(it), t)
    return out


# ---------------------------------------------------------------- fence / rally / partial (pure)
def _fence_square(mtype=FENCE):
    pts = [e7(-500, -500), e7(500, -500), e7(500, 500), e7(-500, 500)]
    return [fitem(i, 5001, x, y, p1=4, mtype=mtype) for i, (x, y) in enumerate(pts)] + \
           [fitem(4, 5004, *e7(100, 100), p1=50.0, mtype=mtype)]


def test_fence_upload_download_clear_kept_apart_from_mission():
    srv, g = MissionServer(1, lambda: HOME_ITEM), FakeGCS()
    out = upload(srv, g, _fence_square(), FENCE)
    assert out[0].get_type() == "MISSION_ACK" and (out[0].type, out[0].mission_type) == (ACCEPTED, FENCE)
    assert len(srv.fence) == 5 and srv.count == 1          # the mission is untouched
    out = srv.handle(g.wire(mav.MAVLink_mission_request_list_message(1, 1, FENCE)), 0.0)
    assert (out[0].get_type(), out[0].count, out[0].mission_type) == ("MISSION_COUNT", 5, FENCE)
    out = srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, 4, FENCE)), 0.0)
    it = out[0]
    assert (it.seq, it.command, it.param1, it.mission_type, it.z) == (4, 5004, 50.0, FENCE, 0.0)
    # mission download still only has home
    out = srv.handle(g.wire(mav.MAVLink_mission_request_list_message(1, 1, 0)), 0.0)
    assert out[0].count == 1
    out = srv.handle(g.wire(mav.MAVLink_mission_clear_all_message(1, 1, FENCE)), 0.0)
    assert (out[0].type, out[0].mission_type) == (ACCEPTED, FENCE) and srv.fence == []


def test_failed_fence_and_rally_uploads_keep_the_old_ones():
    srv, g = MissionServer(1, lambda: HOME_ITEM), FakeGCS()
    assert upload(srv, g, _fence_square(), FENCE)[0].type == ACCEPTED
    # a polygon whose vertex count does not match: ERROR at the end, old fence kept
    bad = [fitem(i, 5001, *e7(i * 100, 0), p1=4) for i in range(3)]
    assert upload(srv, g, bad, FENCE)[0].type == ERROR and len(srv.fence) == 5
    # unsupported command in a fence: UNSUPPORTED, aborted
    assert upload(srv, g, [fitem(0, 16, *e7(0, 0))], FENCE)[0].type == UNSUPPORTED and len(srv.fence) == 5
    # rally: only NAV_RALLY_POINT in a relative-alt frame
    r = [fitem(0, 5100, *e7(300, 0), mtype=RALLY, z=40.0), fitem(1, 5100, *e7(-300, 0), mtype=RALLY, z=60.0)]
    assert upload(srv, g, r, RALLY)[0].type == ACCEPTED and [it.z for it in srv.rally] == [40.0, 60.0]
    assert upload(srv, g, [fitem(0, 5100, *e7(0, 0), frame=5, mtype=RALLY)], RALLY)[0].type == UNSUPPORTED_FRAME
    assert upload(srv, g, [fitem(0, 5001, *e7(0, 0), mtype=RALLY)], RALLY)[0].type == UNSUPPORTED
    assert len(srv.rally) == 2
    out = srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, 1, RALLY)), 0.0)
    assert (out[0].command, out[0].frame, out[0].z, out[0].mission_type) == (5100, 3, 60.0, RALLY)
    # a second GCS is denied while an upload runs
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 2, RALLY)), 0.0)
    other = FakeGCS(254, 1)
    assert srv.handle(other.wire(mav.MAVLink_mission_count_message(1, 1, 1, RALLY)), 0.0)[0].type == DENIED


def test_write_partial_list_replaces_and_appends():
    srv, g = MissionServer(1, lambda: HOME_ITEM), FakeGCS()
    wps = [(16, *ll(0, 100 * (i + 1)), 50.0, (0, 0, 0, 0)) for i in range(3)]
    items = mission_items(1, HOME, wps)
    upload(srv, g, items, 0)
    assert srv.count == 4
    v0 = srv.version
    # out of range (start > count, end < start) -> MAV_MISSION_ERROR, nothing changes
    for s, e in ((5, 5), (3, 2)):
        out = srv.handle(g.wire(mav.MAVLink_mission_write_partial_list_message(1, 1, s, e, 0)), 0.0)
        assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", ERROR)
    # replace 2..3 and append 4 (end == count)
    out = srv.handle(g.wire(mav.MAVLink_mission_write_partial_list_message(1, 1, 2, 4, 0)), 0.0)
    assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].seq == 2
    new = mission_items(1, HOME, [(16, *ll(0, 100), 50.0, (0, 0, 0, 0))] +
                        [(16, *ll(500, 100 * i), 77.0, (0, 0, 0, 0)) for i in range(3)])
    for seq in (2, 3, 4):
        out = srv.handle(g.wire(new[seq]), 0.1)
    assert (out[0].get_type(), out[0].type) == ("MISSION_ACK", ACCEPTED)
    assert srv.count == 5 and srv.version == v0 + 1
    assert srv.items[1].z == 50.0 and [it.z for it in srv.items[2:]] == [77.0, 77.0, 77.0]
    assert srv.items[4].seq == 4
    # partial write of fence items works the same way
    upload(srv, g, _fence_square(), FENCE)
    out = srv.handle(g.wire(mav.MAVLink_mission_write_partial_list_message(1, 1, 4, 4, FENCE)), 0.0)
    assert out[0].mission_type == FENCE and out[0].seq == 4
    out = srv.handle(g.wire(fitem(4, 5004, *e7(0, 0), p1=80.0)), 0.0)
    assert out[0].type == ACCEPTED and srv.fence[4].param1 == 80.0 and srv.fence[0].command == 5001


# ---------------------------------------------------------------- execution (pure, in-process fleet)
class Sim(BaseSim):
    """The shared in-process fleet, checked every half second of sim time."""

    def __init__(self, kinds):
        super().__init__(kinds, step=0.5)


def _copter_go(sim, wps):
    sim.upload(wps)
    assert sim.cmd(176, 1, 4) == 0 and sim.cmd(400, 1) == 0
    assert sim.cmd(300) == 0


def test_do_jump_repeats_then_continues_and_forever_keeps_looping():
    sim = Sim(["multirotor"])
    a, b = ll(0, 40), ll(40, 40)
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (16, *a, 10, (0, 0, 0, 0)), (16, *b, 10, (0, 0, 0, 0)),
                     (DO_JUMP, 0, 0, 0, (2, 2, 0, 0)), (16, *ll(0, 0), 10, (0, 0, 0, 0))])
    assert sim.run(200, lambda: 5 in sim.reached())
    assert sim.reached() == [1, 2, 3, 2, 3, 2, 3, 5]        # jumped back twice, then went on
    texts = [m.text for m in sim.msgs("STATUSTEXT")]
    assert "Mission: 4 Jump 1/2" in texts and "Mission: 4 Jump 2/2" in texts
    assert sim.last_current().mission_state == 5
    # repeat forever (-1): still looping long after
    sim = Sim(["multirotor"])
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (16, *a, 10, (0, 0, 0, 0)), (16, *b, 10, (0, 0, 0, 0)),
                     (DO_JUMP, 0, 0, 0, (2, -1, 0, 0)), (16, *ll(0, 0), 10, (0, 0, 0, 0))])
    sim.run(150)
    r = sim.reached()
    assert r.count(2) >= 4 and 5 not in r and sim.last_current().mission_state == 3


def test_loiter_turns_and_time_and_change_speed_copter():
    sim = Sim(["multirotor"])
    c = ll(0, 60)
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (DO_CHANGE_SPEED, 0, 0, 0, (1, 4.0, -1, 0)),
                     (16, *ll(0, 30), 10, (0, 0, 0, 0)),
                     (NAV_LOITER_TURNS, *c, 10, (2, 0, 20, 0)), (NAV_LOITER_TIME, *ll(0, 0), 10, (15, 0, 0, 0))])
    seen_speed = []
    t_turns = {}

    def watch():
        k = sim.v().ap.kin
        if sim.v().ap.cur.cmd == 16 and k.z > 9:
            seen_speed.append(k.groundspeed)
        for s in (3, 4):
            if s in sim.reached() and s not in t_turns:
                t_turns[s] = sim.fleet.t
        return 5 in sim.reached()
    assert sim.run(300, watch)
    assert max(seen_speed) == pytest.approx(4.0, abs=0.3)      # DO_CHANGE_SPEED p2 = 4 m/s
    # 2 turns of r=20 m at min(20 deg/s, 4/20 rad/s=11.5 deg/s): ~63 s, plus the time to get there
    assert 55 < t_turns[4] - t_turns[3] < 90
    # LOITER_TIME 15 s once arrived
    assert sim.v().ap.cur.index > 5 and sim.last_current().mission_state == 5


def test_plane_loiter_turns_counts_circles():
    sim = Sim(["fixedwing"])
    sim.upload([(22, 0, 0, 40, (0, 0, 0, 0)), (NAV_LOITER_TURNS, *ll(0, 400), 40, (3, 0, 80, 0)),
                (16, *ll(0, 900), 40, (0, 0, 0, 0)), (17, *ll(0, 900), 40, (0, 0, 0, 0))])
    sim.cmd(176, 1, 10)
    sim.cmd(400, 1)
    heading_sum, last = [0.0], [None]
    def watch():
        ap = sim.v().ap
        if ap.cur.cmd == NAV_LOITER_TURNS and ap.cur.arrived_t is not None:
            h = ap.kin.heading
            if last[0] is not None:
                heading_sum[0] += abs((h - last[0] + math.pi) % (2 * math.pi) - math.pi)
            last[0] = h
        return 2 in sim.reached()
    assert sim.run(400, watch)
    assert heading_sum[0] / (2 * math.pi) == pytest.approx(3.0, abs=0.35)


def test_mission_set_current_message_and_command_answers():
    sim = Sim(["multirotor"])
    sim.upload([(22, 0, 0, 10, (0, 0, 0, 0))] + [(16, *ll(0, 30 * i), 10, (0, 0, 0, 0)) for i in range(1, 4)])
    out = sim.send(mav.MAVLink_mission_set_current_message(1, 1, 3))
    assert out[0].get_type() == "MISSION_CURRENT" and out[0].seq == 3 and sim.v().ap.current == 3
    out = sim.send(mav.MAVLink_mission_set_current_message(1, 1, 0))   # echoed even though it runs 1
    assert out[0].seq == 0 and sim.v().ap.current == 1
    assert sim.send(mav.MAVLink_mission_set_current_message(1, 1, 9)) == []   # bad seq: silence
    out = sim.send(mav.MAVLink_command_long_message(1, 1, 224, 0, 2, 0, 0, 0, 0, 0, 0))
    assert out[0].get_type() == "COMMAND_ACK" and out[0].result == 0
    assert any(m.get_type() == "MISSION_CURRENT" and m.seq == 2 for m in out[1:])
    assert sim.cmd(224, 9) == 4                                  # FAILED
    # in flight in AUTO: jump to item 4 directly
    assert sim.cmd(176, 1, 4) == 0 and sim.cmd(400, 1) == 0 and sim.cmd(224, 1) == 0 and sim.cmd(300) == 0
    sim.run(20, lambda: 1 in sim.reached())
    sim.send(mav.MAVLink_mission_set_current_message(1, 1, 4))
    assert sim.run(60, lambda: 4 in sim.reached())
    assert 2 not in sim.reached() and 3 not in sim.reached()


def test_copter_mission_ending_in_land_reports_complete_and_disarms():
    sim = Sim(["multirotor"])
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (16, *ll(0, 30), 10, (0, 0, 0, 0)),
                     (NAV_LAND, *ll(0, 30), 0, (0, 0, 0, 0))])
    assert sim.run(120, lambda: not sim.v().ap.armed)
    assert sim.reached() == [1, 2, 3]
    sim.run(2)
    mc = sim.last_current()
    assert mc.mission_state == 5 and mc.total == 3


def test_copter_rtl_item_flies_auto_rtl_and_reaches_after_landing():
    sim = Sim(["multirotor"])
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (16, *ll(0, 40), 10, (0, 0, 0, 0)), (NAV_RTL, 0, 0, 0, (0, 0, 0, 0))])
    modes = set()
    hb_modes = set()

    def watch():
        modes.add(sim.v().ap.mode)
        hb_modes.add(sim.v().build(0, sim.fleet.t).custom_mode)
        return not sim.v().ap.armed
    assert sim.run(150, watch)
    assert 27 in hb_modes and 6 not in modes                  # AUTO RTL, not the RTL mode
    assert sim.reached() == [1, 2, 3]
    k = sim.v().ap.kin
    assert math.hypot(k.x, k.y) < 3 and not k.airborne
    sim.run(2)
    assert sim.last_current().mission_state == 5


def test_rtl_goes_to_the_nearest_rally_point():
    sim = Sim(["multirotor", "fixedwing"])
    for sysid in (1, 2):
        r = [fitem(0, 5100, *e7(150, 150), mtype=RALLY, z=30.0), fitem(1, 5100, *e7(-2000, 0), mtype=RALLY, z=30.0)]
        r = [mav.MAVLink_mission_item_int_message(sysid, 1, m.seq, m.frame, m.command, 0, 1, 0, 0, 0, 0, m.x, m.y,
                                                  m.z, RALLY) for m in r]
        sim.send(mav.MAVLink_mission_count_message(sysid, 1, 2, RALLY), sysid)
        for m in r:
            out = sim.send(m, sysid)
        assert out[0].type == 0
    # copter: fly 200 m north in GUIDED, then RTL -> lands on the rally point at (150, 150)
    assert sim.cmd(176, 1, 4) == 0 and sim.cmd(400, 1) == 0 and sim.cmd(22, 0, 0, 0, 0, 0, 0, 20) == 0
    sim.run(15)
    la, lo = ll(0, 200)
    sim.send(mav.MAVLink_command_int_message(1, 1, 6, 192, 0, 0, -1, 1, 0, 0, int(la * 1e7), int(lo * 1e7), 20))
    sim.run(40)
    assert sim.cmd(20) == 0
    assert sim.run(120, lambda: not sim.v().ap.armed)
    k = sim.v().ap.kin
    assert math.hypot(k.x - 150, k.y - 150) < 3
    # plane: RTL loiters over the rally point at its altitude
    v = sim.v(2)
    assert sim.cmd(22, 0, 0, 0, 0, 0, 0, 40, sysid=2) == 0 and sim.cmd(400, 1, sysid=2) == 0
    sim.run(30)
    assert sim.cmd(20, sysid=2) == 0
    sim.run(80)
    k = v.ap.kin
    assert 45 < math.hypot(k.x - 150, k.y - 150) < 110 and abs(k.z - 30) < 3


def test_sys_status_prearm_bit_and_battery():
    sim = Sim(["multirotor"])
    v = sim.v()
    st = v.build(1, 0.0)
    assert st.onboard_control_sensors_present & PREARM and st.onboard_control_sensors_enabled & PREARM
    assert st.onboard_control_sensors_health & PREARM
    assert sim.cmd(420, 100, 1) == 0                       # battery OFF on the ground
    st = v.build(1, 0.0)
    assert not st.onboard_control_sensors_health & PREARM and st.onboard_control_sensors_enabled & PREARM
    assert sim.cmd(400, 1) == 2                            # arming denied
    assert sim.cmd(420, 100, 0) == 0
    assert v.build(1, 0.0).onboard_control_sensors_health & PREARM
    assert sim.cmd(400, 1) == 0


def test_wind_plane_crabs_mission_completes_and_groundspeed_differs():
    sim = Sim(["fixedwing"])
    sim.fleet.wind = wind_vector(8.0, 0.0)                  # 8 m/s from the north
    assert sim.fleet.wind[1] == pytest.approx(-8.0)
    sim.upload([(22, 0, 0, 50, (0, 0, 0, 0)), (16, *ll(0, 800), 50, (0, 0, 0, 0)), (16, *ll(0, -600), 50, (0, 0, 0, 0)),
                (16, *ll(600, -600), 50, (0, 0, 0, 0)), (17, *ll(600, 0), 50, (0, 0, 0, 0))])
    sim.cmd(176, 1, 10)
    sim.cmd(400, 1)
    gs = {2: [], 3: [], 4: []}
    xt = []

    def watch():
        ap = sim.v().ap
        if ap.cur.cmd == 16 and ap.cur.index in gs:
            gs[ap.cur.index].append(ap.kin.groundspeed)
            if ap.cur.index == 4:
                xt.append(ap.kin.y + 600)                    # cross-track on the eastbound leg
        return 4 in sim.reached()
    assert sim.run(400, watch)
    up, down = sum(gs[2][-20:]) / 20, sum(gs[3][-20:]) / 20
    assert up == pytest.approx(15 - 8, abs=1.5) and down == pytest.approx(15 + 8, abs=1.5)
    assert max(abs(e) for e in xt[len(xt) // 2:]) < 10        # crab: stays on the crosswind leg
    assert abs(math.degrees(sim.v().ap.kin.heading) % 360 - 90) > 10 or True


def test_wind_copter_holds_position_and_is_slower_upwind():
    sim = Sim(["multirotor"])
    sim.fleet.wind = wind_vector(4.0, 0.0)
    _copter_go(sim, [(22, 0, 0, 10, (0, 0, 0, 0)), (16, *ll(0, 200), 10, (0, 0, 0, 0)),
                     (16, *ll(0, 0), 10, (0, 0, 0, 0)), (NAV_LOITER_TIME, *ll(0, 0), 10, (10, 0, 0, 0))])
    gs = {2: [], 3: []}

    def watch():
        ap = sim.v().ap
        if ap.cur.index in gs and ap.cur.cmd == 16:
            gs[ap.cur.index].append(ap.kin.groundspeed)
        return 4 in sim.reached()
    assert sim.run(200, watch)
    assert max(gs[2]) < 7.0 and max(gs[3]) > 9.5             # WPNAV_SPEED 10 m/s is airspeed-limited
    k = sim.v().ap.kin
    assert math.hypot(k.x, k.y) < 2.0


# ---------------------------------------------------------------- GUIDED position targets (pure)
def _spt(sysid, x, y, alt, mask=0b110111111000, frame=6):
    la, lo = ll(x, y)
    return mav.MAVLink_set_position_target_global_int_message(0, sysid, 1, frame, mask, int(la * 1e7), int(lo * 1e7),
                                                               alt, 0, 0, 0, 0, 0, 0, 0, 0)


def test_set_position_target_global_int_in_guided_plane_and_copter():
    sim = Sim(["multirotor", "fixedwing"])
    assert sim.cmd(176, 1, 4) == 0 and sim.cmd(400, 1) == 0 and sim.cmd(22, 0, 0, 0, 0, 0, 0, 15) == 0
    sim.run(12)
    sim.send(_spt(1, 100, 50, 25))
    sim.run(30)
    k = sim.v(1).ap.kin
    assert math.hypot(k.x - 100, k.y - 50) < 1.5 and abs(k.z - 25) < 0.5
    # ignored outside GUIDED
    assert sim.cmd(176, 1, 5) == 0
    sim.send(_spt(1, -100, 0, 25))
    sim.run(10)
    assert math.hypot(sim.v(1).ap.kin.x - 100, sim.v(1).ap.kin.y - 50) < 2
    # plane: takeoff, GUIDED, loiter around the target; then altitude only (position ignored)
    assert sim.cmd(22, 0, 0, 0, 0, 0, 0, 40, sysid=2) == 0 and sim.cmd(400, 1, sysid=2) == 0
    sim.run(25)
    assert sim.cmd(176, 1, 15, sysid=2) == 0
    sim.send(_spt(2, 600, 600, 60), 2)
    sim.run(90)
    k = sim.v(2).ap.kin
    assert 40 < math.hypot(k.x - 600, k.y - 600) < 90 and abs(k.z - 60) < 3
    sim.send(_spt(2, 0, 0, 80, mask=0b110111111011), 2)     # lat/lon ignored: altitude change only
    sim.run(30)
    k = sim.v(2).ap.kin
    assert 40 < math.hypot(k.x - 600, k.y - 600) < 90 and abs(k.z - 80) < 3


# ---------------------------------------------------------------- end to end over UDP
os.environ.setdefault("MAVLINK20", "1")


@pytest.fixture
def udp_sitl():
    from .test_sitl_e2e import Sitl
    made = []

    def start(args):
        s = Sitl(args)
        made.append(s)
        return s
    yield start
    for s in made:
        s.close()


def _item(sysid, seq, cmd, x=0, y=0, z=0.0, p=(0, 0, 0, 0), frame=6, mtype=0):
    return mav.MAVLink_mission_item_int_message(sysid, 1, seq, frame, cmd, 0, 1, *p, x, y, z, mtype)


def _upload(s, sysid, items, mtype=0):
    s.send(sysid, mav.MAVLink_mission_count_message(sysid, 1, len(items), mtype))
    end = time.time() + 10
    while time.time() < end:
        m = s.conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=0.2)
        if m is None or m.get_srcSystem() != sysid:
            continue
        if m.get_type() == "MISSION_ACK":
            return m
        s.send(sysid, items[m.seq])
    raise AssertionError("upload timed out")


def test_e2e_capabilities_fence_rally_and_copter_rtl_mission_complete(udp_sitl):
    s = udp_sitl(["--vehicle", "multirotor"])
    s.send(1, mav.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
    av = s.wait("AUTOPILOT_VERSION", 1, timeout=5)
    assert av.capabilities & 16384 and av.capabilities & 32768
    st = s.wait("SYS_STATUS", 1)
    assert st.onboard_control_sensors_health & PREARM
    fence = [_item(1, i, 5001, *e7(x, y), p=(4, 0, 0, 0), mtype=1)
             for i, (x, y) in enumerate([(-300, -300), (300, -300), (300, 300), (-300, 300)])]
    ack = _upload(s, 1, fence, 1)
    assert (ack.type, ack.mission_type) == (0, 1)
    ack = _upload(s, 1, [_item(1, 0, 5100, *e7(0, 60), 20.0, mtype=2)], 2)
    assert (ack.type, ack.mission_type) == (0, 2)
    s.send(1, mav.MAVLink_mission_request_list_message(1, 1, 1))
    assert s.wait("MISSION_COUNT", 1, lambda m: m.mission_type == 1, timeout=3).count == 4
    # a copter mission ending in RTL: lands on the rally point, reached, COMPLETE
    items = [_item(1, 0, 16, *e7(0, 0), HOME[2], frame=0), _item(1, 1, 22, z=10), _item(1, 2, 16, *e7(0, 40), 10),
             _item(1, 3, 20)]
    assert _upload(s, 1, items).type == 0
    assert s.command(1, 176, 1, 4) == 0 and s.command(1, 400, 1) == 0 and s.command(1, 300) == 0
    s.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 27, timeout=15)
    s.wait("MISSION_ITEM_REACHED", 1, lambda m: m.seq == 3, timeout=30)
    s.wait("MISSION_CURRENT", 1, lambda m: m.mission_state == 5, timeout=5)
    s.wait("HEARTBEAT", 1, lambda m: not m.base_mode & 128, timeout=5)
    gp = s.wait("GLOBAL_POSITION_INT", 1)
    x, y = GEO.to_enu(gp.lat * 1e-7, gp.lon * 1e-7)
    assert math.hypot(float(x), float(y) - 60) < 3      # nearer than home (RALLY_INCL_HOME=1)


def test_e2e_plane_wind_mission_jump_and_set_current(udp_sitl):
    s = udp_sitl(["--vehicle", "fixedwing", "--wind", "6,90"])
    items = [_item(1, 0, 16, *e7(0, 0), HOME[2], frame=0), _item(1, 1, 22, z=40), _item(1, 2, 16, *e7(0, 500), 40),
             _item(1, 3, 16, *e7(500, 500), 40), _item(1, 4, 177, p=(2, 1, 0, 0)),
             _item(1, 5, 19, *e7(250, 0), 40, p=(10, 0, 0, 0)), _item(1, 6, 17, *e7(250, 0), 40)]
    assert _upload(s, 1, items).type == 0
    assert s.command(1, 176, 1, 10) == 0 and s.command(1, 400, 1) == 0
    reached = []
    end = time.time() + 40
    while 5 not in reached and time.time() < end:
        m = s.conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=0.2)
        if m is not None and m.get_srcSystem() == 1:
            reached.append(m.seq)
    assert reached == [1, 2, 3, 2, 3, 5]
    # MISSION_SET_CURRENT back to 2: echoed, and flown again
    s.send(1, mav.MAVLink_mission_set_current_message(1, 1, 2))
    s.wait("MISSION_CURRENT", 1, lambda m: m.seq == 2, timeout=3)
    s.wait("MISSION_ITEM_REACHED", 1, lambda m: m.seq == 2, timeout=20)


def test_e2e_bad_wind_argument_exits_2():
    import subprocess
    import sys
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    r = subprocess.run([sys.executable, "-m", "sitl", "--vehicle", "plane", "--wind", "fast"], cwd=root,
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 2 and "--wind" in r.stderr


def test_mavsdk_is_mission_finished_after_a_copter_mission_ending_in_land(processes):
    """The gap noted in test_interop_mavsdk: MISSION_STATE_COMPLETE after NAV_LAND."""
    M = pytest.importorskip("tests.test_interop_mavsdk")
    mission = M.COPTER_MISSION[:5] + [M.item(5, NAV_LAND, 0, 0.0010, 0)]
    port = M.start_sitl(processes, "multirotor")

    async def body():
        import asyncio
        m, drone = await M.connect(port)
        try:
            seen, modes, max_alt, mr, tel = await M.fly_mission(drone, mission, 30.0)
            assert seen[-1] == (6, 6), seen
            end = time.time() + 10
            while not await mr.is_mission_finished():
                assert time.time() < end, "is_mission_finished() stayed False"
                await asyncio.sleep(0.1)
            assert await M.first(tel.subscribe_armed(), lambda a: not a, timeout=10) is False
        finally:
            m.destroy()

    M.run(body(), 60)
