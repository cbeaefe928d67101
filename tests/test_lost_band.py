"""A silent aircraft keeps every altitude it may be at, not only the last
it reported: from there to the altitudes its mission and its advisory were
taking it to (soak seed 100197: one lost at 55 m in its climb to its task's
80 m; the aircraft that took its task over, sent 2 x ALIM above 55 m, met it
6.3 m apart at 85 m). On the controller's state, no sockets."""
from __future__ import annotations

import asyncio

from planner.clock import MissionClock
from planner.link.mission_client import TransferOutcome, TransferResult
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import parse_mission
from planner.profiles import ARDUPLANE
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.lost_link import deconflicted_altitude, lost_band
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub

SEP = 30.0
MISSION = b"""<?xml version="1.0" encoding="UTF-8"?>
<mission name="band">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB1" x="240" y="69" alt="80"/>
    <waypoint name="SB3" x="-240" y="-69" alt="95"/>
    <waypoint name="t5a" x="137" y="133" alt="80"/>
    <waypoint name="t5b" x="281" y="317" alt="80"/>
    <waypoint name="t4a" x="100" y="100" alt="80"/>
    <waypoint name="t4b" x="300" y="260" alt="80"/>
  </waypoints>
  <fleet>
    <aircraft name="ac1" sysid="1" type="fixedwing" standby="SB1" cruise_speed="15"/>
    <aircraft name="ac3" sysid="3" type="fixedwing" standby="SB3" cruise_speed="15"/>
  </fleet>
  <tasks>
    <survey name="t5" corner1="t5a" corner2="t5b" spacing="80" priority="2" aircraft_type="fixedwing"/>
    <survey name="t4" corner1="t4a" corner2="t4b" spacing="80" priority="2" aircraft_type="fixedwing"/>
  </tasks>
</mission>
"""


def test_a_band_keeps_separation_from_both_its_ends():
    assert deconflicted_altitude(80.0, [(55.0, 80.0)], SEP, 20.0, 150.0, may_descend=False) == 110.0
    assert deconflicted_altitude(80.0, [55.0], SEP, 20.0, 150.0, may_descend=False) == 85.0   # the old rule
    assert deconflicted_altitude(40.0, [(55.0, 80.0)], SEP, 20.0, 150.0, may_descend=True) == 110.0
    assert deconflicted_altitude(120.0, [(55.0, 80.0)], SEP, 20.0, 150.0, may_descend=True) == 120.0
    assert deconflicted_altitude(130.0, [(55.0, 130.0)], SEP, 20.0, 150.0, may_descend=True) == 25.0
    assert deconflicted_altitude(130.0, [(45.0, 130.0)], SEP, 20.0, 150.0, may_descend=True) is None
    assert lost_band(55.0, [80.0, 95.0, float("nan")]) == (55.0, 95.0)
    assert lost_band(90.0, []) == (90.0, 90.0)


def _lost_in_its_climb():
    """ac1 flying t5 planned at 80 m, last heard at 55 m climbing, silent
    for longer than the heartbeat timeout; ac3 circling SB3."""
    clock = MissionClock(1.0)
    c = MissionController(parse_mission(MISSION), ScriptedHub(clock), clock, Timeline(),
                          RunOptions(tcas=False))
    ac1, ac3 = c.state.aircraft["ac1"], c.state.aircraft["ac3"]
    task = c.state.tasks["t5"]
    c._lanes(task, (240.0, 69.0), 15.0)
    for ac, (x, y, alt) in ((ac1, (180.0, 140.0, 55.0)), (ac3, (-240.0, -9.0, 95.0))):
        ac.profile, ac.launched = ARDUPLANE, True
        v = c.vehicle(ac)
        v.x, v.y, v.alt, v.position_time, v.seen, v.heard = x, y, alt, c.now(), c.now(), c.now()
        v.landed_state = MAV.MAV_LANDED_STATE_IN_AIR
    ac1.plan = c.builder.survey(ac1.spec, ARDUPLANE, task.lanes, 0, 80.0)
    ac1.planned_altitude, ac1.task, ac1.status = 80.0, "t5", AircraftStatus.WORKING
    task.aircraft, task.flown_by = "ac1", ["ac1"]
    c.vehicle(ac1).mission_seq = ac1.plan.first_seq
    ac3.status = AircraftStatus.ALIVE
    for ac in (ac1, ac3):
        c.vehicle(ac).seen = c.now() - 6.0    # ac3 is heard again just below
    c.vehicle(ac3).seen = c.now()
    c._watch_health(c.now())
    return c, ac1, ac3, task


def test_the_takeover_of_a_task_lost_in_its_climb_flies_clear_of_its_whole_climb():
    c, ac1, ac3, task = _lost_in_its_climb()
    assert ac1.status is AircraftStatus.DEAD and ac1.death_band == (55.0, 80.0)
    alt = c._clear_altitude(ac3, task)
    assert alt >= 80.0 + SEP, alt           # 85 m (55 + 30) before
    assert any("bound for 55-80 m" in e.text for e in c.timeline.events), [e.text for e in c.timeline.events]


