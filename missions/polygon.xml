<?xml version="1.0" encoding="UTF-8"?>
<!--
  One convex polygon zone (a pentagon, 500 m by about 360 m), two fixed
  wings. The lanes run parallel to the polygon's minimum-width edge (here
  the south edge P1-P2, east-west) and are 60 m apart: less than twice the
  turn radius of a 15 m/s plane at the planner's bank limit, so the planner
  flies alternate lanes and every U-turn joins lanes at least 2R apart.
  "near" waits south of the zone and gets it; "far" is the backup.
  Local metres, x east, y north, alt relative to HOME. Format: docs/mission-format.md
-->
<mission name="polygon">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="10" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0"    y="0"    alt="0"/>
    <waypoint name="SB1"  x="-150" y="200"  alt="80"/>
    <waypoint name="SB2"  x="250"  y="-200" alt="100"/>
    <waypoint name="P1"   x="-300" y="350"  alt="80"/>
    <waypoint name="P2"   x="200"  y="350"  alt="80"/>
    <waypoint name="P3"   x="260"  y="560"  alt="80"/>
    <waypoint name="P4"   x="-20"  y="720"  alt="80"/>
    <waypoint name="P5"   x="-330" y="560"  alt="80"/>
    <waypoint name="AF"   x="-400" y="0"    alt="40"/>
    <waypoint name="TD"   x="-100" y="0"    alt="0"/>
  </waypoints>
  <fleet>
    <aircraft name="near" sysid="1" type="fixedwing" standby="SB1" cruise_speed="15" color="green"/>
    <aircraft name="far"  sysid="2" type="fixedwing" standby="SB2" cruise_speed="15" color="purple"/>
  </fleet>
  <landing approach="AF" touchdown="TD"/>
  <tasks>
    <survey name="pentagon" vertices="P1 P2 P3 P4 P5" spacing="60" priority="1"
            aircraft_type="fixedwing"/>
  </tasks>
</mission>
