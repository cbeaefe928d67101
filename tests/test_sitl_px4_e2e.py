"""End to end over real UDP: `python -m sitl --autopilot px4` (plus a per-vehicle
`fixedwing:ardupilot`), driven with pymavlink the way a GCS talks to PX4."""
from __future__ import annotations

import math
import os
import re
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from sitl.autopilot import px4 as X  # noqa: E402

from .support import Processes, free_udp_port, listening_gcs  # noqa: E402

HOME = (43.5645, 1.4790, 150.0)
SPEEDUP = 20


def e7(dlat, dlon):
    return int(round((HOME[0] + dlat) * 1e7)), int(round((HOME[1] + dlon) * 1e7))


class Gcs:
    def __init__(self, procs: Processes, args: list[str]):
        self.port = free_udp_port()
        self.conn = listening_gcs(self.port, source_system=255, source_component=190, dialect="ardupilotmega")
        self.proc = procs.start("-m", "sitl", "--home", ",".join(map(str, HOME)), "--gcs",
                                f"udp:127.0.0.1:{self.port}", "--api-port-base", "0", "--speedup", str(SPEEDUP), *args)
        self.addr, self.lines = {}, []
        for _ in range(args.count("--vehicle")):
            line = self.proc.stdout.readline()
            self.lines.append(line)
            m = re.search(r"sysid=(\d+) .*gcs=([\d.]+):(\d+)->", line)
            assert m, line
            self.addr[int(m.group(1))] = (m.group(2), int(m.group(3)))

    def send(self, sysid, msg):
        buf = msg.pack(self.conn.mav)
        self.conn.mav.seq = (self.conn.mav.seq + 1) % 256
        self.conn.port.sendto(buf, self.addr[sysid])

    def wait(self, typ, sysid, cond=lambda m: True, timeout=10.0):
        typs = typ if isinstance(typ, (list, tuple)) else [typ]
        end = time.time() + timeout
        while time.time() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() in typs and m.get_srcSystem() == sysid and cond(m):
                return m
        raise AssertionError(f"no {typ} from {sysid} matching within {timeout}s")

    def collect(self, sysid, seconds, stop=lambda m: False):
        out, end = [], time.time() + seconds
        while time.time() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None or m.get_srcSystem() != sysid:
                continue
            out.append(m)
            if stop(m):
                break
        return out

    def command(self, sysid, command, *p):
        p = list(p) + [0.0] * (7 - len(p))
        for conf in range(3):
            self.send(sysid, mav.MAVLink_command_long_message(sysid, 1, command, conf, *p))
            try:
                return self.wait("COMMAND_ACK", sysid, lambda m: m.command == command, 2.0).result
            except AssertionError:
                continue
        raise AssertionError(f"no COMMAND_ACK for {command}")

    def mode(self, sysid):
        return X.decode(self.wait("HEARTBEAT", sysid).custom_mode)

    def wait_mode(self, sysid, mode, timeout=10.0):
        return self.wait("HEARTBEAT", sysid, lambda m: X.decode(m.custom_mode) == mode, timeout)


@pytest.fixture(scope="module")
def gcs():
    procs = Processes()
    try:
        yield Gcs(procs, ["--autopilot", "px4", "--vehicle", "multirotor", "--vehicle", "multirotor",
                          "--vehicle", "fixedwing:ardupilot"])
    finally:
        procs.stop_all()


def wp(sysid, seq, dlat, dlon, alt, cmd=16):
    lat, lon = e7(dlat, dlon)
    return mav.MAVLink_mission_item_int_message(sysid, 1, seq, 6, cmd, 0, 1, 0, 0, 0, 0, lat, lon, alt, 0)


def test_startup_lines_and_heartbeats(gcs):
    assert "autopilot=px4" in gcs.lines[0] and "autopilot=" not in gcs.lines[2]
    hb = gcs.wait("HEARTBEAT", 1)
    assert (hb.type, hb.autopilot, hb.system_status) == (2, 12, 3)
    assert hb.base_mode & 1 and not hb.base_mode & 128
    assert X.decode(hb.custom_mode) == X.M_POSCTL
    assert hb.base_mode & 64 and hb.base_mode & 16 and not hb.base_mode & 4
    hb3 = gcs.wait("HEARTBEAT", 3)
    assert (hb3.type, hb3.autopilot, hb3.custom_mode) == (1, 3, 0)     # per-vehicle ArduPilot stays ArduPlane
    gcs.send(1, mav.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
    av = gcs.wait("AUTOPILOT_VERSION", 1)
    assert (av.flight_sw_version >> 24, (av.flight_sw_version >> 16) & 0xFF) == (1, 15)


def test_do_set_mode_main_sub(gcs):
    assert gcs.command(1, 176, 1, 4, 3) == 0
    hb = gcs.wait_mode(1, X.M_LOITER)
    assert hb.base_mode & (4 | 8 | 16) == 4 | 8 | 16
    assert gcs.command(1, 176, 1, 4, 4) == 1                     # no mission yet
    assert gcs.command(1, 176, 1, 3, 0) == 0
    gcs.wait_mode(1, X.M_POSCTL)


def upload(gcs, sysid, items):
    gcs.send(sysid, mav.MAVLink_mission_count_message(sysid, 1, len(items), 0))
    asked = []
    while True:
        m = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], sysid, timeout=5)
        if m.get_type() == "MISSION_ACK":
            return m.type, asked
        assert m.get_type() == "MISSION_REQUEST_INT"
        asked.append(m.seq)
        gcs.send(sysid, items[m.seq])


