"""`python -m planner run` through the loss proxy, three processes on real UDP:
the mission finishes on a link losing a quarter of its datagrams each way
(plus duplicates, reordering and delay) and every MISSION_ITEM_REACHED (sent
once by ArduPilot: lane progress then comes from MISSION_CURRENT), nobody is
declared dead for a heartbeat that merely went missing, and a vehicle that is
not in the mission is never sent anything."""
from __future__ import annotations

import pytest
from pymavlink import mavutil

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, run_planner, start_fleet

SPEEDUP = 20


def _sent_by_planner(tlog):
    """Every message in the planner's tlog that the planner itself sent."""
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    out = []
    while True:
        m = log.recv_match()
        if m is None:
            return out
        if m.get_srcSystem() == 255:
            out.append(m)


def test_two_planes_mission_finishes_through_a_lossy_link(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    planner_port, proxy_port = free_udp_port(), free_udp_port()
    proxy = processes.start("-m", "tests.lossproxy", "--listen", f"127.0.0.1:{proxy_port}",
                            "--target", f"127.0.0.1:{planner_port}", "--drop", "0.25",
                            "--dup", "0.08", "--reorder", "0.08", "--delay", "0.002",
                            "--jitter", "0.003", "--seed", "11", "--drop-type", "MISSION_ITEM_REACHED")
    assert proxy.stdout.readline().startswith("lossproxy: listening")
    # a third vehicle, sysid 3, that the mission does not know
    start_fleet(processes, mission, proxy_port, SPEEDUP, "--vehicle", "fixedwing")
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", planner_port, SPEEDUP,
                                   tmp_path, timeout=400)
    assert rc == 0, out[-3000:]
    assert summary["finished"] == "all tasks done"
    assert all(t["status"] == "DONE" for t in summary["tasks"].values())
    deaths = [a["death_reason"] for a in summary["aircraft"].values() if a["death_reason"]]
    assert not any("heartbeat" in d for d in deaths), deaths
    uploads = summary["uploads"]
    assert uploads and all(u["result"] in ("success", "rejected", "timeout") for u in uploads)
    assert all(u["detail"] for u in uploads)
    sent = _sent_by_planner(tmp_path / "two-planes.tlog")
    assert sent, "the tlog holds nothing the planner sent"
    targets = {getattr(m, "target_system", None) for m in sent}
    assert 3 not in targets and {1, 2} <= targets
    processes.stop_all()
    tail = proxy.stdout.read()
    assert "dropped" in tail and " 0 dropped" not in tail, tail
    lost_reached = int(tail.split(" with MISSION_ITEM_REACHED lost")[0].rsplit("; ", 1)[1])
    assert lost_reached >= 2, tail          # every lane end was among them
