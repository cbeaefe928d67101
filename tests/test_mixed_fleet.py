"""A heterogeneous fleet end to end (2 fixed wings, 2 multirotors, 6 tasks:
rectangle and polygon surveys, footprint spacing, hover inspections): more
tasks than aircraft, each task flown only by an aircraft able to do it."""
from __future__ import annotations

import json

import pytest
from pymavlink import mavutil

from planner.mission.model import InspectTask
from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, listening_gcs, run_planner, start_fleet

SPEEDUP = 20


@pytest.mark.parametrize("autopilot, family", [("ardupilot", {"ArduPlane", "ArduCopter"}),
                                               ("px4", {"PX4"})])
def test_mixed_fleet_does_every_task_with_able_aircraft(processes, tmp_path, autopilot, family):
    mission = load_mission(ROOT / "missions" / "mixed.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--autopilot", autopilot)
    rc, out, summary = run_planner(processes, "missions/mixed.xml", port, SPEEDUP, tmp_path, timeout=300)
    assert rc == 0, out[-3000:]
    # each vehicle was flown through the profile its HEARTBEAT asked for
    heard = {e["text"].split("heard: ")[1].split(",")[0] for e in summary["timeline"]
             if e["kind"] == "connect" and "heard: " in e["text"]}
    assert heard == family, heard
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
    """'near' is the nearer aircraft but its declared endurance (100 s, 20 %
    reserve: 80 s above it even on a full battery) cannot cover the zone
    and the way back (about 83 s): 'far' must get it. (With 110 s it was
    borderline: 83.6 s left at 96 % when the allocation came at 61 s on a
    slow machine, and near got the zone, to be relieved 15 s later.)"""
    text = (ROOT / "missions" / "two-planes.xml").read_text()
    short = text.replace('standby="SB1" cruise_speed="15" color="green"/>',
                         'standby="SB1" cruise_speed="15" color="green" endurance="100"/>')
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


def test_an_aircraft_whose_battery_will_not_last_is_relieved_before_it_fails(processes, tmp_path):
    """The paper's reconfiguration phase. Mid-task, near's battery turns out
    smaller than declared (the test lowers BATT_CAPACITY on the vehicle, as a
    worn pack would read): the planner must see from BATTERY_STATUS that it
    cannot finish and get back, send it to land, and hand its task to far,
    which resumes at the first lane not flown, all before near's battery fails."""
    import subprocess
    import time

    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port, side = free_udp_port(), free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--out", f"udp:127.0.0.1:{side}")
    gcs = listening_gcs(side, source_system=250, source_component=190, dialect="ardupilotmega")
    planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--connect",
                              f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP), "--out",
                              str(tmp_path), "--max-duration", "900", stdin=subprocess.DEVNULL)
    lines = []
    for line in planner.stdout:
        lines.append(line)
        if " start " in line and "near" in line:
            break
    # near is on its survey now: re-rate its pack to what it has used so far
    # plus a little (the freshest report: the socket holds older ones).
    deadline = time.time() + 1.0
    used = None
    while time.time() < deadline:
        m = gcs.recv_match(type="BATTERY_STATUS", blocking=True, timeout=0.2)
        if m is not None and m.get_srcSystem() == 1:
            used = m.current_consumed
    assert used is not None and used > 50
    gcs.mav.param_set_send(1, 1, b"BATT_CAPACITY", float(used + 120), 6)
    out, _ = planner.communicate(timeout=240)
    out = "".join(lines) + out
    gcs.close()
    assert planner.returncode == 0, out[-3000:]
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert summary["aircraft"]["near"]["death_reason"].startswith("relieved")
    assert summary["tasks"]["zone"]["flown_by"] == ["near", "far"]
    assert summary["tasks"]["zone"]["status"] == "DONE"
    assert any(e["kind"] == "reconfig" for e in summary["timeline"])
    # relieved before the battery itself failed: no failure text from near first
    texts = [(e["kind"], e["text"]) for e in summary["timeline"] if e["subject"] == "near"]
    i = next(k for k, (kind, _) in enumerate(texts) if kind == "reconfig")
    assert not any("critical" in t.lower() or "failed" in t.lower() for _, t in texts[:i])