def test_a_departure_keeps_clear_of_its_whole_climb():
    c, ac1, _, _ = _lost_in_its_climb()
    lost = c._traffic()["ac1"]
    assert lost.reserved and (lost.airspace[0].lo, lost.airspace[0].hi) == (55.0, 80.0)


def _working_beside(ac3_altitude: float, where: tuple[float, float]):
    """ac1 as above; ac3 already flying t4 (over the same ground when
    `where` is there) at `ac3_altitude`, its start done."""
    c, ac1, ac3, _ = _lost_in_its_climb()
    t4 = c.state.tasks["t4"]
    c._lanes(t4, where, 15.0)
    v3 = c.vehicle(ac3)
    v3.x, v3.y = where
    ac3.plan = c.builder.survey(ac3.spec, ARDUPLANE, t4.lanes, 0, ac3_altitude)
    ac3.planned_altitude, ac3.task, ac3.status = ac3_altitude, "t4", AircraftStatus.WORKING
    t4.aircraft, t4.flown_by, t4.next_lane = "ac3", ["ac3"], 1
    c._started_at["ac3"] = c.now()
    uploads = []

    async def upload(ac, plan):
        uploads.append((ac.name, plan))
        return TransferOutcome(TransferResult.SUCCESS)
    c.upload = upload
    return c, ac3, uploads


def test_one_already_working_where_the_lost_one_flies_moves_clear_of_it():
    c, ac3, uploads = _working_beside(80.0, (150.0, 150.0))
    assert c._airspace_holders(c.now()) == {"ac1"}
    asyncio.run(c._keep_tasks_clear(c.now()))
    assert [name for name, _ in uploads] == ["ac3"]
    plan = uploads[0][1]
    assert plan.altitude >= 110.0 and ac3.planned_altitude == plan.altitude
    assert plan.lane_end_seq and min(plan.lane_end_seq.values()) == 1      # from the first lane not flown
    assert [sysid for sysid, _, _ in c.hub.sent] and all(sysid == 3 for sysid, _, _ in c.hub.sent)
    assert "ac3" in c._started_at


def test_one_clear_of_the_lost_ones_altitudes_or_far_from_it_stays_as_it_is():
    for band, lost_at in (((115.0, 130.0), (180.0, 140.0)), ((55.0, 80.0), (-900.0, -900.0))):
        c, ac3, uploads = _working_beside(80.0, (150.0, 150.0))
        ac1 = c.state.aircraft["ac1"]
        ac1.death, ac1.death_band = (*lost_at, band[0]), band    # far: 1 km and more from t4's lanes
        asyncio.run(c._keep_tasks_clear(c.now()))
        assert uploads == [] and ac3.planned_altitude == 80.0, (band, lost_at)


def test_one_raised_for_a_lost_one_comes_back_down_once_it_is_heard_again():
    c, ac3, uploads = _working_beside(80.0, (150.0, 150.0))
    asyncio.run(c._keep_tasks_clear(c.now()))
    assert ac3.planned_altitude >= 110.0
    c.vehicle(c.state.aircraft["ac1"]).seen = c.now()    # heard again: TCAS sees it,
    c.state.aircraft["ac1"].reviving = True              # and _watch_health sends it back to standby
    assert c._airspace_holders(c.now()) == frozenset()
    asyncio.run(c._keep_tasks_clear(c.now()))
    assert [plan.altitude for _, plan in uploads] == [uploads[0][1].altitude, 80.0]
    assert ac3.planned_altitude == 80.0
    assert any("nothing in its way" in e.text for e in c.timeline.events)


def test_a_lost_ones_airspace_is_held_until_its_battery_must_have_run_out():
    c, ac1, _, _ = _lost_in_its_climb()
    v1 = c.vehicle(ac1)
    # full_endurance x the charge (unknown: full), from when it was last heard
    assert ac1.aloft_until == v1.seen + ac1.spec.full_endurance
    assert "ac1" in c._traffic() and c._airspace_holders(c.now()) == {"ac1"}
    ac1.aloft_until = c.now() - 1.0
    assert "ac1" not in c._traffic() and c._airspace_holders(c.now()) == frozenset()


def test_one_raised_over_a_column_still_coming_down_is_not_moved_down_step_by_step():
    """Soak seed 100035: raised to 48 m over a copter coming down from 18 m,
    moved again ("48 m, not 48 m") when another aircraft's death was looked
    at, the column by then a little lower. Only the task's own level brings
    it back down."""
    c, ac3, uploads = _working_beside(80.0, (150.0, 150.0))
    asyncio.run(c._keep_tasks_clear(c.now()))
    raised = ac3.planned_altitude
    assert raised >= 110.0 and len(uploads) == 1
    ac1 = c.state.aircraft["ac1"]
    ac1.death_band = (ac1.death_band[0] - 2.0, ac1.death_band[1] - 2.0)   # a little lower now
    asyncio.run(c._keep_tasks_clear(c.now()))
    assert len(uploads) == 1 and ac3.planned_altitude == raised
