"""End to end: `python -m sitl` as a subprocess, pymavlink over real UDP sockets."""
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from sitl.geo import Geo  # noqa: E402

from .support import listening_gcs  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HOME = (43.5645, 1.4790, 150.0)
GEO = Geo(*HOME)
SPEEDUP = 25


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def ll(x, y):
    la, lo = GEO.to_latlon(x, y)
    return int(float(la) * 1e7), int(float(lo) * 1e7)


class Sitl:
    def __init__(self, args):
        self.port = free_udp_port()
        self.conn = listening_gcs(self.port, source_system=255, source_component=190, dialect="ardupilotmega")
        cmd = [sys.executable, "-m", "sitl", "--home", ",".join(map(str, HOME)), "--gcs",
               f"udp:127.0.0.1:{self.port}", "--api-port-base", "0", "--speedup", str(SPEEDUP)] + args
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addr = {}
        for _ in range(args.count("--vehicle")):
            line = self.proc.stdout.readline()
            m = re.search(r"sysid=(\d+) .*gcs=([\d.]+):(\d+)->", line)
            assert m, line
            self.addr[int(m.group(1))] = (m.group(2), int(m.group(3)))

    def send(self, sysid, msg):
        buf = msg.pack(self.conn.mav)
        self.conn.mav.seq = (self.conn.mav.seq + 1) % 256
        self.conn.port.sendto(buf, self.addr[sysid])

    history: list = []

    def wait(self, typ, sysid, cond=lambda m: True, timeout=10.0):
        end = time.time() + timeout
        while time.time() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            self.history.append(m)
            if m.get_type() == typ and m.get_srcSystem() == sysid and cond(m):
                return m
        raise AssertionError(f"no {typ} from {sysid} matching within {timeout}s")

    def command(self, sysid, command, *p, timeout=3.0):
        """Send a COMMAND_LONG and return the ACK's result, resending with an
        incremented confirmation as a GCS does when the ACK does not come."""
        p = list(p) + [0.0] * (7 - len(p))
        for confirmation in range(3):
            self.send(sysid, mav.MAVLink_command_long_message(sysid, 1, command, confirmation, *p))
            try:
                return self.wait("COMMAND_ACK", sysid, lambda m: m.command == command, timeout).result
            except AssertionError:
                continue
        raise AssertionError(f"no COMMAND_ACK for {command} from {sysid} after 3 tries")

    def upload(self, sysid, items):
        self.send(sysid, mav.MAVLink_mission_count_message(sysid, 1, len(items), 0))
        end = time.time() + 10
        while time.time() < end:
            m = self.conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                                     blocking=True, timeout=0.2)
            if m is None or m.get_srcSystem() != sysid:
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            self.send(sysid, items[m.seq])
        raise AssertionError("upload timed out")

    def close(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.conn.close()


@pytest.fixture(scope="module")
def sitl():
    s = Sitl(["--vehicle", "fixedwing", "--vehicle", "multirotor"])
    try:
        yield s
    finally:
        s.close()


def item(sysid, seq, cmd, x=0, y=0, z=0.0, p=(0, 0, 0, 0), frame=6):
    return mav.MAVLink_mission_item_int_message(sysid, 1, seq, frame, cmd, 0, 1, *p, x, y, z, 0)


def test_heartbeats(sitl):
    hb = sitl.wait("HEARTBEAT", 1)
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.system_status) == (1, 3, 0, 3)
    assert hb.base_mode & 1 and not hb.base_mode & 128
    hb = sitl.wait("HEARTBEAT", 2)
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.system_status) == (2, 3, 0, 3)
    assert sitl.wait("GLOBAL_POSITION_INT", 1).relative_alt == 0
    home = sitl.wait("HOME_POSITION", 1, timeout=5)
    assert abs(home.latitude - HOME[0] * 1e7) < 100


def test_learned_peer_gets_answers(sitl):
    c = mavutil.mavlink_connection("udpout:%s:%d" % sitl.addr[1], source_system=254, dialect="ardupilotmega")
    try:
        c.mav.heartbeat_send(6, 8, 0, 0, 0)
        m = c.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert m is not None and m.get_srcSystem() == 1
    finally:
        c.close()


