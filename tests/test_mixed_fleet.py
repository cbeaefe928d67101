"""A heterogeneous fleet end to end (2 fixed wings, 2 multirotors, 6 tasks:
rectangle and polygon surveys, footprint spacing, hover inspections): more
tasks than aircraft, each task flown only by an aircraft able to do it."""
from __future__ import annotations

import json

from pymavlink import mavutil

from planner.mission.model import InspectTask
from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port

SPEEDUP = 20


def test_mixed_fleet_does_every_task_with_able_aircraft(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "mixed.xml")
    port = free_udp_port()
    h = mission.home
    fleet = [x for a in sorted(mission.aircraft, key=lambda a: a.sysid) for x in ("--vehicle", a.type.value)]
    processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", *fleet, "--speedup", str(SPEEDUP),
                    "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0")
    planner = processes.start("-m", "planner", "run", "missions/mixed.xml",
                              "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
                              "--out", str(tmp_path), "--max-duration", "1500")
    out, _ = planner.communicate(timeout=300)
    assert planner.returncode == 0, out[-3000:]
    summary = json.loads((tmp_path / "mixed-run.json").read_text())
    assert len(mission.tasks) > len(mission.aircraft)
    for task in mission.tasks:
        got = summary["tasks"][task.name]
        assert got["status"] == "DONE", (task.name, got)
        for name in got["flown_by"]:
            assert mission.can_do(mission.aircraft_named(name), task), (task.name, name)
    # More tasks than aircraft: the first plan gives some aircraft an ordered
    # sequence, and each aircraft then starts on the first task of its plan.
    plan_events = [e for e in summary["timeline"] if e["kind"] == "plan"]
    assert plan_events and " -> " in plan_events[0]["text"]
    assert plan_events[0]["text"].startswith("minimax")     # the file's objective
    first = {}
    for part in plan_events[0]["text"].split(": ", 1)[1].split("; "):
        name, route = part.split(": ")
        first[name] = route.split(" (")[0].split(" -> ")[0]
    started = {e["subject"]: e["text"].split(":")[0] for e in summary["timeline"]
               if e["kind"] == "allocate" and e["time"] == plan_events[0]["time"]}
    assert started == first
    # Inspections hover: the mission sent for each carries a NAV_LOITER_TIME of its duration.
    durations = sorted(t.duration for t in mission.tasks if isinstance(t, InspectTask))
    log = mavutil.mavlink_connection(str(tmp_path / "mixed.tlog"), dialect="ardupilotmega")
    hovers = []
    while True:
        m = log.recv_match(type="MISSION_ITEM_INT")
        if m is None:
            break
        if m.get_srcSystem() == 255 and m.command == 19:       # NAV_LOITER_TIME
            hovers.append((m.target_system, m.seq, m.param1))
    assert sorted(p for _, _, p in set(hovers)) == durations
