<?xml version="1.0" encoding="UTF-8"?>
<mission name="minimal">
  <home lat="43.46223" lon="1.27289" alt="185"/> <tcas alim="15" zthr="10" hmd="5" reversal_cycles="2.5" clear_cycles="0"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="STDBY1" x="-200" y="120" alt="80"/>
    <waypoint name="STDBY2" x="200" y="120" alt="80"/>
    <waypoint name="S1" x="-320" y="300" alt="80"/>
    <waypoint name="S2" x="0" y="700" alt="80"/>
  </waypoints>
  <fleet>
    <aircraft name="red" sysid="1" type="fixedwing" standby="STDBY1" cruise_speed="15"/>
    <aircraft name="yellow" sysid="2" type="fixedwing" standby="STDBY2" cruise_speed="15"/>
  </fleet>
  <tasks>
    <survey name="S1-S2" corner1="S1" corner2="S2" spacing="80" priority="1" aircraft_type="fixedwing"/>
  </tasks>
</mission>
