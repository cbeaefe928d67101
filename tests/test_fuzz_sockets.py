"""Socket-level fuzzing of both running programs.

A separate `python -m sitl` (an ArduPilot-like plane, a PX4-like copter)
takes thousands of hostile datagrams (tests/robustness.py lists the kinds);
afterwards it is alive, has printed no traceback, heartbeats at 1 Hz of sim
time, and its plane flies a normal mission driven by the planner's own
clients (hub, mission upload, ArduPlane profile). The planner's receive
path takes the same fuzz, from systems that are not in its mission, while
it flies a mission, and still finishes it.
"""
from __future__ import annotations

import asyncio
import json
import random
import socket
import time

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.mission_client import MissionUpload
from planner.link.wire import MAV, MissionItem
from planner.mission.xmlio import load_mission
from planner.profiles import profile_for

from .robustness import GCS_INPUTS, KINDS, Listener, crash_count, fuzz, hostile_datagram
from .sitl_sim import HOME
from .support import ROOT, free_udp_port, start_fleet

SPEEDUP = 20
DATAGRAMS = 2000


def _normal_mission() -> list[MissionItem]:
    lat, lon = int(HOME[0] * 1e7), int(HOME[1] * 1e7)
    frame = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    return [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL, x=lat, y=lon, z=HOME[2]),
            MissionItem(MAV.MAV_CMD_NAV_TAKEOFF, frame, param1=15, x=lat + 20000, y=lon, z=40),
            MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, frame, x=lat + 40000, y=lon + 20000, z=60),
            MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, frame, x=lat + 10000, y=lon + 40000, z=60),
            MissionItem(MAV.MAV_CMD_NAV_LOITER_UNLIM, frame, x=lat, y=lon, z=60)]


async def _fly_with_planner_clients(port: int, sysid: int, timeout_wall: float = 180.0) -> list[int]:
    """Upload a mission with the planner's MissionUpload, launch it through the
    ArduPlane profile, and return the MISSION_ITEM_REACHED seqs until the last waypoint."""
    clock = MissionClock(SPEEDUP)
    hub = Hub(clock)
    reached: list[int] = []
    hub.subscribe(lambda m: reached.append(m.seq) if m.get_type() == "MISSION_ITEM_REACHED"
                  and m.get_srcSystem() == sysid else None)
    await hub.connect(f"udpin:127.0.0.1:{port}")
    try:
        end = time.monotonic() + timeout_wall
        while sysid not in hub.routes:
            assert time.monotonic() < end, "the vehicle is not heard"
            await asyncio.sleep(0.05)
        items = _normal_mission()
        outcome = await hub.run(MissionUpload(sysid, 1, items))
        assert outcome.ok, outcome
        profile = profile_for(MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_FIXED_WING)
        for txn in profile.launch(sysid, 40.0):
            result = await hub.run(txn)
            assert result.ok, str(result)
        while len(items) - 2 not in reached:
            assert time.monotonic() < end, f"mission not flown: reached {reached}"
            await asyncio.sleep(0.05)
        return reached
    finally:
        await hub.close()


def test_sitl_survives_socket_fuzz_then_flies_a_mission(processes):
    listener = Listener()
    port = listener.port
    proc = processes.start("-m", "sitl", "--vehicle", "fixedwing", "--vehicle", "multirotor:px4",
                           "--home", ",".join(map(str, HOME)), "--gcs", f"udp:127.0.0.1:{port}",
                           "--api-port-base", "0", "--speedup", str(SPEEDUP))
    try:
        assert listener.wait_for_vehicles([1, 2]), "the SITL did not start"
        kinds = fuzz(listener, [1, 2], seed=20261213, n=DATAGRAMS)
        assert sum(kinds.values()) == DATAGRAMS and set(kinds) == set(KINDS), kinds
        assert proc.poll() is None, "the SITL died under fuzz"
        for sysid in (1, 2):
            rate = listener.heartbeat_rate(sysid)
            assert 0.7 <= rate <= 1.3, f"vehicle {sysid}: {rate:.2f} heartbeats per sim second"
    finally:
        listener.close()
    reached = asyncio.run(_fly_with_planner_clients(port, 1))
    assert reached[:3] == [1, 2, 3], reached
    processes.stop_all()
    out = proc.stdout.read()
    assert crash_count(out) == 0, out[-4000:]


def test_planner_survives_socket_fuzz_during_a_run(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--connect",
                              f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP), "--out", str(tmp_path),
                              "--max-duration", "1500", "--quiet")
    rng = random.Random(6)
    foreign = [(s, c) for s in (3, 42, 200, 254) for c in (1, 0, 190)]   # systems not in the mission
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        end = time.monotonic() + 240
        while planner.poll() is None and time.monotonic() < end:
            for _ in range(20):
                _, data = hostile_datagram(rng, [255], GCS_INPUTS, foreign)
                sock.sendto(data, ("127.0.0.1", port))
                sent += 1
            time.sleep(0.02)
    out, _ = planner.communicate(timeout=60)
    assert sent > 500, sent
    assert planner.returncode == 0, out[-3000:]
    assert crash_count(out) == 0, out[-3000:]
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert summary["finished"] == "all tasks done" and summary["tasks"]["zone"]["status"] == "DONE"
