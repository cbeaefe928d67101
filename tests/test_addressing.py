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


def test_a_second_sender_of_a_live_vehicles_sysid_is_ignored():
    """Two senders claiming sysid 1 (another fleet's vehicle on a port the
    kernel handed out twice, a misconfigured vehicle): the one heard first
    keeps the route while it is live, the other's frames (telemetry,
    mission requests) reach neither the transactions nor the tlog. Before,
    the route followed the latest heartbeat and an upload's items went
    half to each (soak seed 100055). A vehicle that really moved takes the
    route over once its old address has been silent for ROUTE_HOLD."""
    from planner.link.hub import ROUTE_HOLD

    class Clock:
        t = 0.0

        def now(self) -> float:
            return self.t

    loop = asyncio.new_event_loop()
    try:
        clock = Clock()
        hub = Hub(MissionClock(1.0))
        hub.clock = clock

        class Addressed(RecordingTransport):
            def send(self, data, address):
                super().send(data, address)
                self.to.append(address)
        link = Addressed()
        link.to = []
        real, impostor = ("127.0.0.1", 40001), ("127.0.0.1", 40002)
        upload = MissionUpload(1, 1, [MissionItem(16), MissionItem(16)])
        hub._track(upload, loop.create_future())
        upload.start(0.0)
        seen = []
        hub.subscribe(seen.append)

        def says(msg, address, compid=1):
            hub._on_datagram(link, pack(msg, (1, compid)), address)

        beat = mav.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)
        says(beat, real)
        for t in (0.5, 1.0, 1.5, 2.0):
            clock.t = t
            says(beat, impostor)
            says(mav.MAVLink_mission_request_int_message(255, 190, 0, 0), impostor)
            says(mav.MAVLink_param_value_message(b"X", 1, 9, 1, 0), impostor, compid=191)
        assert hub.routes[1].address == real
        assert upload.requested == set() and link.sent == []
        assert [m.get_type() for m in seen] == ["HEARTBEAT"] and hub.sysid_conflicts == 12
        says(mav.MAVLink_mission_request_int_message(255, 190, 0, 0), real)     # still obeyed
        assert upload.requested == {0} and link.to == [real]
        clock.t += ROUTE_HOLD + 0.1          # the first one silent since: it has moved
        says(beat, impostor)
        assert hub.routes[1].address == impostor
        clock.t += 0.5
        says(mav.MAVLink_mission_request_int_message(255, 190, 1, 0), real)     # the old address now
        assert upload.requested == {0}
    finally:
        loop.close()
