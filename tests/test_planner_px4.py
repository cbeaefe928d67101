"""The planner flies vehicles that present themselves as PX4 through its PX4
profile (custom_mode main/sub, mission seq 0 = first item), end to end."""
from __future__ import annotations

from pymavlink import mavutil

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, run_planner, start_fleet

SPEEDUP = 20


def test_two_px4_planes_fly_the_mission_and_the_backup_takes_over(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--autopilot", "px4")
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", port, SPEEDUP, tmp_path,
                                   "--event", "75:kill:near")
    assert rc == 0, out[-3000:]
    assert summary["tasks"]["zone"]["status"] == "DONE"
    assert summary["tasks"]["zone"]["flown_by"] == ["near", "far"]
    assert summary["aircraft"]["near"]["status"] == "DEAD"
    assert "heard: PX4" in out

    # On the wire: PX4 mode changes carry main/sub modes, and the first
    # mission item is the takeoff itself (no home item at seq 0).
    log = mavutil.mavlink_connection(str(tmp_path / "two-planes.tlog"), dialect="ardupilotmega")
    set_modes, first_items = [], {}
    while True:
        m = log.recv_match(type=["COMMAND_LONG", "MISSION_ITEM_INT"])
        if m is None:
            break
        if m.get_srcSystem() != 255:
            continue
        if m.get_type() == "COMMAND_LONG" and m.command == 176:
            set_modes.append((m.param1, m.param2, m.param3))
        elif m.get_type() == "MISSION_ITEM_INT" and m.seq == 0:
            first_items.setdefault(m.target_system, m.command)
    assert set_modes and all(p == (1.0, 4.0, 4.0) for p in set_modes)   # AUTO.MISSION
    assert first_items == {1: 22, 2: 22}                                # NAV_TAKEOFF


def test_two_copters_take_off_in_guided_then_fly_auto_and_hand_over(processes, tmp_path):
    """ArduCopter refuses to arm in AUTO: the profile arms and takes off in
    GUIDED, waits for the climb, then starts the mission in AUTO."""
    mission = load_mission(ROOT / "missions" / "two-copters.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out, summary = run_planner(processes, "missions/two-copters.xml", port, SPEEDUP, tmp_path,
                                   "--event", "60:kill:c1")
    assert rc == 0, out[-3000:]
    assert summary["tasks"]["zone"]["status"] == "DONE"
    assert summary["tasks"]["zone"]["flown_by"] == ["c1", "c2"]
    log = mavutil.mavlink_connection(str(tmp_path / "two-copters.tlog"), dialect="ardupilotmega")
    sequence = {1: [], 2: []}
    while True:
        m = log.recv_match(type="COMMAND_LONG")
        if m is None:
            break
        if m.get_srcSystem() == 255 and m.target_system in sequence:
            step = (m.command, int(m.param2)) if m.command == 176 else (m.command,)
            if step not in sequence[m.target_system]:
                sequence[m.target_system].append(step)
    for sysid in (1, 2):   # GUIDED, arm, takeoff, then AUTO: in that order
        s = sequence[sysid]
        assert s.index((176, 4)) < s.index((400,)) < s.index((22,)) < s.index((176, 3)), s
