"""planner.runtime.event_loop: uvloop when installed, asyncio's loop when
asked; the planner's UDP transport and its route-search child work on both."""
from __future__ import annotations

import asyncio
import os
import socket

import pytest

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.transport import RECEIVE_BUFFER
from planner.runtime import event_loop
from planner.link.wire import MAV
from planner.runtime.search_process import SearchProcess

from .support import need


async def _exercise() -> tuple[str, int, int, bytes]:
    """A hub on a udpin socket hears a datagram; the search child answers."""
    loop = type(asyncio.get_running_loop()).__module__.split(".")[0]
    hub = Hub(MissionClock(1.0))
    transport = await hub.connect("udpin:127.0.0.1:0")
    heard: asyncio.Future = asyncio.get_running_loop().create_future()
    hub.subscribe(lambda m: heard.done() or heard.set_result(m.get_msgbuf()))
    vehicle = MAV.MAVLink(None, srcSystem=7, srcComponent=1)
    frame = vehicle.heartbeat_encode(MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                     0, 0, 3).pack(vehicle)
    sock = transport._transport.get_extra_info("socket")
    rcvbuf = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    sender, _ = await asyncio.get_running_loop().create_datagram_endpoint(
        asyncio.DatagramProtocol, remote_addr=transport.local_address)
    sender.sendto(frame)
    got = await asyncio.wait_for(heard, 5)
    sender.close()
    await hub.close()
    search = SearchProcess()
    try:
        pid = (await search.call(os.getpid)).value
    finally:
        await search.close()
    return loop, rcvbuf, pid, got


def test_uvloop_runs_the_planner_when_installed(monkeypatch):
    need("uvloop")
    monkeypatch.delenv(event_loop.CHOICE_ENV, raising=False)
    assert event_loop.loop_name() == "uvloop"
    loop, rcvbuf, pid, got = event_loop.run(_exercise())
    assert loop == "uvloop"
    assert rcvbuf >= min(RECEIVE_BUFFER, 200_000)      # setsockopt reached the real socket
    assert pid != os.getpid() and got[:1] == b"\xfd"


@pytest.mark.parametrize("value", ["asyncio", " AsyncIO "])
def test_the_default_loop_when_asked(monkeypatch, value):
    monkeypatch.setenv(event_loop.CHOICE_ENV, value)
    assert event_loop.loop_name() == "asyncio"
    loop, _, pid, got = event_loop.run(_exercise())
    assert loop == "asyncio"
    assert pid != os.getpid() and got[:1] == b"\xfd"
