"""Interop: pymavlink's own tools (mavutil + mavwp.MAVWPLoader) against `python -m sitl`.

A `QGC WPL 110` file is read with MAVWPLoader, uploaded with the standard
MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT exchange, downloaded back
(MISSION_REQUEST_LIST / MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT /
MISSION_ACK) and compared field by field. Seq 0 is home (ArduPilot semantics):
the vehicle answers it with its own home, so it is compared with HOME_POSITION.
"""
from __future__ import annotations

import os
import re
import struct
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil, mavwp  # noqa: E402

from .support import free_udp_port, listening_gcs  # noqa: E402

SPEEDUP = 10
HOME = (43.5645, 1.4790, 150.0)

# INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE (written with 7 decimals: degE7 exact)
ITEMS = [
    (0, 1, 0, 16, 0, 0, 0, 0, 43.5645000, 1.4790000, 150.0, 1),    # home (AMSL)
    (1, 0, 3, 22, 15, 0, 0, 0, 43.5651234, 1.4791234, 60.0, 1),    # NAV_TAKEOFF, pitch 15
    (2, 0, 3, 16, 0, 0, 0, 0, 43.5682345, 1.4802345, 80.0, 1),     # NAV_WAYPOINT
    (3, 0, 3, 16, 2, 30, 0, 0, 43.5693456, 1.4853456, 90.5, 1),    # NAV_WAYPOINT hold 2 s, accept radius 30
    (4, 0, 3, 16, 0, 0, 0, 0, 43.5661111, 1.4877777, 100.0, 1),    # NAV_WAYPOINT
    (5, 0, 3, 17, 0, 0, -80, 0, 43.5650001, 1.4820001, 100.0, 1),  # NAV_LOITER_UNLIM radius 80 CCW
]


def write_wpl(path) -> None:
    with open(path, "w") as f:
        f.write("QGC WPL 110\n")
        for it in ITEMS:
            idx, cur, frame, cmd, p1, p2, p3, p4, lat, lon, alt, ac = it
            f.write("\t".join([str(idx), str(cur), str(frame), str(cmd),
                               *(f"{p:.8f}" for p in (p1, p2, p3, p4)),
                               f"{lat:.7f}", f"{lon:.7f}", f"{alt:.6f}", str(ac)]) + "\n")


def start_sitl(processes, vehicle: str, gcs_port: int):
    proc = processes.start("-m", "sitl", "--vehicle", vehicle, "--home", ",".join(map(str, HOME)),
                           "--gcs", f"udp:127.0.0.1:{gcs_port}", "--api-port-base", "0",
                           "--speedup", str(SPEEDUP))
    line = proc.stdout.readline()
    assert re.search(r"sysid=1 type=" + vehicle, line), line
    return proc


def recv(conn, types, timeout, cond=lambda m: True):
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(type=types, blocking=True, timeout=0.1)
        if m is not None and m.get_srcSystem() == 1 and cond(m):
            return m
    raise AssertionError(f"no {types} within {timeout}s")


def to_int_item(w, tsys, tcomp):
    """MAVWPLoader gives float MISSION_ITEMs; send them as MISSION_ITEM_INT (degE7)."""
    return mavutil.mavlink.MAVLink_mission_item_int_message(
        tsys, tcomp, w.seq, w.frame, w.command, w.current, w.autocontinue,
        w.param1, w.param2, w.param3, w.param4, int(round(w.x * 1e7)), int(round(w.y * 1e7)), w.z,
        mavutil.mavlink.MAV_MISSION_TYPE_MISSION)


def upload(conn, loader, timeout=10.0):
    """Standard upload; answers MISSION_REQUEST_INT (and deprecated MISSION_REQUEST) with MISSION_ITEM_INT."""
    conn.mav.mission_count_send(1, 1, loader.count(), mavutil.mavlink.MAV_MISSION_TYPE_MISSION)
    requested = []
    end = time.time() + timeout
    while time.time() < end:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True,
                            timeout=0.1)
        if m is None or m.get_srcSystem() != 1:
            continue
        if m.get_type() == "MISSION_ACK":
            return m, requested
        requested.append((m.get_type(), m.seq))
        conn.mav.send(to_int_item(loader.wp(m.seq), 1, 1))
    raise AssertionError(f"upload: no MISSION_ACK; requests so far {requested}")


