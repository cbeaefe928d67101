"""Heartbeat loss as a death (Algorithm 2's "connection" problem) and the
operator console, end to end over UDP with the SITL's scripted link fault."""
from __future__ import annotations

import json
import threading
from collections.abc import Callable

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, listening_gcs, run_planner, start_fleet

SPEEDUP = 20


def test_silent_aircraft_is_declared_dead_and_backup_resumes_its_task(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    h = mission.home

    def fleet() -> None:
        # sysid 1 goes silent at SITL time 105 s, in the middle of its survey,
        # for 40 s: it flies its GCS failsafe meanwhile and then comes back.
        # Started once the planner listens, so both clocks start together
        # however long a loaded machine takes to start Python.
        processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--fixedwing", "2",
                        "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}",
                        "--api-port-base", "0", "--fault", "105:1:link:40")

    rc, out = _console_run(processes, port, tmp_path, "allocate", "status\nkill nobody\n", then=fleet)
    assert rc == 0, out[-3000:]
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert "no heartbeat" in summary["aircraft"]["near"]["death_reason"]
    task = summary["tasks"]["zone"]
    assert task["status"] == "DONE" and task["flown_by"] == ["near", "far"]
    takeover = [e for e in summary["timeline"] if e["kind"] == "takeover"]
    assert takeover and takeover[0]["subject"] == "far"
    # back on the air and healthy: DEAD -> ALIVE at its standby point
    near = [e["text"] for e in summary["timeline"] if e["subject"] == "near" and e["kind"] == "status"]
    assert any(t.startswith("DEAD -> ALIVE") for t in near), near
    assert summary["aircraft"]["near"]["status"] == "ALIVE"
    # the console answered: a status table, and a clear word for a bad name
    assert "aircraft   sysid  status" in out
    assert "no aircraft named 'nobody'" in out


def test_killed_aircraft_lands_and_comes_back_when_revived(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", port, SPEEDUP, tmp_path,
                                   "--event", "75:kill:near", "--event", "170:revive:near")
    assert rc == 0, out[-3000:]
    events = [(e["kind"], e["subject"], e["text"]) for e in summary["timeline"]]
    near = [t for k, s, t in events if s == "near" and k == "status"]
    assert near[-2].startswith("WORKING -> DEAD") and near[-1].startswith("DEAD -> ALIVE"), near
    # it had landed and disarmed before the revival took it up again
    texts = [t for k, s, t in events if s == "near" and k == "vehicle"]
    i_disarmed = texts.index("on ground, disarmed")
    assert any("takeoff" in t for t in texts[i_disarmed:])
    assert summary["tasks"]["zone"]["flown_by"] == ["near", "far"]


def test_quit_leaves_the_working_aircraft_loitering(processes, tmp_path):
    import subprocess
    from pymavlink import mavutil
    port = free_udp_port()
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    h = mission.home
    processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--fixedwing", "2",
                    "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0")
    planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--interactive",
                              "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
                              "--out", str(tmp_path), stdin=subprocess.PIPE)
    lines = []
    for line in planner.stdout:
        lines.append(line)
        if " start " in line and "near" in line:     # its survey mission was accepted
            planner.stdin.write("quit\n")
            planner.stdin.flush()
            break
    out, _ = planner.communicate(timeout=60)
    out = "".join(lines) + out
    assert planner.returncode == 1, out[-2000:]       # not every task done: not a success
    assert "quit: left loitering" in out
    log = mavutil.mavlink_connection(str(tmp_path / "two-planes.tlog"), dialect="ardupilotmega")
    loiter_sent = loiter_acked = False
    while True:
        m = log.recv_match(type=["COMMAND_LONG", "COMMAND_ACK"])
        if m is None:
            break
        if (m.get_type() == "COMMAND_LONG" and m.get_srcSystem() == 255 and m.target_system == 1
                and m.command == 176 and m.param2 == 12):        # DO_SET_MODE ArduPlane LOITER
            loiter_sent = True
        elif m.get_type() == "COMMAND_ACK" and loiter_sent and m.get_srcSystem() == 1 \
                and m.command == 176:
            loiter_acked = m.result == 0
    assert loiter_sent and loiter_acked


