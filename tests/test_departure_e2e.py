"""Departures kept apart by their paths, end to end (`python -m sitl` and
`python -m planner` over UDP): the soak's seed 100168. Two copters parked
exactly 3 x DMOD (30 m) apart, each one's way to its standby point passing
over the other's spot, at standby altitudes 8 m apart (less than ALIM).
Before, the second was cleared to take off as soon as the first had left
the ground (nobody within 30 m of its spot) and climbed, deaf to TCAS in its
GUIDED takeoff, through the first one's level as it came over: 8.7 m and
2.2 m apart. Now it waits until the first has flown past its way."""
from __future__ import annotations

from planner.departures import path_distance
from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission

from .support import soak_module, free_udp_port, run_planner, start_fleet

SPEEDUP = 10

soak = soak_module()

MISSION = """<?xml version="1.0" encoding="UTF-8"?>
<mission name="crossing-departures">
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


def test_a_departure_waits_until_the_one_crossing_its_way_has_passed(processes, tmp_path):
    path = tmp_path / "crossing-departures.xml"
    path.write_text(MISSION)
    mission = load_mission(path)
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--spacing", "30")   # c1 at (0, 0), c2 at (30, 0)
    rc, out, summary = run_planner(processes, str(path), port, SPEEDUP, tmp_path / "out", timeout=240)
    assert summary is not None, out[-3000:]
    assert rc == 0 and summary["finished"] == "all tasks done", (summary["finished"], out[-3000:])
    events = summary["timeline"]
    took_off = [e["time"] for e in events if e["subject"] == "c2" and e["kind"] == "vehicle"
                and e["text"].startswith("takeoff")]
    assert took_off, out[-3000:]
    h = mission.home
    stamped, _ = soak.tlog_tracks(tmp_path / "out" / "crossing-departures.tlog", GeoOrigin(h.lat, h.lon, h.alt))
    unix0 = summary["unix_start"]      # the tlog's stamps are unix_start + mission time
    tracks = {s: [(t - unix0, *rest) for t, *rest in pts] for s, pts in stamped.items()}
    assert set(tracks) == {1, 2}
    # where c1 was as c2 left the ground: its way still to fly to SB1 is
    # 3 x DMOD or more from all of c2's (before: still in its climb at its
    # spot, 7 m from c2's way to SB2)
    t, x, y, _ = min(tracks[1], key=lambda p: abs(p[0] - took_off[0]))
    sb1, sb2 = mission.waypoint("SB1").xy, mission.waypoint("SB2").xy
    assert path_distance(((x, y), sb1), ((30.0, 0.0), sb2)) >= 30.0, (
        f"c2 took off at {took_off[0]:.1f} s with c1 at ({x:.0f}, {y:.0f}): their ways cross")
    assert soak.separation_violations(tracks) == []