def test_plane_mission_altitude_change_and_battery_failure_landing(sitl):
    s = 1
    items = [item(s, 0, 16, *ll(0, 0), HOME[2], frame=0), item(s, 1, 22, z=50),
             item(s, 2, 16, *ll(0, 450), 50), item(s, 3, 16, *ll(400, 700), 50), item(s, 4, 16, *ll(700, 300), 50),
             item(s, 5, 17, *ll(350, 350), 50, p=(0, 0, 80, 0)),
             item(s, 6, 189), item(s, 7, 16, *ll(0, -400), 30), item(s, 8, 21, *ll(0, 0), 0)]
    assert sitl.upload(s, items) == 0
    assert sitl.command(s, 176, 1, 10) == 0
    assert sitl.command(s, 400, 1) == 0
    reached, currents = [], set()
    end = time.time() + 20
    while 5 not in reached and time.time() < end:
        m = sitl.conn.recv_match(type=["MISSION_ITEM_REACHED", "MISSION_CURRENT"], blocking=True, timeout=0.2)
        if m is None or m.get_srcSystem() != s:
            continue
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        else:
            currents.add(m.seq)
    assert reached == [1, 2, 3, 4, 5]
    assert {1, 2, 3, 4, 5} <= currents
    gp = sitl.wait("GLOBAL_POSITION_INT", s)
    assert abs(gp.relative_alt / 1000 - 50) < 5
    assert sitl.command(s, 186, 80, 3) == 0
    sitl.wait("GLOBAL_POSITION_INT", s, lambda m: abs(m.relative_alt / 1000 - 80) < 2, timeout=5)
    # battery failure -> land via DO_LAND_START
    mark = len(sitl.history)
    assert sitl.command(s, 420, 100, 1, 0) == 0
    sitl.wait("BATTERY_STATUS", s, lambda m: m.charge_state == 5 and m.battery_remaining == 0, timeout=3)
    sitl.wait("HEARTBEAT", s, lambda m: m.system_status == 5, timeout=3)
    assert any(m.get_type() == "STATUSTEXT" and m.get_srcSystem() == s and "Battery" in m.text
               and m.severity <= 2 for m in sitl.history[mark:])
    sitl.wait("MISSION_ITEM_REACHED", s, lambda m: m.seq == 8, timeout=25)
    sitl.wait("EXTENDED_SYS_STATE", s, lambda m: m.landed_state == 1, timeout=3)
    hb = sitl.wait("HEARTBEAT", s, lambda m: not m.base_mode & 128, timeout=3)
    assert hb.system_status == 5


def test_copter_guided_takeoff_hover_and_land(sitl):
    s = 2
    assert sitl.command(s, 176, 1, 4) == 0
    assert sitl.command(s, 400, 1) == 0
    assert sitl.command(s, 22, 0, 0, 0, 0, 0, 0, 15) == 0
    sitl.wait("GLOBAL_POSITION_INT", s, lambda m: abs(m.relative_alt / 1000 - 15) < 0.5, timeout=5)
    time.sleep(0.3)
    gp = sitl.wait("GLOBAL_POSITION_INT", s)
    assert abs(gp.relative_alt / 1000 - 15) < 0.5 and abs(gp.vx) + abs(gp.vy) < 20
    assert sitl.command(s, 186, 30, 3) == 3           # ArduCopter: UNSUPPORTED
    assert sitl.command(s, 176, 1, 9) == 0            # LAND
    sitl.wait("EXTENDED_SYS_STATE", s, lambda m: m.landed_state == 4, timeout=3)
    sitl.wait("HEARTBEAT", s, lambda m: not m.base_mode & 128 and m.custom_mode == 9, timeout=15)
    assert sitl.wait("EXTENDED_SYS_STATE", s).landed_state == 1


def test_mission_download_and_params(sitl):
    sitl.send(1, mav.MAVLink_mission_request_list_message(1, 1, 0))
    cnt = sitl.wait("MISSION_COUNT", 1, timeout=3)
    assert cnt.count == 9 and (cnt.target_system, cnt.target_component) == (255, 190)
    sitl.send(1, mav.MAVLink_mission_request_int_message(1, 1, 8, 0))
    it = sitl.wait("MISSION_ITEM_INT", 1, timeout=3)
    assert it.seq == 8 and it.command == 21
    sitl.send(2, mav.MAVLink_param_request_read_message(2, 1, b"SYSID_THISMAV", -1))
    pv = sitl.wait("PARAM_VALUE", 2, lambda m: m.param_id == "SYSID_THISMAV", timeout=3)
    assert pv.param_value == 2


def test_sigterm_exits_zero_and_bad_args_exit_2():
    port = free_udp_port()
    p = subprocess.Popen([sys.executable, "-m", "sitl", "--fixedwing", "2", "--gcs", f"udp:127.0.0.1:{port}",
                          "--api-port-base", "0", "--speedup", "20"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert "sysid=1 type=fixedwing" in p.stdout.readline()
        assert "sysid=2 type=fixedwing" in p.stdout.readline()
        p.send_signal(signal.SIGTERM)
        assert p.wait(5) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    r = subprocess.run([sys.executable, "-m", "sitl", "--vehicle", "blimp"], cwd=ROOT, capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2 and r.stderr.startswith("sitl: error:") and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "sitl", "--fixedwing", "1", "--gcs", "tcp:x"], cwd=ROOT,
                       capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "Traceback" not in r.stderr
