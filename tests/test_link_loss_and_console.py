"""Heartbeat loss as a death (Algorithm 2's "connection" problem) and the
operator console, end to end over UDP with the SITL's scripted link fault."""
from __future__ import annotations

import json
import threading

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port

SPEEDUP = 20


def test_silent_aircraft_is_declared_dead_and_backup_resumes_its_task(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    h = mission.home
    # sysid 1 goes silent at SITL time 105 s, in the middle of its survey.
    processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--fixedwing", "2",
                    "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}",
                    "--api-port-base", "0", "--fault", "105:1:link")
    planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--interactive",
                              "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
                              "--out", str(tmp_path), "--max-duration", "900",
                              stdin=__import__("subprocess").PIPE)
    lines: list[str] = []
    asked = threading.Event()

    def reader() -> None:
        for line in planner.stdout:
            lines.append(line)
            if "allocate" in line and not asked.is_set():
                asked.set()
                planner.stdin.write("status\n")
                planner.stdin.write("kill nobody\n")
                planner.stdin.flush()

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    planner.wait(timeout=240)
    t.join(timeout=5)
    out = "".join(lines)
    assert planner.returncode == 0, out[-3000:]
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert summary["aircraft"]["near"]["status"] == "DEAD"
    assert "no heartbeat" in summary["aircraft"]["near"]["death_reason"]
    task = summary["tasks"]["zone"]
    assert task["status"] == "DONE" and task["flown_by"] == ["near", "far"]
    takeover = [e for e in summary["timeline"] if e["kind"] == "takeover"]
    assert takeover and takeover[0]["subject"] == "far"
    # the console answered: a status table, and a clear word for a bad name
    assert "aircraft   sysid  status" in out
    assert "no aircraft named 'nobody'" in out
