"""The first allocation and a launch still under way (no sockets).

The soak, seed 500001 (25 % lossy link): the copter ac2 was seen circling
SB2 (ALIVE) while its launch was still retrying the start command whose
ACK was lost. The first allocation ran then with the plane ac1 alone idle;
t1 is for multirotors, so nobody got it, and the plan was marked as made
for that state. ac2's launch then ended, which is not a status change, so
the planner never looked again: both circled for the run's 900 s."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import parse_mission
from planner.profiles import ARDUCOPTER
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub

MISSION = b"""<?xml version="1.0" encoding="UTF-8"?>
<mission name="s500001">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB1" x="-250" y="-11" alt="80"/>
    <waypoint name="SB2" x="-130" y="-5" alt="30"/>
    <waypoint name="t1a" x="29" y="118" alt="40"/>
    <waypoint name="t1b" x="72" y="161" alt="40"/>
  </waypoints>
  <fleet>
    <aircraft name="ac1" sysid="1" type="fixedwing" standby="SB1" cruise_speed="15"/>
    <aircraft name="ac2" sysid="2" type="multirotor" standby="SB2" cruise_speed="8"/>
  </fleet>
  <tasks>
    <survey name="t1" corner1="t1a" corner2="t1b" spacing="25" altitude="40" priority="2"
            aircraft_type="multirotor"/>
  </tasks>
</mission>
"""


def _circling():
    """Both circling their standby points (ALIVE); ac2's launch still under way."""
    clock = MissionClock(1.0)
    c = MissionController(parse_mission(MISSION), ScriptedHub(clock), clock, Timeline(),
                          RunOptions(tcas=False))
    ac1, ac2 = c.state.aircraft["ac1"], c.state.aircraft["ac2"]
    ac2.profile = ARDUCOPTER
    for ac, (x, y, alt) in ((ac1, (-250.0, -11.0, 80.0)), (ac2, (-130.0, -5.0, 30.0))):
        v = c.vehicle(ac)
        v.x, v.y, v.alt, v.position_time, v.seen, v.heard = x, y, alt, 0.0, 0.0, 0.0
        ac.launched = True
        c.state.set_aircraft(0.0, ac, AircraftStatus.ALIVE, f"circling {ac.spec.standby}")
    ac2.launching = True
    return c, ac1, ac2


def test_the_first_allocation_waits_for_a_launch_still_under_way():
    """The paper starts once every aircraft circles its standby point: one
    whose launch exchange still runs is not there for the planner yet."""
    c, ac1, ac2 = _circling()
    assert ac1.idle and not ac2.idle
    assert not c._ready_to_allocate()
    ac2.launching = False
    assert c._ready_to_allocate()


def test_an_aircraft_idle_once_its_launch_ends_is_planned_for():
    """A plan made while an aircraft was launching (a relaunch, or the first
    one on the old code) is looked at again when that launch ends: an
    aircraft became idle, which no status change says."""
    c, ac1, ac2 = _circling()

    async def accepted(ac) -> bool:
        return True

    async def scenario() -> None:
        await c._allocate(0.0, "starting")           # as the old code did: ac1 alone idle
        c._started = True
        assert c.state.tasks["t1"].status.value == "UNALLOCATED"
        assert not c._ready_to_allocate()            # nothing changed since that plan
        c._launch_once = accepted                    # ac2's start finally acknowledged
        await c._launch(ac2)

    asyncio.run(scenario())
    assert ac2.idle
    assert c._ready_to_allocate()


def test_a_launch_accepted_but_never_seen_circling_is_counted_out():
    """Accepted, flying, but never on its loiter item (its own failsafe took
    it, say): UNSTARTED for ever kept the first allocation (and any
    departure its way holds) waiting until --max-duration. Counted out
    (DEAD) once STANDBY_GRACE past three times its flight there."""
    c, ac1, ac2 = _circling()
    ac2.launching = False
    ac2.status = AircraftStatus.UNSTARTED
    v2 = c.vehicle(ac2)
    v2.x, v2.y, v2.alt = 0.0, 0.0, 30.0                   # its takeoff over, above HOME
    v2.landed_state = MAV.MAV_LANDED_STATE_IN_AIR
    ac2.plan = c.builder.standby(ac2.spec, ac2.profile, takeoff=True)

    async def accepted(ac, txns) -> None:
        return None

    async def launch() -> None:
        c._commands = accepted                           # every command ACKed (the hub is scripted)
        c.upload = lambda ac, plan: _ok()
        assert await c._launch(ac2)

    asyncio.run(launch())
    assert ac2.status is AircraftStatus.UNSTARTED and ac2.launched
    c._watch_standby(100.0)
    assert ac2.status is AircraftStatus.UNSTARTED         # still on its way
    assert not c._ready_to_allocate()
    c._watch_standby(100.0 + 120.0 + 3 * 130.1 / 8)       # 130 m at 8 m/s, and the grace
    assert ac2.status is AircraftStatus.DEAD
    assert c._ready_to_allocate()                         # ac1 circling, ac2 counted out


async def _ok():
    from planner.link.mission_client import TransferOutcome, TransferResult
    return TransferOutcome(TransferResult.SUCCESS, "", None)
