<?xml version="1.0" encoding="UTF-8"?>
<!-- A small scenario for tests: two multirotors, one survey zone. -->
<mission name="two-copters">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="40" loiter_radius="10" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0"    y="0"    alt="0"/>
    <waypoint name="SB1"  x="-60" y="60"  alt="40"/>
    <waypoint name="SB2"  x="80"  y="-80" alt="40"/>
    <waypoint name="Z1"   x="-100" y="100"  alt="40"/>
    <waypoint name="Z2"   x="-40"  y="200"  alt="40"/>
  </waypoints>
  <fleet>
    <aircraft name="c1" sysid="1" type="multirotor" standby="SB1" cruise_speed="8"/>
    <aircraft name="c2" sysid="2" type="multirotor" standby="SB2" cruise_speed="8"/>
  </fleet>
  <tasks>
    <survey name="zone" corner1="Z1" corner2="Z2" spacing="20" priority="1" aircraft_type="multirotor"/>
  </tasks>
</mission>
