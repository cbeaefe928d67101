"""A multirotor climbing out in GUIDED is not sent on to its mission (AUTO)
while TCAS holds it under a resolution advisory: AUTO would take it back to
the mission's altitude through the traffic it was told to avoid (the soak,
seed 100024: 8.2 m and 3.0 m between two copters)."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUCOPTER
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.missions import TAKEOFF_ALTITUDE, PlannedMission
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub
from .support import ROOT


def _climbed_copter_under_advisory():
    """A controller whose first copter has climbed out, and the set of
    sysids TCAS holds under an advisory (that copter's, until cleared)."""
    mission = load_mission(ROOT / "missions" / "two-copters.xml")
    clock = MissionClock(20.0)
    hub = ScriptedHub(clock)
    c = MissionController(mission, hub, clock, Timeline(), RunOptions(tcas=False))
    ac = next(iter(c.state.aircraft.values()))
    ac.profile, ac.status, ac.launched = ARDUCOPTER, AircraftStatus.UNSTARTED, True
    v = c.vehicle(ac)
    v.alt, v.landed_state = TAKEOFF_ALTITUDE, MAV.MAV_LANDED_STATE_IN_AIR
    advisory = {ac.spec.sysid}
    c.in_resolution = lambda sysid: sysid in advisory
    return c, hub, ac, advisory


def test_the_mission_starts_only_once_the_advisory_is_over():
    async def scenario():
        c, hub, ac, advisory = _climbed_copter_under_advisory()
        start = asyncio.get_running_loop().create_task(
            c._climb_then_start(ac, PlannedMission(items=(), loiter_seq=1)))
        await c.clock.sleep(3.0)
        assert not start.done() and hub.sent == []      # held while the advisory lasts
        advisory.clear()
        assert await asyncio.wait_for(start, timeout=30) is None
        assert [cmd for _, cmd, _ in hub.sent] == [MAV.MAV_CMD_DO_SET_MISSION_CURRENT, MAV.MAV_CMD_DO_SET_MODE]

    asyncio.run(scenario())



def test_an_airborne_relaunch_waits_for_the_advisory_too():
    """A launch retried in the air (its first mission upload failed after
    take-off) or a revived aircraft still flying starts its mission
    directly: not while an advisory holds it either."""
    async def scenario():
        c, hub, ac, advisory = _climbed_copter_under_advisory()

        async def accepted(ac, plan):
            from planner.link.mission_client import TransferOutcome, TransferResult
            return TransferOutcome(TransferResult.SUCCESS, "accepted")
        c.upload = accepted
        launch = asyncio.get_running_loop().create_task(c._launch(ac))
        await c.clock.sleep(3.0)
        assert not launch.done() and hub.sent == []
        advisory.clear()
        assert await asyncio.wait_for(launch, timeout=30) is True
        assert [cmd for _, cmd, _ in hub.sent] == [MAV.MAV_CMD_DO_SET_MISSION_CURRENT, MAV.MAV_CMD_DO_SET_MODE]

    asyncio.run(scenario())
