"""Airspace kept for a lost-link aircraft: the pure choice of altitude
(planner.runtime.lost_link) and, end to end over UDP, a replacement that
takes a silent copter's survey over flies it clear of where that copter
may still be."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner.runtime.lost_link import deconflicted_altitude, passes_near

SEP = 30.0   # 2 x ALIM with Paparazzi's ALIM of 15 m


def test_a_clear_altitude_is_kept():
    assert deconflicted_altitude(40.0, [80.0], SEP, 20.0, 150.0, may_descend=False) == 40.0
    assert deconflicted_altitude(40.0, [], SEP, 20.0, 150.0, may_descend=False) == 40.0


def test_the_lowest_clear_altitude_above_is_chosen():
    assert deconflicted_altitude(40.0, [40.0], SEP, 20.0, 150.0, may_descend=True) == 70.0
    assert deconflicted_altitude(40.0, [52.0], SEP, 20.0, 150.0, may_descend=True) == 82.0
    # the first step up would come too near a second lost aircraft: over both
    assert deconflicted_altitude(40.0, [40.0, 90.0], SEP, 20.0, 150.0, may_descend=False) == 120.0


def test_at_the_ceiling_a_survey_does_not_descend_but_an_inspection_does():
    assert deconflicted_altitude(130.0, [130.0], SEP, 20.0, 150.0, may_descend=False) is None
    assert deconflicted_altitude(130.0, [130.0], SEP, 20.0, 150.0, may_descend=True) == 100.0
    # nor below the floor
    assert deconflicted_altitude(40.0, [40.0], SEP, 20.0, 60.0, may_descend=True) is None


@pytest.mark.parametrize("reserved", [[40.0], [33.0, 61.0], [75.0, 20.0, 44.0]])
def test_the_choice_is_always_clear_and_in_the_band(reserved):
    for alt in range(20, 151, 7):
        z = deconflicted_altitude(float(alt), reserved, SEP, 20.0, 150.0, may_descend=True)
        if z is not None:
            assert 20.0 <= z <= 150.0
            assert all(abs(z - r) >= SEP - 1e-6 for r in reserved)


def test_nothing_under_one_coming_down_is_clear():
    """A DEAD aircraft landing from 25 m (soak seed 300021): its replacement
    at that very point goes 2 x ALIM over it, never under it, even for an
    inspection, which may otherwise descend."""
    assert deconflicted_altitude(25.0, [], SEP, 20.0, 150.0, may_descend=True, columns=[25.0]) == 55.0
    assert deconflicted_altitude(25.0, [], SEP, 20.0, 150.0, may_descend=True, columns=[10.0]) == 40.0
    assert deconflicted_altitude(80.0, [], SEP, 20.0, 150.0, may_descend=True, columns=[25.0]) == 80.0
    # at the ceiling: nothing clear (not below it)
    assert deconflicted_altitude(130.0, [], SEP, 20.0, 150.0, may_descend=True, columns=[130.0]) is None
    # with a lost-link one's band too: over both
    assert deconflicted_altitude(25.0, [60.0], SEP, 20.0, 150.0, may_descend=True, columns=[25.0]) == 90.0


def test_passes_near_a_point_on_or_beside_the_path():
    path = [(0.0, 0.0), (100.0, 0.0), (100.0, 50.0)]
    assert passes_near(path, (50.0, 9.0), 10.0)
    assert passes_near(path, (109.0, 25.0), 10.0)
    assert not passes_near(path, (50.0, 11.0), 10.0)
    assert not passes_near(path, (-11.0, 0.0), 10.0)
    assert passes_near([(5.0, 5.0)], (5.0, 5.0 + 9.9), 10.0)
    assert not passes_near([(5.0, 5.0)], (5.0 + 10.0 / math.sqrt(2) + 1, 5.0 + 10.0 / math.sqrt(2)), 10.0)


# ------------------------------------------------------------------ end to end
SPEEDUP = 20
FAULT_AT, OUTAGE = 85, 70     # SITL s: ac1's link is cut then (in its survey), for that long
MISSION = """<?xml version="1.0" encoding="UTF-8"?>
<mission name="lostlink">
  <home lat="43.46223" lon="1.27289" alt="185.0"/>
  <settings cruise_altitude="80" loiter_radius="30" launch_interval="5" heartbeat_timeout="5"/>
  <waypoints>
    <waypoint name="HOME" x="0" y="0" alt="0"/>
    <waypoint name="SB1" x="-24" y="-128" alt="30"/>
    <waypoint name="SB2" x="24" y="128" alt="38"/>
    <waypoint name="t1a" x="-60" y="-200" alt="40"/>
    <waypoint name="t1b" x="60" y="-140" alt="40"/>
  </waypoints>
  <fleet>
    <aircraft name="ac1" sysid="1" type="multirotor" standby="SB1" cruise_speed="8"/>
    <aircraft name="ac2" sysid="2" type="multirotor" standby="SB2" cruise_speed="8"/>
  </fleet>
  <tasks>
    <survey name="t1" corner1="t1a" corner2="t1b" spacing="12" altitude="40" priority="2"
            aircraft_type="multirotor"/>
  </tasks>