def _set_param(port: int, name: str, value: float) -> None:
    """PARAM_SET on a vehicle's API link (the vehicle sends it to `port`),
    as MAVProxy's `param set` does, waiting for the vehicle's PARAM_VALUE echo."""
    from pymavlink import mavutil
    link = listening_gcs(port, source_system=250, dialect="ardupilotmega")
    try:
        link.wait_heartbeat(timeout=30)
        for _ in range(20):
            link.mav.param_set_send(1, 1, name.encode(), value,
                                    mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            echo = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
            if echo is not None and echo.param_id == name and abs(echo.param_value - value) < 1e-3:
                return
        raise AssertionError(f"{name} was not echoed")
    finally:
        link.close()


def test_aircraft_whose_own_failsafe_takes_it_home_leaves_its_task(processes, tmp_path):
    """Its low-battery failsafe switches `near` to RTL in mid-survey; nobody
    killed it and its battery is not critical, yet it no longer flies the
    planner's mission, so the planner must count it out and send the backup."""
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port, api = free_udp_port(), free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--api-port-base", str(api))
    # low battery once less than 4650 of its 5000 mAh remain, for 10 s
    _set_param(api, "BATT_LOW_MAH", 4650)
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", port, SPEEDUP, tmp_path)
    assert rc == 0, out[-3000:]
    near = summary["aircraft"]["near"]
    # the failsafe's RTL, confirmed by a second HEARTBEAT (MODE_CONFIRM), or
    # the MAV_STATE_CRITICAL the failsafe reports in the first one
    assert near["status"] == "DEAD" and ("left the mission: RTL" in near["death_reason"]
                                         or "MAV_STATE_CRITICAL" in near["death_reason"]), near
    task = summary["tasks"]["zone"]
    assert task["status"] == "DONE" and task["flown_by"] == ["near", "far"], task
    events = [(e["kind"], e["subject"], e["text"]) for e in summary["timeline"]]
    i_dead = next(i for i, (k, s, t) in enumerate(events) if s == "near" and t.startswith("WORKING -> DEAD"))
    assert any(k == "takeover" and s == "far" for k, s, _ in events[i_dead:])


def test_operator_adds_a_task_at_run_time_and_the_idle_aircraft_flies_it(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out = _console_run(processes, port, tmp_path, "allocate",
                           "add survey bad corner1=Z1 corner2=NOWHERE spacing=80 priority=1\n"
                           "add waypoint Z3 x=300 y=560 alt=80\n"
                           "add survey east corner1=Z2 corner2=Z3 spacing=120 priority=2 "
                           "aircraft_type=fixedwing\n")
    assert rc == 0, out[-3000:]
    assert "add survey bad refused" in out and "NOWHERE" in out
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert set(summary["tasks"]) == {"zone", "east"}
    assert summary["tasks"]["zone"] == {**summary["tasks"]["zone"], "status": "DONE", "flown_by": ["near"]}
    assert summary["tasks"]["east"]["status"] == "DONE" and summary["tasks"]["east"]["flown_by"] == ["far"]
    # the log alone still tells the run, the added task included, and redraws it
    import subprocess
    import sys
    replay = subprocess.run([sys.executable, "-m", "planner", "replay", str(tmp_path / "two-planes.tlog"),
                             "--out", str(tmp_path / "replayed")], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert replay.returncode == 0, replay.stderr
    assert "east" in replay.stdout and "task added" in replay.stdout
    assert (tmp_path / "far.plan").exists()    # the mission 'far' flew, exported with the new zone


def _console_run(processes, port: int, tmp_path, typed_after: str, typed: str,
                 then: Callable[[], None] | None = None) -> tuple[int, str]:
    """`planner run --interactive` on two-planes.xml; `typed` is written to
    its console once a line containing `typed_after` is printed; `then` runs
    once the planner has bound its port. Returns (exit status, everything it
    printed)."""
    import subprocess
    planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--interactive",
                              "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
                              "--out", str(tmp_path), "--max-duration", "900",
                              stdin=subprocess.PIPE)
    lines: list[str] = []
    done = threading.Event()

    def reader() -> None:
        for line in planner.stdout:
            lines.append(line)
            if typed_after in line and not done.is_set():
                done.set()
                planner.stdin.write(typed)
                planner.stdin.flush()

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    if then is not None:
        _wait_bound(port)
        then()
    planner.wait(timeout=240)
    t.join(timeout=5)
    return planner.returncode, "".join(lines)


def _wait_bound(port: int, timeout: float = 60.0) -> None:
    """Until something has bound UDP `port` on loopback (the planner's udpin)."""
    import socket
    import time
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing bound UDP port {port} in {timeout} s")
