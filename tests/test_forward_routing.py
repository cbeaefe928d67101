"""--forward's routing over real loopback sockets, in one process: two
vehicle sockets and a station socket around the planner's hub. Frames go to
the station byte for byte; the station's frames go to the vehicle they name,
or to all of them when they name none."""
from __future__ import annotations

import asyncio
import socket
import subprocess
import sys

from planner.clock import MissionClock
from planner.link.forward import Forwarder, forward_url
from planner.link.hub import Hub
from planner.link.wire import GCS_COMPID, MAV

from .support import ROOT, free_udp_port


def _frame(msg, sysid: int, compid: int, seq: int = 0) -> bytes:
    mav = MAV.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return msg.pack(mav)


def _socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


async def _receive_from(sock: socket.socket, timeout: float = 5.0):
    loop = asyncio.get_running_loop()
    try:
        return await asyncio.wait_for(loop.sock_recvfrom(sock, 2048), timeout)
    except asyncio.TimeoutError:
        return None, None


def _planner_heartbeat(data: bytes) -> bool:
    """The planner's own 1 Hz GCS HEARTBEAT (MAVLink 2, 255/190, msgid 0)."""
    return len(data) > 9 and data[0] == 0xFD and data[5:7] == bytes([255, GCS_COMPID]) \
        and data[7:10] == b"\x00\x00\x00"


async def _receive(sock: socket.socket, timeout: float = 5.0) -> bytes | None:
    """The next datagram other than the planner's own heartbeat."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while True:
        data = (await _receive_from(sock, max(0.0, end - loop.time())))[0]
        if data is None or not _planner_heartbeat(data):
            return data


def test_frames_out_byte_for_byte_and_back_by_target_system():
    async def scenario() -> None:
        hub = Hub(MissionClock())
        port = free_udp_port()
        await hub.connect(f"udpin:127.0.0.1:{port}")
        station = _socket()
        forwarder = await Forwarder(hub, f"udp:127.0.0.1:{station.getsockname()[1]}").open()
        vehicles = {1: _socket(), 2: _socket()}
        try:
            heartbeat = MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                      0, 0, MAV.MAV_STATE_ACTIVE, 3)
            sent = {}
            for sysid, sock in vehicles.items():
                sent[sysid] = _frame(heartbeat, sysid, 1, seq=40 + sysid)
                sock.sendto(sent[sysid], ("127.0.0.1", port))
            (first, forwarder_address), second = await _receive_from(station), await _receive(station)
            assert {first, second} == set(sent.values())   # as received, sequence numbers and all
            assert set(hub.routes) == {1, 2}
            back = forwarder_address   # the station answers where the frames came from
            # the station's command for sysid 2 reaches 2 only
            command = _frame(MAV.MAVLink_command_long_message(2, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                                                              148, 0, 0, 0, 0, 0, 0), 255, 230)
            station.sendto(command, back)
            assert await _receive(vehicles[2]) == command
            assert await _receive(vehicles[1], timeout=0.5) is None
            # its heartbeat (no target) reaches both; a frame for an unknown sysid none
            gcs = _frame(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3),
                         255, 230)
            station.sendto(gcs, back)
            assert await _receive(vehicles[1]) == gcs and await _receive(vehicles[2]) == gcs
            lost = _frame(MAV.MAVLink_param_request_list_message(9, 1), 255, 230)
            station.sendto(lost, back)
            assert await _receive(vehicles[1], timeout=0.5) is None
            assert forwarder.unroutable == 1 and forwarder.relayed == 2
        finally:
            forwarder.close()
            await hub.close()
            for s in (station, *vehicles.values()):
                s.close()

    asyncio.run(scenario())


def test_forward_url_follows_mavproxy_out():
    assert forward_url("udp:127.0.0.1:14551") == "udpout:127.0.0.1:14551"
    assert forward_url("tcpin:0.0.0.0:5762") == "tcpin:0.0.0.0:5762"


def test_bad_forward_url_is_a_clear_error_before_anything_starts():
    run = subprocess.run([sys.executable, "-m", "planner", "run", "missions/paper.xml",
                          "--forward", "udp:127.0.0.1:notaport"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 2
    assert "port 'notaport' is not a number" in run.stderr and "Traceback" not in run.stderr
    assert run.stdout == ""
