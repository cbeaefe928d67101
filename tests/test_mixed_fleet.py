"""A heterogeneous fleet end to end (2 fixed wings, 2 multirotors, 6 tasks:
rectangle and polygon surveys, footprint spacing, hover inspections): more
tasks than aircraft, each task flown only by an aircraft able to do it."""
from __future__ import annotations

from pymavlink import mavutil

from planner.mission.model import InspectTask
from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, run_planner, start_fleet

SPEEDUP = 20


def test_mixed_fleet_does_every_task_with_able_aircraft(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "mixed.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out, summary = run_planner(processes, "missions/mixed.xml", port, SPEEDUP, tmp_path, timeout=300)
    assert rc == 0, out[-3000:]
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


def test_an_aircraft_is_only_given_what_it_can_finish_with_its_reserve(processes, tmp_path):
    """'near' is the nearer aircraft but its declared endurance (110 s, 20 %
    reserve) cannot cover the zone and the way back: 'far' must get it."""
    text = (ROOT / "missions" / "two-planes.xml").read_text()
    short = text.replace('standby="SB1" cruise_speed="15" color="green"/>',
                         'standby="SB1" cruise_speed="15" color="green" endurance="110"/>')
    assert short != text
    path = tmp_path / "two-planes.xml"
    path.write_text(short)
    mission = load_mission(path)
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out, summary = run_planner(processes, str(path), port, SPEEDUP, tmp_path)
    assert rc == 0, out[-3000:]
    assert summary["tasks"]["zone"]["flown_by"] == ["far"]
    assert summary["tasks"]["zone"]["status"] == "DONE"
