"""A launch whose start command is never acknowledged (a lossy link) is
tried again, but not once the aircraft is seen circling its standby point:
then the command worked and only its acknowledgements were lost, and a
second standby upload would race the first task's upload and overwrite it
(the soak, seed 100013: the task's mission was accepted, then the retried
launch's standby mission, and the copter circled while the planner counted
it as working, until the run gave up). Nor is an aircraft given a task
while its launch is in flight."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.mission_client import TransferOutcome, TransferResult
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUCOPTER
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub
from .support import ROOT


def _airborne_copter_whose_mode_change_is_never_acknowledged():
    mission = load_mission(ROOT / "missions" / "two-copters.xml")
    clock = MissionClock(50.0)
    hub = ScriptedHub(clock, failures={MAV.MAV_CMD_DO_SET_MODE: 1000})
    c = MissionController(mission, hub, clock, Timeline(), RunOptions(tcas=False))
    ac = next(iter(c.state.aircraft.values()))
    ac.profile, ac.status = ARDUCOPTER, AircraftStatus.UNSTARTED
    v = c.vehicle(ac)
    v.alt, v.landed_state = 30.0, MAV.MAV_LANDED_STATE_IN_AIR
    uploads: list[tuple[str, bool]] = []        # (aircraft, idle while its upload ran)

    async def accepted(a, plan):
        uploads.append((a.name, a.idle))
        return TransferOutcome(TransferResult.SUCCESS, "accepted")
    c.upload = accepted
    return c, ac, uploads


def test_a_launch_is_not_retried_once_the_aircraft_circles_its_standby_point():
    async def scenario():
        c, ac, uploads = _airborne_copter_whose_mode_change_is_never_acknowledged()
        launch = asyncio.get_running_loop().create_task(c._launch_with_retries(ac))
        while len(uploads) < 1:
            await asyncio.sleep(0.001)
        # the vehicle took AUTO (only the ACKs were lost) and is seen circling
        c.state.set_aircraft(c.now(), ac, AircraftStatus.ALIVE, "circling")
        await asyncio.wait_for(launch, timeout=30)
        return ac, uploads

    ac, uploads = asyncio.run(scenario())
    assert len(uploads) == 1, f"the standby mission was uploaded {len(uploads)} times"
    assert ac.status is AircraftStatus.ALIVE


def test_without_seeing_it_circle_the_launch_is_retried_and_the_aircraft_counted_out():
    """The control: the same failing command, nobody sees the aircraft at
    its standby point: every attempt uploads again, then it is DEAD."""
    async def scenario():
        c, ac, uploads = _airborne_copter_whose_mode_change_is_never_acknowledged()
        await asyncio.wait_for(c._launch_with_retries(ac), timeout=60)
        return ac, uploads

    ac, uploads = asyncio.run(scenario())
    assert len(uploads) > 1
    assert ac.status is AircraftStatus.DEAD


def test_an_aircraft_is_not_idle_while_its_launch_is_in_flight():
    async def scenario():
        c, ac, uploads = _airborne_copter_whose_mode_change_is_never_acknowledged()
        c.state.set_aircraft(c.now(), ac, AircraftStatus.ALIVE, "circling")   # seen there early
        ok = await asyncio.wait_for(c._launch(ac), timeout=30)
        return ok, ac, uploads

    ok, ac, uploads = asyncio.run(scenario())
    assert ok is False and uploads == [(ac.name, False)]
    assert ac.idle      # once the launch has ended


class _TakeoffAckLost(ScriptedHub):
    """The copter takes off on NAV_TAKEOFF but its ACK is lost, and the
    resend is refused (ArduCopter: no second takeoff once flying)."""

    def __init__(self, clock, vehicle) -> None:
        super().__init__(clock)
        self.vehicle = vehicle

    async def run(self, txn):
        if txn.command == MAV.MAV_CMD_NAV_TAKEOFF:
            self.sent.append((txn.target_system, txn.command, tuple(txn.params)))
            self.vehicle.base_mode |= MAV.MAV_MODE_FLAG_SAFETY_ARMED
            self.vehicle.alt = 3.0
            self.vehicle.landed_state = MAV.MAV_LANDED_STATE_TAKEOFF
            from planner.link.command_client import CommandOutcome, CommandResult
            return CommandOutcome(txn.command, CommandResult.FAILED, 2)
        return await super().run(txn)


def test_a_copter_whose_takeoff_ack_was_lost_is_watched_while_it_climbs():
    """The soak, seed 100095: a copter's NAV_TAKEOFF 'failed' (it was
    climbing, the ACK lost), and the copter was relaunched in the air; until
    that relaunch's start it was not counted as launched, so TCAS did not
    see it (nor did departures): its first advisory came late, under a
    copter circling its standby point. Once airborne it is launched."""
    mission = load_mission(ROOT / "missions" / "two-copters.xml")
    clock = MissionClock(50.0)
    ac_name = next(iter(mission.aircraft)).name
    c = MissionController(mission, ScriptedHub(clock), clock, Timeline(), RunOptions(tcas=False))
    ac = c.state.aircraft[ac_name]
    ac.profile, ac.status = ARDUCOPTER, AircraftStatus.UNSTARTED
    v = c.vehicle(ac)
    v.landed_state = MAV.MAV_LANDED_STATE_ON_GROUND
    c.hub = _TakeoffAckLost(clock, v)

    async def accepted(a, plan):
        return TransferOutcome(TransferResult.SUCCESS, "accepted")
    c.upload = accepted

    async def scenario():
        return await asyncio.wait_for(c._launch(ac), timeout=30)

    assert asyncio.run(scenario()) is False
    assert v.airborne and ac.launched, "climbing, but not watched"
