"""A fleet of 12 launches within seconds of mission time, and --max-duration
bounds the whole run (waiting for the fleet included), whatever its size.

Before: each launch waited for the one before to be over, a multirotor's
climb included (about 13 s each), so 12 aircraft needed minutes and 100 at
1x most of half an hour; and --max-duration counted only from the end of
the fleet's wait."""
from __future__ import annotations

from .support import free_udp_port, run_planner, start_fleet

SPEEDUP = 2
N = 12
WINDOW = 60.0     # mission s: --max-duration
SPACING = 100     # m between parked aircraft, east


def _fleet_xml(n: int) -> str:
    """n aircraft (fixed wings and multirotors in turn) with standby points
    600 m straight ahead (north) of where they are parked 100 m apart, and
    one long hover that outlasts the run: no departure crosses another's
    (3 x DMOD beyond a plane's turn after its climb-out and its standby
    circle; planner.departures), so none waits on a neighbour."""
    wps = ['<waypoint name="HOME" x="0" y="0" alt="0"/>', '<waypoint name="P" x="0" y="-900" alt="30"/>']
    fleet = []
    for i in range(n):
        kind = "fixedwing" if i % 2 == 0 else "multirotor"
        wps.append(f'<waypoint name="SB{i}" x="{SPACING * i}" y="600" '
                   f'alt="{(60 if kind == "fixedwing" else 30) + 10 * (i % 4)}"/>')
        fleet.append(f'<aircraft name="a{i}" sysid="{i + 1}" type="{kind}" standby="SB{i}" '
                     f'cruise_speed="{15 if kind == "fixedwing" else 8}"/>')
    nl = "\n    "
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<mission name="launch{n}">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="70" loiter_radius="60" launch_interval="0.5" heartbeat_timeout="30"/>
  <waypoints>
    {nl.join(wps)}
  </waypoints>
  <fleet>
    {nl.join(fleet)}
  </fleet>
  <tasks>
    <inspect name="hover" point="P" duration="3000" priority="1"/>
  </tasks>
</mission>
"""


def test_a_fleet_launches_in_parallel_and_the_run_stops_at_max_duration(processes, tmp_path):
    from planner.mission.xmlio import load_mission
    path = tmp_path / f"launch{N}.xml"
    path.write_text(_fleet_xml(N))
    port = free_udp_port()
    start_fleet(processes, load_mission(path), port, SPEEDUP, "--spacing", str(SPACING))
    # --no-tcas: launching is the subject; the ADSB relay would only load
    # the machine for the tests running beside this one
    rc, out, summary = run_planner(processes, str(path), port, SPEEDUP, tmp_path / "out",
                                   "--max-duration", str(WINDOW), "--no-tcas", timeout=180)
    assert summary is not None, out[-3000:]
    events = summary["timeline"]
    launched = {e["subject"]: e["time"] for e in events if e["kind"] == "launch"}
    assert len(launched) == N, (sorted(launched), out[-3000:])
    assert max(launched.values()) < WINDOW
    assert summary["finished"] == f"gave up after {WINDOW:.0f} s", summary["finished"]
    end = next(e["time"] for e in events if e["kind"] == "end")
    assert WINDOW <= end < WINDOW + 5, end
    assert rc == 1     # gave up: not every task done


def test_max_duration_bounds_the_wait_for_the_fleet(processes, tmp_path):
    """No vehicle at all: the run ends at --max-duration (5 s), not after
    the fleet timeout (60 s), and says which limit it met."""
    path = tmp_path / "launch2.xml"
    path.write_text(_fleet_xml(2))
    rc, out, _ = run_planner(processes, str(path), free_udp_port(), SPEEDUP, tmp_path / "out",
                             "--max-duration", "5", timeout=60)
    assert rc == 1
    assert "no heartbeat and position from a0 (sysid 1), a1 (sysid 2) within 5 s of mission time " \
           "(--max-duration)" in out, out[-2000:]


def test_the_deadline_is_kept_while_an_allocations_uploads_hang():
    """The allocation's uploads never end (a vehicle that stopped
    answering, or 100 of them on a loaded machine): the control loop still
    gives up at --max-duration instead of waiting for them."""
    import asyncio

    from planner.link.hub import Hub

    from .scripted_hub import paper_fleet_circling, run_control_loop

    class SilentHub(Hub):
        async def run(self, txn):
            await asyncio.Event().wait()     # no answer, ever

    async def scenario():
        c = paper_fleet_circling(SilentHub, 1.0, 1.0)
        for ac in c.state.aircraft.values():
            c.vehicle(ac).seen = 1e9         # heard all along
        await run_control_loop(c)
        return c

    c = asyncio.run(scenario())
    assert c.finished_reason == "gave up after 1 s"
    assert c.timeline.of_kind("allocate"), "the allocation had started"
    assert not c.uploads            # none of its uploads ended
