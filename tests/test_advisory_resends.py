"""An advisory's command lost on the link is resent after one TCAS period
of mission time at any speedup, not after the hub's 150 ms wall-time floor
for other transactions (at 15x, 2.3 s of mission time: the soak's seed
100047, a copter's lost CLIMB resent after TCAS had reversed the pair).
Real UDP on loopback: a 'vehicle' socket that reads and never answers."""
from __future__ import annotations

import asyncio
import socket
import time

from planner.clock import MissionClock
from planner.link.command_client import CommandTransaction
from planner.link.hub import MIN_RESEND_WALL, Hub, Route
from planner.link.wire import MAV
from planner.runtime.avoidance import ADVISORY_RESEND_WALL

SPEEDUP = 20.0
PERIOD = 0.5      # TCAS's, mission s: the advisory commands' ack timeout


def _sends_in(window_wall: float, floor: float | None) -> int:
    """Frames the silent vehicle gets from one command in `window_wall` s."""
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.setblocking(False)

    async def go() -> int:
        hub = Hub(MissionClock(SPEEDUP))
        transport = await hub.connect(f"udpout:127.0.0.1:{vehicle.getsockname()[1]}")
        hub.routes[1] = Route(transport, None, hub.clock.now())
        txn = CommandTransaction(1, 1, MAV.MAV_CMD_DO_CHANGE_ALTITUDE, [60.0, 3.0])
        txn.ack_timeout = PERIOD
        if floor is not None:
            txn.min_resend_wall = floor
        task = asyncio.create_task(hub.run(txn))
        await asyncio.sleep(window_wall)
        task.cancel()
        await hub.close()
        got = 0
        while True:
            try:
                data = vehicle.recv(512)
            except BlockingIOError:
                return got
            msgid = data[7] | data[8] << 8 | data[9] << 16 if data[:1] == b"\xfd" else -1
            got += msgid == MAV.MAVLINK_MSG_ID_COMMAND_LONG

    try:
        return asyncio.run(go())
    finally:
        vehicle.close()


def test_an_advisory_command_is_resent_each_period_of_mission_time():
    window = 2.5 * MIN_RESEND_WALL                          # 375 ms wall: 7.5 s of mission time
    assert ADVISORY_RESEND_WALL < PERIOD / SPEEDUP          # below the period's 25 ms of wall time
    fast = _sends_in(window, ADVISORY_RESEND_WALL)
    floored = _sends_in(window, None)
    assert fast >= 5, fast             # the first send and its retries, one period apart
    assert floored <= 3, floored       # held to one every 150 ms of wall time
