<?xml version="1.0" encoding="UTF-8"?>
<!--
  A heterogeneous fleet: two fixed wings and two multirotors, six tasks.
  - fixed wings: a rectangle (spacing given) and a convex polygon whose lane
    spacing comes from the camera footprint (hfov 60 deg at 100 m, 60 % side
    overlap: 2*100*tan(30 deg)*0.4 = 46.2 m, less than twice a 15 m/s
    plane's turn radius, so alternate lanes are flown);
  - multirotors: two small surveys with tight spacing (20 m given; 12.6 m
    from a 70 deg camera at 30 m with 70 % overlap) and two hover
    inspections of a point.
  Everything lies within 800 m of HOME; each standby point is apart from
  the others. Fixed wings land through AF and TD; multirotors land in place.
  Objective: MiniMax (finish the last task as early as possible).
  Local metres, x east, y north, alt relative to HOME. Format: docs/mission-format.md
-->
<mission name="mixed">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="10"
            heartbeat_timeout="5" priority_weight="60" objective="minimax"/>

  <waypoints>
    <waypoint name="HOME" x="0"    y="0"    alt="0"/>
    <!-- standby points: fixed wings circle (60 m radius), multirotors hold -->
    <waypoint name="SBF1" x="-250" y="150"  alt="80"/>
    <waypoint name="SBF2" x="250"  y="120"  alt="100"/>
    <waypoint name="SBM1" x="-120" y="-120" alt="30"/>
    <waypoint name="SBM2" x="120"  y="-120" alt="40"/>
    <!-- fixed-wing rectangle -->
    <waypoint name="FA1"  x="-500" y="250"  alt="80"/>
    <waypoint name="FA2"  x="-180" y="580"  alt="80"/>
    <!-- fixed-wing polygon (counter-clockwise) -->
    <waypoint name="FP1"  x="180"  y="280"  alt="100"/>
    <waypoint name="FP2"  x="520"  y="320"  alt="100"/>
    <waypoint name="FP3"  x="540"  y="560"  alt="100"/>
    <waypoint name="FP4"  x="260"  y="620"  alt="100"/>
    <!-- multirotor rectangle -->
    <waypoint name="MA1"  x="-260" y="-420" alt="40"/>
    <waypoint name="MA2"  x="-140" y="-320" alt="40"/>
    <!-- multirotor triangle -->
    <waypoint name="MT1"  x="120"  y="-460" alt="30"/>
    <waypoint name="MT2"  x="260"  y="-440" alt="30"/>
    <waypoint name="MT3"  x="200"  y="-320" alt="30"/>
    <!-- points to inspect -->
    <waypoint name="MAST"  x="350"  y="-150" alt="25"/>
    <waypoint name="BRIDGE" x="-380" y="-160" alt="20"/>
    <!-- fixed-wing landing -->
    <waypoint name="AF"   x="-400" y="0"    alt="40"/>
    <waypoint name="TD"   x="-100" y="0"    alt="0"/>
  </waypoints>

  <fleet>
    <aircraft name="red"    sysid="1" type="fixedwing"  standby="SBF1" cruise_speed="15"
              color="red" capabilities="camera" endurance="1800"/>
    <aircraft name="blue"   sysid="2" type="fixedwing"  standby="SBF2" cruise_speed="15"
              color="blue" capabilities="camera"/>
    <aircraft name="green"  sysid="3" type="multirotor" standby="SBM1" cruise_speed="8"
              color="green" capabilities="camera" endurance="1200" reserve="0.25"/>
    <aircraft name="orange" sysid="4" type="multirotor" standby="SBM2" cruise_speed="8"
              color="orange" capabilities="camera zoom"/>
  </fleet>

  <landing approach="AF" touchdown="TD"/>

  <tasks>
    <survey name="fields" corner1="FA1" corner2="FA2" spacing="80" priority="1"
            aircraft_type="fixedwing"/>
    <survey name="forest" vertices="FP1 FP2 FP3 FP4" hfov="60" side_overlap="0.6" altitude="100"
            priority="1" aircraft_type="fixedwing" needs="camera"/>
    <survey name="yard" corner1="MA1" corner2="MA2" spacing="20" altitude="40" priority="2"
            aircraft_type="multirotor" needs="camera"/>
    <survey name="roof" vertices="MT1 MT2 MT3" hfov="70" side_overlap="0.7" altitude="30"
            priority="1" aircraft_type="multirotor"/>
    <inspect name="mast" point="MAST" duration="30" priority="3" needs="hover zoom"/>
    <inspect name="bridge" point="BRIDGE" duration="60" priority="1" aircraft_type="multirotor"
             needs="camera"/>
  </tasks>
</mission>
