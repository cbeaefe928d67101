<?xml version="1.0" encoding="UTF-8"?>
<!--
  A small scenario for tests: two fixed-wing aircraft, one survey zone.
  "near" waits next to the zone and gets it; "far" is the backup.
-->
<mission name="two-planes">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="10" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0"    y="0"    alt="0"/>
    <waypoint name="SB1"  x="-150" y="250"  alt="80"/>
    <waypoint name="SB2"  x="250"  y="-200" alt="100"/>
    <waypoint name="Z1"   x="-250" y="400"  alt="80"/>
    <waypoint name="Z2"   x="-90"  y="800"  alt="80"/>
    <waypoint name="AF"   x="-400" y="0"    alt="40"/>
    <waypoint name="TD"   x="-100" y="0"    alt="0"/>
  </waypoints>
  <fleet>
    <aircraft name="near" sysid="1" type="fixedwing" standby="SB1" cruise_speed="15" color="green"/>
    <aircraft name="far"  sysid="2" type="fixedwing" standby="SB2" cruise_speed="15" color="purple"/>
  </fleet>
  <landing approach="AF" touchdown="TD"/>
  <tasks>
    <survey name="zone" corner1="Z1" corner2="Z2" spacing="80" priority="1" aircraft_type="fixedwing"/>
  </tasks>
</mission>
