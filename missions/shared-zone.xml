<?xml version="1.0" encoding="UTF-8"?>
<!--
  A zone shared between aircraft (beyond the paper): three fixed wings, a
  small zone and a large one that up to two aircraft may split
  (max_aircraft="2"). Each task gets one aircraft; the third, left over,
  takes a strip of the large zone because that finishes it sooner.
  Local metres, x east, y north, alt relative to HOME. Format: docs/mission-format.md
-->
<mission name="shared-zone">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="10" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0"    y="0"    alt="0"/>
    <waypoint name="SB1"  x="-250" y="250"  alt="80"/>
    <waypoint name="SB2"  x="250"  y="250"  alt="90"/>
    <waypoint name="SB3"  x="0"    y="-250" alt="100"/>
    <waypoint name="A1"   x="-500" y="400"  alt="80"/>
    <waypoint name="A2"   x="100"  y="1000" alt="80"/>
    <waypoint name="B1"   x="300"  y="500"  alt="80"/>
    <waypoint name="B2"   x="500"  y="700"  alt="80"/>
    <waypoint name="AF"   x="-400" y="0"    alt="40"/>
    <waypoint name="TD"   x="-100" y="0"    alt="0"/>
  </waypoints>
  <fleet>
    <aircraft name="red"   sysid="1" type="fixedwing" standby="SB1" cruise_speed="15" color="red"/>
    <aircraft name="green" sysid="2" type="fixedwing" standby="SB2" cruise_speed="15" color="green"/>
    <aircraft name="blue"  sysid="3" type="fixedwing" standby="SB3" cruise_speed="15" color="blue"/>
  </fleet>
  <landing approach="AF" touchdown="TD"/>
  <tasks>
    <survey name="large" corner1="A1" corner2="A2" spacing="75" priority="1"
            aircraft_type="fixedwing" max_aircraft="2"/>
    <survey name="small" corner1="B1" corner2="B2" spacing="100" priority="1"
            aircraft_type="fixedwing"/>
  </tasks>
</mission>
