"""A zone shared between aircraft (issue #4's "a zone can be split"): end to
end over UDP with missions/shared-zone.xml, where one aircraft is left over
once each task has one and the large zone allows two."""
from __future__ import annotations

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, run_planner, start_fleet

SPEEDUP = 20


def test_the_spare_aircraft_takes_a_strip_of_the_large_zone(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "shared-zone.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    rc, out, summary = run_planner(processes, "missions/shared-zone.xml", port, SPEEDUP, tmp_path)
    assert rc == 0, out[-3000:]
    tasks = summary["tasks"]
    assert tasks["large"]["status"] == "DONE" and tasks["small"]["status"] == "DONE"
    parts = sorted(name for name in tasks if name.startswith("large/"))
    assert len(parts) == 2
    crews = [tasks[p]["flown_by"] for p in parts]
    assert all(len(c) == 1 for c in crews) and crews[0] != crews[1]
    assert tasks["small"]["flown_by"][0] not in {c[0] for c in crews}
    # the strips are the zone's lanes, each flown once, nothing left out
    assert sum(tasks[p]["lanes"] for p in parts) == tasks["large"]["lanes"]
    assert all(tasks[p]["status"] == "DONE" and tasks[p]["next_lane"] == tasks[p]["lanes"] for p in parts)
    split = [e for e in summary["timeline"] if e["kind"] == "split"]
    assert split and split[0]["subject"] == "large"
    # the parent is done only after both parts
    times = {e["subject"]: e["time"] for e in summary["timeline"]
             if e["kind"] == "task" and "-> DONE" in e["text"]}
    assert times["large"] >= max(times[p] for p in parts)