def download(conn, timeout=10.0):
    conn.mav.mission_request_list_send(1, 1, mavutil.mavlink.MAV_MISSION_TYPE_MISSION)
    count = recv(conn, "MISSION_COUNT", 3.0).count
    items = []
    end = time.time() + timeout
    while len(items) < count and time.time() < end:
        seq = len(items)
        conn.mav.mission_request_int_send(1, 1, seq, mavutil.mavlink.MAV_MISSION_TYPE_MISSION)
        m = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == 1 and m.seq == seq:
            items.append(m)
    conn.mav.mission_ack_send(1, 1, mavutil.mavlink.MAV_MISSION_ACCEPTED, mavutil.mavlink.MAV_MISSION_TYPE_MISSION)
    assert len(items) == count, f"downloaded {len(items)}/{count}"
    return items


@pytest.mark.parametrize("vehicle", ["fixedwing", "multirotor"])
def test_mavwp_file_roundtrip(processes, tmp_path, vehicle):
    path = tmp_path / "mission.txt"
    write_wpl(path)
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    assert loader.load(str(path)) == len(ITEMS)

    port = free_udp_port()
    conn = listening_gcs(port, source_system=255, source_component=190)
    try:
        start_sitl(processes, vehicle, port)
        hb = conn.wait_heartbeat(timeout=5)
        assert hb is not None and hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        assert hb.type == (mavutil.mavlink.MAV_TYPE_FIXED_WING if vehicle == "fixedwing"
                           else mavutil.mavlink.MAV_TYPE_QUADROTOR)
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        home = recv(conn, "HOME_POSITION", 5.0)

        ack, requested = upload(conn, loader)
        assert ack.type == mavutil.mavlink.MAV_MISSION_ACCEPTED, requested
        assert [s for _, s in requested] == list(range(len(ITEMS)))

        got = download(conn)
        assert len(got) == len(ITEMS)
        # seq 0: the vehicle's home, as ArduPilot reports it
        h = got[0]
        assert (h.command, h.frame) == (16, 0)
        assert (h.x, h.y) == (home.latitude, home.longitude)
        assert h.z == pytest.approx(home.altitude / 1000.0, abs=0.01)
        for want, m in zip(ITEMS[1:], got[1:]):
            idx, cur, frame, cmd, p1, p2, p3, p4, lat, lon, alt, ac = want
            assert m.seq == idx
            assert (m.command, m.frame, m.autocontinue) == (cmd, frame, ac), m
            assert [m.param1, m.param2, m.param3, m.param4] == pytest.approx([p1, p2, p3, p4]), m
            assert (m.x, m.y) == (int(round(lat * 1e7)), int(round(lon * 1e7))), m
            assert m.z == pytest.approx(alt, abs=1e-4), m
            assert m.mission_type == 0
    finally:
        conn.close()


def test_mavwp_upload_as_deprecated_mission_item(processes, tmp_path):
    """Older tools send MAVWPLoader's own float MISSION_ITEMs (deprecated, x/y are float32 degrees).

    float32 carries ~7 significant digits, so lat/lon come back as the float32 value rounded to degE7
    (up to ~2e-6 deg off the file): a limit of MISSION_ITEM, not of the vehicle."""
    path = tmp_path / "mission.txt"
    write_wpl(path)
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    loader.load(str(path))
    port = free_udp_port()
    conn = listening_gcs(port, source_system=255, source_component=190)
    try:
        start_sitl(processes, "fixedwing", port)
        assert conn.wait_heartbeat(timeout=5) is not None
        conn.mav.mission_count_send(1, 1, loader.count(), 0)
        end = time.time() + 10
        ack = None
        while time.time() < end and ack is None:
            m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True,
                                timeout=0.1)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                ack = m
            else:
                conn.mav.send(loader.wp(m.seq))
        assert ack is not None and ack.type == 0
        got = download(conn)
        for want, m in zip(ITEMS[1:], got[1:]):
            f32 = [float(struct.unpack("<f", struct.pack("<f", v))[0]) for v in (want[8], want[9])]
            assert (m.x, m.y) == (int(round(f32[0] * 1e7)), int(round(f32[1] * 1e7))), m
            assert abs(m.x - want[8] * 1e7) < 40 and abs(m.y - want[9] * 1e7) < 40
            assert (m.command, m.frame) == (want[3], want[2])
            assert m.z == pytest.approx(want[10], abs=1e-4)
    finally:
        conn.close()
