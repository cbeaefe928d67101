"""The controller's landing tower (planner.runtime.landing) on a made-up
fleet, without sockets: the commands it sends for a clearance and a hold,
a clearance sent again when its DO_LAND_START fails, and a run that does
not end while a plane still waits for its turn."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUPLANE
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub
from .support import ROOT


def test_the_tower_clears_one_holds_the_other_and_sends_a_failed_clearance_again():
    async def scenario():
        mission = load_mission(ROOT / "missions" / "two-planes.xml")
        clock = MissionClock(1.0)
        hub = ScriptedHub(clock, {MAV.MAV_CMD_DO_LAND_START: 1})
        c = MissionController(mission, hub, clock, Timeline(), RunOptions(tcas=False))
        for ac in c.state.aircraft.values():
            ac.profile, ac.status, ac.launched = ARDUPLANE, AircraftStatus.ALIVE, True
            v = c.vehicle(ac)
            v.x, v.y, v.alt, v.position_time, v.seen, v.battery_remaining = 0.0, 0.0, 80.0, 0.0, 1e9, 90
            v.landed_state = MAV.MAV_LANDED_STATE_IN_AIR
        near, far = c.state.aircraft["near"], c.state.aircraft["far"]
        c.operator("land", "near")
        c.operator("land", "far")

        async def cycle():
            c.tower.cycle(c.now())
            for _ in range(5):
                await asyncio.sleep(0)

        def lands(sysid):
            return sum(1 for s, cmd, _ in hub.sent if s == sysid and cmd == MAV.MAV_CMD_DO_LAND_START)

        await cycle()
        assert lands(1) == 1 and lands(2) == 0          # near first (asked first), and its command failed
        holds = [(cmd, p[:2]) for s, cmd, p in hub.sent if s == 2]
        assert holds == [(MAV.MAV_CMD_DO_SET_MODE, (MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUPLANE.loiter_mode)),
                         (MAV.MAV_CMD_DO_CHANGE_ALTITUDE, (mission.cruise_altitude,
                                                           MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT))]
        assert far.holding and far.planned_altitude == mission.cruise_altitude and not far.landing
        assert not c._finished()                         # far still waits for its turn
        await cycle()
        assert lands(1) == 2 and lands(2) == 0 and near.landing   # sent again, accepted this time
        await cycle()
        assert lands(1) == 2 and lands(2) == 0          # near on its approach: far keeps holding
        c.vehicle(near).landed_state = MAV.MAV_LANDED_STATE_ON_GROUND
        await cycle()
        assert lands(2) == 1 and far.landing and not far.holding
        await cycle()
        assert not c.tower.pending
        for t in list(c._background):
            t.cancel()

    asyncio.run(scenario())
