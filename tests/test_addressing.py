"""Messages addressed to another system or component are ignored, on both
sides, as ArduPilot (target checks in every handler) and MAVSDK (it drops
replies whose non-zero target ids are not its own) do."""
from __future__ import annotations

import asyncio

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.clock import MissionClock
from planner.link.command_client import CommandTransaction
from planner.link.hub import Hub
from planner.link.mission_client import MissionUpload
from planner.link.wire import MissionItem

from .robustness import pack
from .sitl_sim import Sim
from .support import RecordingTransport

LOITER = 12


@pytest.mark.parametrize("kind", ["fixedwing", "multirotor:px4"])
def test_the_vehicle_ignores_what_is_addressed_to_others(kind):
    sim = Sim([kind])
    v = sim.v()
    mode0, capacity0 = v.ap.mode, v.params.get("BATT_CAPACITY")
    for target in [(2, 1), (1, 5), (200, 0)]:
        ts, tc = target
        assert sim.send(mav.MAVLink_command_long_message(ts, tc, 176, 0, 1, LOITER, 0, 0, 0, 0, 0)) == []
        assert sim.send(mav.MAVLink_mission_count_message(ts, tc, 3, 0)) == []
        assert sim.send(mav.MAVLink_mission_clear_all_message(ts, tc, 0)) == []
        assert sim.send(mav.MAVLink_param_set_message(ts, tc, b"BATT_CAPACITY", 1234, 6)) == []
        assert sim.send(mav.MAVLink_mission_request_list_message(ts, tc, 0)) == []
    assert sim.send(mav.MAVLink_set_mode_message(2, 1, LOITER)) == []
    assert (v.ap.mode, v.params.get("BATT_CAPACITY")) == (mode0, capacity0)
    assert v.missions.upload is None
    # the same, addressed to it, is obeyed: the checks above could fail
    [ack] = [m for m in sim.send(mav.MAVLink_command_long_message(1, 1, 176, 0, 1, 4 if "px4" in kind else LOITER,
                                                                  3 if "px4" in kind else 0, 0, 0, 0, 0))
             if m.get_type() == "COMMAND_ACK"]
    assert ack.result == 0 and v.ap.mode != mode0


def test_the_planner_ignores_replies_addressed_to_another_gcs():
    loop = asyncio.new_event_loop()
    try:
        hub = Hub(MissionClock(1.0))
        link = RecordingTransport()
        cmd = CommandTransaction(1, 1, 176, (1.0, LOITER))
        upload = MissionUpload(1, 1, [MissionItem(16), MissionItem(16)])
        for txn in (cmd, upload):
            hub._track(txn, loop.create_future())
            txn.start(0.0)

        def vehicle_says(msg):
            hub._on_datagram(link, pack(msg, (1, 1)), ("127.0.0.1", 5760))

        vehicle_says(mav.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3))   # learn the route
        for ts, tc in [(254, 190), (255, 1), (7, 0)]:
            vehicle_says(mav.MAVLink_command_ack_message(176, 0, 0, 0, ts, tc))
            vehicle_says(mav.MAVLink_mission_request_int_message(ts, tc, 0, 0))
        assert not cmd.done and upload.requested == set() and link.sent == []
        vehicle_says(mav.MAVLink_mission_request_int_message(255, 190, 0, 0))
        vehicle_says(mav.MAVLink_command_ack_message(176, 0, 0, 0, 255, 190))
        assert cmd.done and cmd.outcome.ok and upload.requested == {0} and len(link.sent) == 1
    finally:
        loop.close()
