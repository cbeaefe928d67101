"""Two planes sent to land at the same moment (real SITL and planner
processes, 15x): the planner clears one; the other circles at its holding
altitude until the first is on the ground, then lands. Both end on the
ground, and they never come within the soak's loss-of-separation limits.

Before: both were sent DO_LAND_START at once and flew the same approach
together (the soak, seed 100177: 4.7 m and 3.4 m apart at 42 m)."""
from __future__ import annotations

import math
import time

from pymavlink import mavutil

from .support import ROOT, free_udp_port, listening_gcs, start_fleet

SPEEDUP = 15
LAND_AT = 60          # mission s: both launched (10 s apart), near on its task
LOS_HORIZONTAL, LOS_VERTICAL, LOS_FLOOR = 10.0, 5.0, 20.0     # scripts/soak.py's limits


def _watch(conn, until: float) -> dict[int, list[tuple[float, float, float, float, bool]]]:
    """sysid -> [(wall s, east m, north m, alt m, on the ground)] from the
    SITL's second link, until both planes have flown and are down again."""
    lat0, lon0 = math.radians(43.46223), 1.27289
    tracks: dict[int, list] = {1: [], 2: []}
    landed = {1: 0, 2: 0}                 # MAV_LANDED_STATE per sysid
    flew = set()
    while time.monotonic() < until:
        m = conn.recv_match(type=["GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE"], blocking=True, timeout=1)
        if m is None:
            continue
        s = m.get_srcSystem()
        if s not in tracks:
            continue
        if m.get_type() == "EXTENDED_SYS_STATE":
            landed[s] = m.landed_state
            continue
        alt = m.relative_alt / 1000
        east = math.radians(m.lon / 1e7 - lon0) * 6371000 * math.cos(lat0)
        north = math.radians(m.lat / 1e7) * 6371000 - lat0 * 6371000
        down = landed[s] == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND
        tracks[s].append((time.monotonic(), east, north, alt, down))
        if alt > 30:
            flew.add(s)
        if flew == {1, 2} and all(t[-1][4] for t in tracks.values()):
            break
    return tracks


def test_two_planes_told_to_land_at_once_land_one_after_the_other(processes, tmp_path):
    from planner.mission.xmlio import load_mission
    path = ROOT / "missions" / "two-planes.xml"
    mission = load_mission(path)
    port = free_udp_port()
    watcher = listening_gcs()        # held: nobody else gets it
    wport = watcher.port.getsockname()[1]
    start_fleet(processes, mission, port, SPEEDUP, "--out", f"udp:127.0.0.1:{wport}")
    planner = processes.start("-m", "planner", "run", str(path), "--connect", f"udpin:127.0.0.1:{port}",
                              "--speedup", str(SPEEDUP), "--out", str(tmp_path / "out"),
                              "--max-duration", "900", "--quiet",
                              "--event", f"{LAND_AT}:land:near", "--event", f"{LAND_AT}:land:far")
    tracks = _watch(watcher, time.monotonic() + 150)
    out, _ = planner.communicate(timeout=120)
    assert all(t and t[-1][4] for t in tracks.values()), ("not both on the ground", out[-2000:])

    # the one down first, the other, and when the first touched down
    first_down = {s: next(p[0] for p in t if p[4] and p[0] > t[0][0] + 5 and
                          any(q[3] > 30 for q in t if q[0] < p[0])) for s, t in tracks.items()}
    first, second = sorted(first_down, key=first_down.get)
    down_at = first_down[first]
    # the second held high while the first came down its approach ...
    high = next(p[0] for p in tracks[first] if p[3] > 60)
    final = next(p[0] for p in tracks[first] if p[0] > high and p[3] < 50)
    while_first_landed = [p[3] for p in tracks[second] if final < p[0] < down_at]
    assert while_first_landed, "no track of the second plane while the first landed"
    hold = mission.cruise_altitude
    assert min(while_first_landed) > hold - 15, (min(while_first_landed), out[-2000:])
    # ... then came down itself
    assert first_down[second] > down_at

    # never closer than the soak's limits while both were in the air
    a = [(p[0], p[1], p[2], p[3]) for p in tracks[1] if p[3] > LOS_FLOOR]
    b = [(p[0], p[1], p[2], p[3]) for p in tracks[2] if p[3] > LOS_FLOOR]
    j, worst = 0, math.inf
    for t, x, y, z in a:
        while j + 1 < len(b) and b[j + 1][0] <= t:
            j += 1
        if b and abs(b[j][0] - t) < 0.05:
            if math.hypot(x - b[j][1], y - b[j][2]) < LOS_HORIZONTAL and abs(z - b[j][3]) < LOS_VERTICAL:
                worst = min(worst, math.hypot(x - b[j][1], y - b[j][2]))
    assert worst == math.inf, f"loss of separation: {worst:.1f} m"
    assert planner.returncode in (0, 1), out[-2000:]
