"""The controller's departure rule on the state it reads from telemetry
(no sockets): who is departing, and what a lost-link aircraft keeps. The
geometry is the soak's seed 100168 (tests/test_departure_e2e.py flies it)."""
from __future__ import annotations

import pytest

from planner.clock import MissionClock
from planner.errors import MissionFileError
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import parse_mission
from planner.profiles import ARDUCOPTER
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub

MISSION = b"""<?xml version="1.0" encoding="UTF-8"?>
<mission name="crossing">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="40" loiter_radius="10" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB1" x="125" y="37" alt="30"/>
    <waypoint name="SB2" x="-125" y="-37" alt="38"/>
    <waypoint name="P" x="125" y="90" alt="30"/>
  </waypoints>
  <fleet>
    <aircraft name="c1" sysid="1" type="multirotor" standby="SB1" cruise_speed="8"/>
    <aircraft name="c2" sysid="2" type="multirotor" standby="SB2" cruise_speed="8"/>
  </fleet>
  <tasks>
    <inspect name="look" point="P" duration="3" priority="1"/>
  </tasks>
</mission>
"""


def _field():
    """c1 just off the ground at (0, 0), launched; c2 parked at (30, 0),
    exactly 3 x DMOD away, its way to SB2 crossing c1's to SB1."""
    clock = MissionClock(1.0)
    c = MissionController(parse_mission(MISSION), ScriptedHub(clock), clock, Timeline(),
                          RunOptions(tcas=False))
    c1, c2 = c.state.aircraft["c1"], c.state.aircraft["c2"]
    for ac, x in ((c1, 0.0), (c2, 30.0)):
        ac.profile = ARDUCOPTER
        v = c.vehicle(ac)
        v.x, v.y, v.alt, v.position_time, v.seen, v.heard = x, 0.0, 0.0, 0.0, 0.0, 0.0
        v.landed_state = MAV.MAV_LANDED_STATE_ON_GROUND
    c1.launched = True
    v1 = c.vehicle(c1)
    v1.alt, v1.landed_state = 5.0, MAV.MAV_LANDED_STATE_TAKEOFF
    return c, c1, c2


def test_a_departure_crossing_one_under_way_waits_until_it_circles():
    c, c1, c2 = _field()
    assert c._first_clear([c2]) is None          # before: cleared (nobody within 30 m)
    assert c._blocking(c2, []) == ["c1"]
    v1 = c.vehicle(c1)
    v1.x, v1.y, v1.alt, v1.landed_state = 40.0, 12.0, 36.0, MAV.MAV_LANDED_STATE_IN_AIR
    assert c._first_clear([c2]) is None          # on its leg, still to pass over c2's way
    v1.x, v1.y, v1.alt = 125.0, 37.0, 30.0
    c1.status = AircraftStatus.ALIVE             # seen circling SB1: its departure is over
    assert c._first_clear([c2]) is c2


def test_alive_is_not_there_yet():
    """Seed 300027: ALIVE ("circling SB1") as soon as its mission reaches the
    loiter item, within 2.5 loiter radii, while still flying there from its
    spot: departing until it is at its standby point."""
    c, c1, c2 = _field()
    c1.status = AircraftStatus.ALIVE
    v1 = c.vehicle(c1)
    v1.x, v1.y, v1.alt, v1.landed_state = -5.0, 0.0, 38.0, MAV.MAV_LANDED_STATE_IN_AIR
    assert c._first_clear([c2]) is None          # 35 m from c2's spot, its way over it
    v1.x, v1.y, v1.alt = 110.0, 33.0, 30.0      # 16 m from SB1
    assert c._first_clear([c2]) is c2


def test_a_later_aircraft_does_not_go_ahead_of_one_whose_way_it_would_cross():
    """Launch order c1, c2, both on the ground: c2 may not go first while
    c1 waits, or c1 would then wait for c2."""
    c, c1, c2 = _field()
    c1.launched = False
    v1 = c.vehicle(c1)
    v1.alt, v1.landed_state = 0.0, MAV.MAV_LANDED_STATE_ON_GROUND
    assert c._first_clear([c1, c2]) is c1
    assert c._blocking(c2, [c1]) == ["c1"]


def test_a_departing_aircraft_lost_in_flight_keeps_its_airspace_until_heard():
    """Last heard 40 m from c2's spot: it may have flown a heartbeat
    timeout's flight (8 m/s x 5 s) since, and on along its way."""
    c, c1, c2 = _field()
    v1 = c.vehicle(c1)
    v1.x, v1.y, v1.alt, v1.landed_state = 70.0, 0.0, 38.0, MAV.MAV_LANDED_STATE_IN_AIR
    c._declare_dead(0.0, c1, "no heartbeat (nor any message) for 5.1 s")
    c.clock.now = lambda: 20.0                   # unheard since 0
    assert c._first_clear([c2]) is None
    v1.seen = 19.0                               # heard again, DEAD, in the air: traffic TCAS sees
    v1.x, v1.y = 125.0, 37.0
    assert c._first_clear([c2]) is c2


def test_free_departures_are_not_held_and_a_bad_value_is_refused_with_its_line():
    """settings departures="free" (the TCAS encounter runs: their departures
    meet by design) launches in order whatever the ways; any other word
    than separated/free is the file's error, at its line."""
    c, c1, c2 = _field()
    assert c._first_clear([c2]) is None
    free = MISSION.replace(b'heartbeat_timeout="5"/>', b'heartbeat_timeout="5" departures="free"/>')
    assert parse_mission(free).separated_departures is False
    assert parse_mission(MISSION).separated_departures is True
    c.mission = parse_mission(free)
    assert c._first_clear([c2]) is c2
    with pytest.raises(MissionFileError) as err:
        parse_mission(MISSION.replace(b'heartbeat_timeout="5"/>', b'heartbeat_timeout="5" departures="any"/>'),
                      "crossing.xml")
    assert "crossing.xml:4:" in str(err.value) and "departures" in str(err.value)
