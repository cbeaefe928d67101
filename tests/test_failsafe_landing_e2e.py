"""A DEAD aircraft still in the air keeps its airspace until it is down, end
to end (`python -m sitl` and `python -m planner` over UDP): the soak's seed
300021. A PX4 copter hovering on an inspection at 25 m is killed (battery
FAILED) and comes down on its failsafe's landing, where it is; the copter
that takes the inspection over is sent to that very point. Before, it was
sent at 25 m, TCAS told the landing one HOLD at its 20 m floor (pulling it
back up from 2 m) and the live one CLIMB, again and again, and the
inspection never ended. Now the replacement works 2 x ALIM over the one
coming down, TCAS never stops a failsafe landing, and the run finishes."""
from __future__ import annotations

import math

from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission

from .support import soak_module, free_udp_port, run_planner

SPEEDUP = 15
KILL_AT = 61        # mission s: ac2 is hovering on t1 then (it arrives about 50 s)

soak = soak_module()

MISSION = """<?xml version="1.0" encoding="UTF-8"?>
<mission name="failsafe-landing">
  <home lat="43.46223" lon="1.27289" alt="185.0"/>
  <settings cruise_altitude="80" loiter_radius="60" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB1" x="-11" y="-130" alt="30"/>
    <waypoint name="SB2" x="11" y="130" alt="38"/>
    <waypoint name="t1p" x="113" y="84" alt="25"/>
  </waypoints>
  <fleet>
    <aircraft name="ac1" sysid="1" type="multirotor" standby="SB1" cruise_speed="8"/>
    <aircraft name="ac2" sysid="2" type="multirotor" standby="SB2" cruise_speed="8"/>
  </fleet>
  <tasks>
    <inspect name="t1" point="t1p" duration="40" priority="3" aircraft_type="multirotor"/>
  </tasks>
</mission>
"""


def test_the_replacement_works_over_a_copter_coming_down_on_its_battery_failsafe(processes, tmp_path):
    path = tmp_path / "failsafe-landing.xml"
    path.write_text(MISSION)
    mission = load_mission(path)
    port = free_udp_port()
    h = mission.home
    # ac1 the built-in ArduCopter, ac2 a PX4 copter (battery FAILED: it lands where it is)
    processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--vehicle", "multirotor",
                    "--vehicle", "multirotor:px4", "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}",
                    "--api-port-base", "0", "--spacing", "30")
    rc, out, summary = run_planner(processes, str(path), port, SPEEDUP, tmp_path / "out",
                                   "--max-duration", "400", "--event", f"{KILL_AT}:kill:ac2", timeout=240)
    assert summary is not None, out[-3000:]
    # PX4 switches to AUTO.LAND and reports the failed battery in the same
    # moment: whichever message the planner reads first names the death
    # ("battery FAILED" or "left the mission: LAND (Battery failure detected)")
    assert "battery" in summary["aircraft"]["ac2"]["death_reason"].lower(), summary["aircraft"]
    task = summary["tasks"]["t1"]
    assert task["flown_by"] == ["ac2", "ac1"], task
    assert rc == 0 and summary["finished"] == "all tasks done", (summary["finished"], task, out[-3000:])
    assert task["status"] == "DONE", task
    why = [e["text"] for e in summary["timeline"] if e["kind"] == "airspace" and e["subject"] == "ac1"]
    assert why and "not 25 m" in why[0] and "ac2" in why[0], why

    stamped, _ = soak.tlog_tracks(tmp_path / "out" / "failsafe-landing.tlog", GeoOrigin(h.lat, h.lon, h.alt))
    unix0 = summary["unix_start"]
    tracks = {s: [(t - unix0, *rest) for t, *rest in pts] for s, pts in stamped.items()}
    died = next(e["time"] for e in summary["timeline"] if e["kind"] == "status" and e["subject"] == "ac2"
                and "-> DEAD" in e["text"])
    t1p = mission.waypoint("t1p")
    _, x, y, z = min(tracks[2], key=lambda p: abs(p[0] - died))
    # killed hovering on the inspection, as in the soak: else this proves nothing
    assert math.hypot(x - t1p.x, y - t1p.y) < 5 and abs(z - 25) < 2, (x, y, z)
    after = [p for p in tracks[2] if p[0] >= died]
    # its landing never stopped nor turned back up, and it is down
    assert max(p[3] for p in after) <= z + 1.0, max(after, key=lambda p: p[3])
    assert after[-1][3] < 1.0, after[-1]
    assert soak.separation_violations(tracks) == []