</mission>
"""


def test_takeover_of_a_silent_copters_survey_keeps_clear_of_where_it_holds(processes, tmp_path):
    """ac1 (PX4, NAV_DLL_ACT 1: Hold after COM_DL_LOSS_T) goes silent in
    mid-survey and hovers where it was, unseen; ac2 takes the survey over
    from the lane ac1 was on, through that very spot. It must fly it 2 x ALIM
    above ac1's last altitude, and never come within DMOD and ALIM of ac1,
    neither while ac1 is silent (ac1 holds still: where it is heard again is
    where it was all along) nor once ac1 is heard again."""
    from planner.geo import GeoOrigin
    from planner.mission.xmlio import load_mission

    from .support import free_udp_port
    from .test_link_loss_and_console import _set_param, _wait_bound

    path = tmp_path / "lostlink.xml"
    path.write_text(MISSION)
    mission = load_mission(path)
    port, api = free_udp_port(), free_udp_port()
    h = mission.home
    planner = processes.start("-m", "planner", "run", str(path), "--connect", f"udpin:127.0.0.1:{port}",
                              "--speedup", str(SPEEDUP), "--out", str(tmp_path), "--max-duration", "900")
    _wait_bound(port)    # both clocks start together, however long Python takes to start
    processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--vehicle", "multirotor:px4",
                    "--vehicle", "multirotor", "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}",
                    "--api-port-base", str(api), "--spacing", "30", "--fault", f"{FAULT_AT}:1:link:{OUTAGE}")
    _set_param(api, "NAV_DLL_ACT", _px4_int(1))      # Hold on data link loss ...
    _set_param(api, "COM_DL_LOSS_T", _px4_int(1))    # ... 1 s after it
    out, _ = planner.communicate(timeout=240)
    assert planner.returncode == 0, out[-3000:]
    summary = json.loads((tmp_path / "lostlink-run.json").read_text())
    assert summary["aircraft"]["ac1"]["death_reason"].startswith("no heartbeat"), summary["aircraft"]
    task = summary["tasks"]["t1"]
    assert task["status"] == "DONE" and task["flown_by"] == ["ac1", "ac2"], task
    why = [e["text"] for e in summary["timeline"] if e["kind"] == "airspace" and e["subject"] == "ac2"]
    assert why and "not 40 m" in why[0] and "ac1" in why[0], why

    dmod, alim = mission.tcas.dmod, mission.tcas.alim
    origin = GeoOrigin(h.lat, h.lon, h.alt)
    tracks, _ = _soak().tlog_tracks(tmp_path / "lostlink.tlog", origin)
    lost, other = np.array(tracks[1]), np.array(tracks[2])
    gap = int(np.argmax(np.diff(lost[:, 0])))
    t_cut, t_back = lost[gap, 0], lost[gap + 1, 0]
    assert t_back - t_cut > 0.5 * OUTAGE, "ac1's link was never cut for long"
    before, held = lost[gap, 1:], lost[gap + 1, 1:]
    # Hold right after the cut: where it is heard again is where it hovered all along
    assert math.hypot(*(held[:2] - before[:2])) < 15 and abs(held[2] - before[2]) < 3, (before, held)
    unseen = other[(other[:, 0] > t_cut) & (other[:, 0] < t_back)]
    horizontal = np.hypot(unseen[:, 1] - held[0], unseen[:, 2] - held[1])
    vertical = np.abs(unseen[:, 3] - held[2])
    assert horizontal.min() < dmod, "ac2 never flew through where ac1 held: the test proves nothing"
    over = vertical[horizontal < dmod]
    assert over.min() >= alim, f"ac2 passed {horizontal.min():.1f} m from the silent ac1, {over.min():.1f} m vertically"
    # and wherever both were heard at (nearly) the same time, in the air (above TCAS's floor)
    j = np.clip(np.searchsorted(lost[:, 0], other[:, 0]), 0, len(lost) - 1)
    both = (np.abs(lost[j, 0] - other[:, 0]) < 0.3) & (lost[j, 3] > 20) & (other[:, 3] > 20)
    near = both & (np.hypot(lost[j, 1] - other[:, 1], lost[j, 2] - other[:, 2]) < dmod) \
        & (np.abs(lost[j, 3] - other[:, 3]) < alim)
    assert not near.any(), other[near][:3]


def _px4_int(n: int) -> float:
    """An INT32 parameter's value as PX4 puts it on the wire: its bytes in the float."""
    import struct
    return struct.unpack("<f", struct.pack("<i", n))[0]


def _soak():
    """scripts/soak.py (its tlog reader), loaded once."""
    import importlib.util
    import sys
    from .support import ROOT
    if "soak" not in sys.modules:
        spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts" / "soak.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["soak"] = module      # dataclasses look their module up there
        spec.loader.exec_module(module)
    return sys.modules["soak"]
