"""Vehicles and planner on different hosts: the SITL fleet in one network
namespace ("air", 10.77.0.1), the planner in another ("ground", 10.77.0.2),
joined only by a veth pair that the test makes and removes.

The fleet is itself split over two SITL processes on the air host: one sends
to the planner's `udpin` port (as vehicles usually do), the other only
listens (`--listen-port-base`, as PX4 SITL on 18570+i) and the planner
reaches it with `udpout`. (The takeover across SITL processes is flown in
tests/test_multi_sitl.py; here both aircraft must simply be flown.) The traffic is shown to have crossed the veth by
its packet counters, which must cover every message in the planner's log.

Skipping: outside scripts/test, any failure to make the namespaces skips with
its reason. Under scripts/test (MAVCOOP_STRICT=1) this machine is known to
allow namespaces (CI runs as root), so only a clearly missing privilege
(not root, "Operation not permitted") skips; anything else fails."""
from __future__ import annotations

import os

import pytest
from pymavlink import mavutil

from planner.mission.xmlio import load_mission

from .netns import NetnsUnavailable, air_and_ground
from .support import ROOT, Processes, run_planner, start_fleet

SPEEDUP = 20
PLANNER_PORT = 14550      # fixed ports are safe: the namespaces are ours alone
LISTEN_BASE = 18570       # PX4 SITL's GCS-link port for instance 0


@pytest.fixture
def hosts():
    made = air_and_ground()
    try:
        pair = made.__enter__()
    except NetnsUnavailable as exc:
        if os.environ.get("MAVCOOP_STRICT") == "1" and not exc.privilege:
            pytest.fail(f"network namespaces should work on this machine but: {exc}")
        pytest.skip(f"cannot make network namespaces here: {exc}")
    try:
        yield pair
    finally:
        made.__exit__(None, None, None)


def _tlog_counts(path) -> tuple[set[int], set[int], int, int]:
    """(vehicle sysids reporting a position, sysids that accepted a mission,
    messages from vehicles, messages from the planner)."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    seen, accepted, received, sent = set(), set(), 0, 0
    while (m := log.recv_msg()) is not None:
        if m.get_srcSystem() == 255:
            sent += 1
            continue
        received += 1
        if m.get_type() == "GLOBAL_POSITION_INT":
            seen.add(m.get_srcSystem())
        elif m.get_type() == "MISSION_ACK" and m.type == 0:
            accepted.add(m.get_srcSystem())
    return seen, accepted, received, sent


def test_fleet_and_planner_on_two_hosts_joined_by_a_veth(hosts, tmp_path):
    air, ground = hosts
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    processes = Processes()
    try:
        sender = start_fleet(processes, mission, PLANNER_PORT, SPEEDUP, "--bind", air.address,
                             sysids=range(1, 2), gcs_host=ground.address, wrap=air.exec)
        listener = start_fleet(processes, mission, None, SPEEDUP, "--bind", air.address,
                               "--listen-port-base", str(LISTEN_BASE), sysids=range(2, 3), wrap=air.exec)
        before = ground.counters()
        rc, out, summary = run_planner(processes, "missions/two-planes.xml", PLANNER_PORT, SPEEDUP, tmp_path,
                                       "--connect", f"udpout:{air.address}:{LISTEN_BASE}",
                                       "--quiet",
                                       host=ground.address, wrap=ground.exec)
        after = ground.counters()
    finally:
        processes.stop_all()
    sender_out, listener_out = sender.stdout.read(), listener.stdout.read()
    assert rc == 0, out[-3000:]
    assert summary["tasks"]["zone"]["status"] == "DONE"
    assert summary["tasks"]["zone"]["flown_by"] == ["near"]
    # far, in the listening SITL, got its standby mission and took off over udpout
    assert {n: a["status"] for n, a in summary["aircraft"].items()} == {"near": "ALIVE", "far": "ALIVE"}

    assert f"sysid=1 type=fixedwing gcs={air.address}:" in sender_out
    assert f"->{ground.address}:{PLANNER_PORT}" in sender_out
    assert f"sysid=2 type=fixedwing listen={air.address}:{LISTEN_BASE}" in listener_out

    seen, accepted, received, sent = _tlog_counts(tmp_path / "two-planes.tlog")
    assert seen == {1, 2} and accepted == {1, 2}
    # one datagram per MAVLink message on both sides: every message the planner
    # logged crossed the veth, so its counters grew by at least as much
    assert received > 1000 and sent > 50
    assert after["rx"] - before["rx"] >= received
    assert after["tx"] - before["tx"] >= sent