def download(gcs, sysid):
    gcs.send(sysid, mav.MAVLink_mission_request_list_message(sysid, 1, 0))
    n = gcs.wait("MISSION_COUNT", sysid).count
    got = []
    for i in range(n):
        gcs.send(sysid, mav.MAVLink_mission_request_int_message(sysid, 1, i, 0))
        got.append(gcs.wait("MISSION_ITEM_INT", sysid, lambda m, i=i: m.seq == i))
    gcs.send(sysid, mav.MAVLink_mission_ack_message(sysid, 1, 0, 0))
    return got


MISSION = [(0.0005, 0, 20), (0.0005, 0.0007, 25), (0, 0.0007, 25), (0, 0.0010, 20)]


def test_mission_upload_download_seq0_is_first_waypoint(gcs):
    items = [wp(1, i, *w) for i, w in enumerate(MISSION)]
    res, asked = upload(gcs, 1, items)
    assert res == 0 and sorted(set(asked)) == [0, 1, 2, 3]
    got = download(gcs, 1)
    assert len(got) == 4                                           # no home item
    for g, w in zip(got, items):
        assert (g.seq, g.command, g.frame, g.x, g.y) == (w.seq, w.command, w.frame, w.x, w.y)
        assert g.z == pytest.approx(w.z)
    assert (got[0].x, got[0].y) != e7(0, 0)
    mc = gcs.wait("MISSION_CURRENT", 1, lambda m: m.total == 4)
    assert mc.seq == 0


def test_multirotor_flies_mission_in_auto_mission(gcs):
    assert gcs.command(1, 400, 1) == 0
    assert gcs.command(1, 176, 1, 4, 4) == 0
    gcs.wait_mode(1, X.M_MISSION)
    msgs = gcs.collect(1, 60, stop=lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("Mission finished"))
    reached = [m.seq for m in msgs if m.get_type() == "MISSION_ITEM_REACHED"]
    assert sorted(set(reached)) == [0, 1, 2, 3], reached
    firsts = []
    for s in reached:
        if s not in firsts:
            firsts.append(s)
    assert firsts == [0, 1, 2, 3]                                  # in order
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert "Mission finished, loitering" in texts
    assert X.decode([m for m in msgs if m.get_type() == "HEARTBEAT"][-1].custom_mode) == X.M_MISSION
    pos = gcs.wait("GLOBAL_POSITION_INT", 1)
    assert pos.relative_alt / 1000 == pytest.approx(20, abs=2)


def test_do_reposition_changes_altitude(gcs):
    assert gcs.command(2, 400, 1) == 0
    assert gcs.command(2, 22, 0, 0, 0, math.nan, math.nan, math.nan, HOME[2] + 10) == 0
    gcs.wait_mode(2, X.M_TAKEOFF)
    gcs.wait("GLOBAL_POSITION_INT", 2, lambda m: m.relative_alt > 9000, timeout=15)
    gcs.wait_mode(2, X.M_LOITER, timeout=10)
    lat, lon = e7(0, 0.0001)
    gcs.send(2, mav.MAVLink_command_int_message(2, 1, 6, 192, 0, 0, -1, 1, 0, math.nan, lat, lon, 35))
    assert gcs.wait("COMMAND_ACK", 2, lambda m: m.command == 192).result == 0
    pos = gcs.wait("GLOBAL_POSITION_INT", 2, lambda m: abs(m.relative_alt - 35000) < 1000, timeout=20)
    assert abs(pos.lon - lon) < 50
    assert X.decode(gcs.wait("HEARTBEAT", 2).custom_mode) == X.M_LOITER
    # without the change-mode flag PX4 answers UNSUPPORTED
    gcs.send(2, mav.MAVLink_command_int_message(2, 1, 6, 192, 0, 0, -1, 0, 0, math.nan, lat, lon, 20))
    assert gcs.wait("COMMAND_ACK", 2, lambda m: m.command == 192).result == 3


def test_battery_failure_px4_reaction(gcs):
    gcs.wait("GLOBAL_POSITION_INT", 2, lambda m: m.relative_alt > 20000, timeout=10)
    assert gcs.command(2, 420, 100, 1) == 0                        # MAV_CMD_INJECT_FAILURE battery off
    msgs = gcs.collect(2, 40, stop=lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & 128)
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert "Battery failure detected" in texts
    modes = {X.decode(m.custom_mode) for m in msgs if m.get_type() == "HEARTBEAT"}
    assert X.M_LAND in modes
    assert any(m.get_type() == "HEARTBEAT" and m.system_status == 5 for m in msgs)      # CRITICAL while landing
    assert "Landing detected" in texts and "Disarmed by landing" in texts
    assert any(m.get_type() == "BATTERY_STATUS" and m.charge_state == 5 for m in msgs)
