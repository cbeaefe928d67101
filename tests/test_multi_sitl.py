"""One planner, a fleet split over several SITL processes: each process holds
part of the fleet on its own port, and the planner's hub keeps one return
route per sysid, so every command goes back to the process (and the socket)
that holds that vehicle. No router of our own: per-sysid addressing only.

Real processes and real UDP sockets on loopback throughout."""
from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.transport import UdpTransport
from planner.link.wire import MAV
from planner.mission.xmlio import load_mission
from sitl.cli import parse_args as sitl_args

from .support import ROOT, free_udp_port, run_planner, start_fleet

SPEEDUP = 20
KILL_AT = 170
ROUTE_TIMEOUT_WALL = 60.0   # generous: the machine is shared
RESEND_WALL = 1.0


def test_paper_scenario_flown_across_two_sitl_processes_with_takeover(processes, tmp_path):
    """SITL A holds red and yellow (sysids 1-2) on port P1, SITL B holds blue
    (sysid 3) on P2; red is killed in A and blue, in B, takes over its task."""
    mission = load_mission(ROOT / "missions" / "paper.xml")
    p1, p2 = free_udp_port(), free_udp_port()
    start_fleet(processes, mission, p1, SPEEDUP, sysids=range(1, 3))
    start_fleet(processes, mission, p2, SPEEDUP, sysids=range(3, 4))
    rc, out, summary = run_planner(processes, "missions/paper.xml", p1, SPEEDUP, tmp_path,
                                   "--connect", f"udpin:127.0.0.1:{p2}",
                                   "--event", f"{KILL_AT}:kill:red", "--quiet", timeout=300)
    assert rc == 0, out[-3000:]
    assert "Traceback" not in out
    tasks = summary["tasks"]
    assert {n: t["status"] for n, t in tasks.items()} == {"S1-S2": "DONE", "S2-S3": "DONE"}
    assert summary["aircraft"]["red"]["status"] == "DEAD"
    red_task = next(n for n, t in tasks.items() if t["flown_by"][0] == "red")
    assert tasks[red_task]["flown_by"] == ["red", "blue"]

    # What the vehicles themselves said, from the planner's log: blue (in SITL B)
    # accepted a mission after red (in SITL A) reported its failing battery,
    # and flew items of it.
    log = mavutil.mavlink_connection(str(tmp_path / "paper.tlog"), dialect="ardupilotmega")
    sources, red_low, blue_acks, blue_reached = set(), None, [], []
    while (m := log.recv_match(type=["GLOBAL_POSITION_INT", "STATUSTEXT", "MISSION_ACK",
                                     "MISSION_ITEM_REACHED"])) is not None:
        src = m.get_srcSystem()
        if m.get_type() == "GLOBAL_POSITION_INT":
            sources.add(src)
        elif m.get_type() == "STATUSTEXT" and src == 1 and "Battery" in m.text and red_low is None:
            red_low = m._timestamp
        elif m.get_type() == "MISSION_ACK" and src == 3 and m.type == MAV.MAV_MISSION_ACCEPTED:
            blue_acks.append(m._timestamp)
        elif m.get_type() == "MISSION_ITEM_REACHED" and src == 3:
            blue_reached.append(m._timestamp)
    assert sources == {1, 2, 3}
    assert red_low is not None, "red never reported its battery failure"
    takeover = [t for t in blue_acks if t > red_low]
    assert takeover, "blue accepted no mission after red's battery failure"
    assert any(t > takeover[0] for t in blue_reached)


async def _until(condition, timeout: float, resend=None) -> bool:
    """Wait for `condition`; if given, call `resend` every RESEND_WALL seconds
    meanwhile, as a GCS repeats an unanswered command (a router may drop what
    it cannot route yet)."""
    end = time.monotonic() + timeout
    next_send = time.monotonic() + RESEND_WALL
    while time.monotonic() < end:
        if condition():
            return True
        if resend is not None and time.monotonic() >= next_send:
            resend()
            next_send = time.monotonic() + RESEND_WALL
        await asyncio.sleep(0.01)
    return condition()


PROBES = {1: MAV.MAV_CMD_REQUEST_PROTOCOL_VERSION, 2: MAV.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
          3: MAV.MAV_CMD_GET_HOME_POSITION}   # a different harmless command per vehicle
BARRIER = MAV.MAV_CMD_REQUEST_MESSAGE


