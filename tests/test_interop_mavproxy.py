"""Interop: MAVProxy (PyPI `MAVProxy`, driven with pexpect as ArduPilot's autotest does) against `python -m sitl`.

`wp load FILE` uploads a `QGC WPL 110` file; `wp list` downloads it back and prints
one line per item ("CMD FRAME LAT LON ALT p1=.. p2=.. p3=.. p4=.. cur=.. auto=..").

MAVProxy converts the file's float degrees to degE7 with `int(x * 1e7)` (truncation,
mavproxy_wp / mission_item_protocol.wp_to_mission_item_int), so e.g. 1.4802345 is
sent as 14802344: lat/lon are compared with that conversion, which the vehicle must
hand back exactly.
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

from .support import need  # noqa: E402
pexpect = need("pexpect")
need("MAVProxy")

from .support import free_udp_port, need_program  # noqa: E402
from .test_interop_pymavlink import HOME, ITEMS, SPEEDUP, write_wpl  # noqa: E402

MAVPROXY = need_program("mavproxy.py")

LINE = re.compile(r"^(\d+) (\d+) (-?[\d.]+) (-?[\d.]+) (-?[\d.]+) p1=(-?[\d.]+) p2=(-?[\d.]+) p3=(-?[\d.]+) "
                  r"p4=(-?[\d.]+) cur=(\d) auto=(\d)\s*$", re.M)
MODULES = "wp,param,mode,cmdlong,misc,link,log,arm"   # no console/map: nothing that needs a display


def spawn_mavproxy(port: int, workdir: Path):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    return pexpect.spawn(sys.executable, [MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--source-system", "255",
                                          "--target-system", "1", "--nowait", f"--state-basedir={workdir}",
                                          f"--default-modules={MODULES}"],
                         cwd=str(workdir), env=env, encoding="utf-8", timeout=20)


def stop(mp) -> None:
    if mp.isalive():
        mp.terminate(force=True)
    mp.close()


@pytest.mark.parametrize("vehicle", ["fixedwing", "multirotor"])
def test_mavproxy_wp_load_and_list(processes, tmp_path, vehicle):
    mission = tmp_path / "mission.txt"
    write_wpl(mission)
    port = free_udp_port()
    mp = spawn_mavproxy(port, tmp_path)
    try:
        proc = processes.start("-m", "sitl", "--vehicle", vehicle, "--home", ",".join(map(str, HOME)),
                               "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0", "--speedup", str(SPEEDUP))
        assert "sysid=1" in proc.stdout.readline()
        # with --target-system set MAVProxy prints no "online system N"; it prints this on the first heartbeat
        mp.expect(r"Detected vehicle 1:1 on link 0")
        mp.expect(r"Received (\d+) parameters")        # parameter download completed
        assert int(mp.match.group(1)) > 0

        mp.sendline(f"wp load {mission}")
        mp.expect(r"Loaded (\d+) waypoints from")
        assert int(mp.match.group(1)) == len(ITEMS)
        mp.expect(r"Sent all (\d+) waypoints")
        assert int(mp.match.group(1)) == len(ITEMS)
        mp.expect(r"Got MISSION_ACK: TYPE_MISSION: (\w+)")
        assert mp.match.group(1) == "ACCEPTED"

        mp.sendline("wp list")
        mp.expect(r"Requesting (\d+) waypoints")
        assert int(mp.match.group(1)) == len(ITEMS)
        mp.expect(r"Saved (\d+) waypoints to")
        assert int(mp.match.group(1)) == len(ITEMS)
        rows = LINE.findall(mp.before.replace("\r", ""))
        assert len(rows) == len(ITEMS), mp.before

        # seq 0 is the vehicle's home (vehicle 0 parks at the fleet origin)
        cmd, frame, lat, lon, alt = rows[0][:5]
        assert (int(cmd), int(frame)) == (16, 0)
        assert float(lat) == pytest.approx(HOME[0], abs=2e-7)
        assert float(lon) == pytest.approx(HOME[1], abs=2e-7)
        assert float(alt) == pytest.approx(HOME[2], abs=0.5)
        for want, row in zip(ITEMS[1:], rows[1:]):
            _, _, wframe, wcmd, p1, p2, p3, p4, wlat, wlon, walt, wac = want
            cmd, frame, lat, lon, alt, g1, g2, g3, g4, cur, ac = row
            assert (int(cmd), int(frame), int(ac)) == (wcmd, wframe, wac), row
            assert [float(g) for g in (g1, g2, g3, g4)] == pytest.approx([p1, p2, p3, p4], abs=0.05), row
            assert round(float(lat) * 1e7) == int(wlat * 1e7), row      # what MAVProxy put on the wire
            assert round(float(lon) * 1e7) == int(wlon * 1e7), row
            assert float(alt) == pytest.approx(walt, abs=1e-4), row
        assert (tmp_path / "way.txt").exists()
    finally:
        stop(mp)


def test_mavproxy_flies_the_file_on_a_plane(processes, tmp_path):
    """`wp load`, `arm throttle`, `mode AUTO`: MAVProxy's mode names and arm command are accepted and the
    plane flies the file through to its final NAV_LOITER_UNLIM (STATUSTEXTs shown by MAVProxy as "AP: ...")."""
    mission = tmp_path / "mission.txt"
    write_wpl(mission)
    port = free_udp_port()
    mp = spawn_mavproxy(port, tmp_path)
    try:
        proc = processes.start("-m", "sitl", "--vehicle", "fixedwing", "--home", ",".join(map(str, HOME)),
                               "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0", "--speedup", str(SPEEDUP))
        assert "sysid=1" in proc.stdout.readline()
        mp.expect(r"Detected vehicle 1:1 on link 0")
        mp.expect(r"Received \d+ parameters")
        mp.sendline(f"wp load {mission}")
        mp.expect(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
        mp.sendline("arm throttle")
        mp.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED")
        mp.expect(r"ARMED")
        mp.sendline("mode AUTO")
        mp.expect(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED")
        mp.expect(r"AP: Mission: 1 Takeoff")
        mp.expect(r"AUTO> ")                                   # MAVProxy's prompt follows the heartbeat mode
        mp.expect(r"AP: Takeoff complete", timeout=30)
        for seq in (2, 3, 4):
            mp.expect(rf"AP: Reached waypoint #{seq}", timeout=30)
        mp.expect(r"AP: Mission: 5 LoitUnlim", timeout=30)
    finally:
        stop(mp)
