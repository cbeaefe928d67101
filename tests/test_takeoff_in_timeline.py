"""A launch's takeoff is in the timeline even when the vehicle reports it
before the planner has the launch command's ACK (controller and a scripted
hub, no sockets).

CI, test_departure_e2e: the copter's EXTENDED_SYS_STATE saying TAKEOFF
came in before the planner was through its launch commands. Landed-state
changes were written only for launched aircraft, so that one was not; by
the time it was launched the vehicle was in the air and the run's timeline
never said it had taken off."""
from __future__ import annotations

import asyncio

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.hub import Hub
from planner.link.command_client import CommandOutcome, CommandResult
from planner.link.mission_client import MissionUpload, TransferOutcome, TransferResult
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus

from .scripted_hub import paper_fleet_circling

ARMED = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED


def _from(sysid: int, msg):
    """`msg` as the planner receives it from `sysid`'s autopilot."""
    link = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return link.decode(bytearray(msg.pack(link)))


class EagerVehicleHub(Hub):
    """Accepts every upload and command; when it arms, the vehicle says it
    is armed and taking off before its ACK gets back."""

    controller = None

    async def run(self, txn):
        if isinstance(txn, MissionUpload):
            return TransferOutcome(TransferResult.SUCCESS, items=tuple(txn.items))
        if txn.command == MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            sysid, on_message = txn.target_system, self.controller.telemetry.on_message
            on_message(_from(sysid, mav.MAVLink_heartbeat_message(
                MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, ARMED, 10, MAV.MAV_STATE_ACTIVE, 3)))
            on_message(_from(sysid, mav.MAVLink_extended_sys_state_message(0, MAV.MAV_LANDED_STATE_TAKEOFF)))
        return CommandOutcome(txn.command, CommandResult.ACCEPTED, 1)


def test_a_takeoff_reported_before_the_launch_ack_is_in_the_timeline():
    async def scenario():
        c = paper_fleet_circling(EagerVehicleHub, 100.0, 60.0)
        c.hub.controller = c
        ac = next(iter(c.state.aircraft.values()))
        ac.status, ac.launched = AircraftStatus.UNSTARTED, False   # parked, disarmed
        v = c.vehicle(ac)
        v.alt, v.base_mode, v.landed_state = 0.0, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV.MAV_LANDED_STATE_ON_GROUND
        c._flying[ac.name] = (v.landed_state, v.armed)
        assert await c._launch(ac)
        return c, ac

    c, ac = asyncio.run(scenario())
    assert ac.launched
    texts = [e.text for e in c.timeline.of_kind("vehicle") if e.subject == ac.name]
    assert any(t.startswith("takeoff") for t in texts), texts