def probe_routes(urls: list[str], sysids: list[int], any_target: bool = True):
    """Connect a planner hub to `urls`, wait for a route to every sysid, then
    send each vehicle its own probe command along its route, addressed to
    *any* system (target 0). Returns (transports, routes, the probes answered
    as (sysid, command)): if a route were wrong, or the hub broadcast, another
    vehicle would answer a probe that was not its own. Through MAVProxy, which
    passes a message for no known system to its first master only,
    `any_target=False` addresses each probe to its vehicle instead."""
    async def scenario():
        hub = Hub(MissionClock(SPEEDUP))
        acks: list[tuple[int, int]] = []
        hub.subscribe(lambda m: acks.append((m.get_srcSystem(), m.command))
                      if m.get_type() == "COMMAND_ACK" else None)
        try:
            transports = [await hub.connect(url) for url in urls]
            assert await _until(lambda: set(sysids) <= set(hub.routes), ROUTE_TIMEOUT_WALL), hub.routes
            routes = dict(hub.routes)
            def probe():
                for sysid in sysids:
                    if (sysid, PROBES[sysid]) not in acks:
                        target = (0, 0) if any_target else (sysid, 1)
                        hub.send(sysid, MAV.MAVLink_command_long_message(*target, PROBES[sysid], 0, *[0] * 7))

            def barrier():
                for sysid in sysids:
                    if (sysid, BARRIER) not in acks:
                        hub.send(sysid, MAV.MAVLink_command_long_message(sysid, 1, BARRIER, 0, *[0] * 7))
            probe()
            assert await _until(lambda: all((s, PROBES[s]) in acks for s in sysids), ROUTE_TIMEOUT_WALL,
                                probe), acks
            # a second, targeted command down each route: it arrives after anything
            # misrouted in the first round, so by its answer all answers are in
            barrier()
            assert await _until(lambda: all((s, BARRIER) in acks for s in sysids), ROUTE_TIMEOUT_WALL,
                                barrier), acks
            return transports, routes, {(s, c) for s, c in acks if c != BARRIER}
        finally:
            await hub.close()
    return asyncio.run(scenario())


def test_each_command_reaches_only_the_process_holding_its_sysid(processes):
    """SITL A (sysids 1-2) sends to the planner's udpin port; SITL B (sysid 3)
    only listens, and is reached by udpout (it learns the planner from the
    planner's own heartbeat)."""
    mission = load_mission(ROOT / "missions" / "paper.xml")
    p1, listen = free_udp_port(), free_udp_port()
    start_fleet(processes, mission, p1, SPEEDUP, sysids=range(1, 3))
    start_fleet(processes, mission, None, SPEEDUP, "--listen-port-base", str(listen), sysids=range(3, 4))
    (udpin, udpout), routes, answered = probe_routes(
        [f"udpin:127.0.0.1:{p1}", f"udpout:127.0.0.1:{listen}"], [1, 2, 3])
    assert isinstance(udpin, UdpTransport) and isinstance(udpout, UdpTransport)
    assert routes[1].transport is udpin and routes[2].transport is udpin
    assert routes[1].address != routes[2].address      # one socket per vehicle in SITL A
    assert routes[3].transport is udpout
    assert answered == {(s, PROBES[s]) for s in (1, 2, 3)}


def test_listen_port_out_of_range_or_taken_is_a_clear_error(capsys):
    with pytest.raises(SystemExit) as exit_:
        sitl_args(["--fixedwing", "2", "--listen-port-base", "65535"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip() == "sitl: error: --listen-port-base out of range"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "sitl", "--fixedwing", "1", "--gcs", "none",
                            "--api-port-base", "0", "--listen-port-base", str(port)],
                           cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert r.returncode == 2 and r.stderr.startswith("sitl: error:") and "Traceback" not in r.stderr
    assert "in use" in r.stderr


def test_a_listening_peer_hears_the_planner_heartbeat_before_it_has_said_anything():
    """udpout to a socket that has sent nothing: no route yet, yet it gets the
    GCS HEARTBEAT (how a listening vehicle or router learns of the planner)."""
    async def scenario() -> list:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
            peer.bind(("127.0.0.1", 0))
            peer.setblocking(False)
            hub = Hub(MissionClock(10.0))
            try:
                await hub.connect(f"udpout:127.0.0.1:{peer.getsockname()[1]}")
                parser, beats = MAV.MAVLink(None), []

                def heard() -> bool:
                    try:
                        beats.extend(m for m in parser.parse_buffer(peer.recv(512)) or []
                                     if m.get_type() == "HEARTBEAT")
                    except BlockingIOError:
                        pass
                    return len(beats) >= 2
                assert await _until(heard, ROUTE_TIMEOUT_WALL), beats
                assert not hub.routes
                return beats
            finally:
                await hub.close()

    beats = asyncio.run(scenario())
    assert all(b.type == MAV.MAV_TYPE_GCS and b.get_srcSystem() == 255 for b in beats)
