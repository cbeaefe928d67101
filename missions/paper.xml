<?xml version="1.0" encoding="UTF-8"?>
<!--
  The seed paper's scenario (Truong, Hattenberger, Ronfle-Nadaud, INDIN 2013,
  sections IV and V): three fixed-wing aircraft, two surveillance sections
  S1-S2 and S2-S3, one standby point each, landing through AF and TD.
  Red and yellow wait nearer the zones than blue, so they get the two tasks
  and blue is the backup that replaces red when red dies. Yellow's climb-out
  towards STDBY2 crosses red's standby circle, so the planner's TCAS has a
  conflict to resolve during initialisation, as in the paper's Figure 5
  (red climbs, yellow descends).
  Local metres, x east, y north, alt relative to HOME. Format: docs/mission-format.md
-->
<mission name="paper">
  <!-- ENAC's Muret field -->
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="10"
            heartbeat_timeout="5" priority_weight="60"/>
  <tcas period="0.5" tau_ta="10" tau_ra="5" dmod="10" alim="15"/>

  <waypoints>
    <waypoint name="HOME"   x="0"    y="0"    alt="0"/>
    <waypoint name="STDBY1" x="0"    y="200"  alt="80"/>
    <waypoint name="STDBY2" x="150"  y="330"  alt="80"/>
    <waypoint name="STDBY3" x="0"    y="-300" alt="80"/>
    <waypoint name="S1"     x="-320" y="400"  alt="80"/>
    <waypoint name="S2"     x="0"    y="800"  alt="80"/>
    <waypoint name="S3"     x="320"  y="400"  alt="80"/>
    <waypoint name="AF"     x="-400" y="0"    alt="40"/>
    <waypoint name="TD"     x="-100" y="0"    alt="0"/>
  </waypoints>

  <fleet>
    <aircraft name="red"    sysid="1" type="fixedwing" standby="STDBY1" cruise_speed="15" color="red"/>
    <aircraft name="yellow" sysid="2" type="fixedwing" standby="STDBY2" cruise_speed="15" color="yellow"/>
    <aircraft name="blue"   sysid="3" type="fixedwing" standby="STDBY3" cruise_speed="15" color="blue"/>
  </fleet>

  <landing approach="AF" touchdown="TD"/>

  <tasks>
    <survey name="S1-S2" corner1="S1" corner2="S2" spacing="80" priority="1" aircraft_type="fixedwing"/>
    <survey name="S2-S3" corner1="S2" corner2="S3" spacing="80" priority="1" aircraft_type="fixedwing"/>
  </tasks>
</mission>
