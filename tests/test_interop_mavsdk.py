"""Interop: MAVSDK (PyPI `mavsdk` 4.x, native ctypes binding, asyncio flavour) against `python -m sitl`.

The SITL sends vehicle 0's API link to 127.0.0.1:PORT (`--api-port-base PORT --gcs none`),
MAVSDK listens there as a ground station. MAVSDK flies ArduPilot missions through
MissionRaw (seq 0 = home).
"""
from __future__ import annotations

import asyncio
import math
import re
import time

import pytest

from .support import need  # noqa: E402
mavsdk = need("mavsdk", "4.")

from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, Vehicle  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync  # noqa: E402

from .support import free_udp_port  # noqa: E402

SPEEDUP = 10
HOME = (43.5645, 1.4790, 150.0)
NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = 16, 21, 22


def item(seq, cmd, dlat, dlon, alt, frame=3, p1=0.0, current=0):
    return MissionItem(seq=seq, frame=frame, command=cmd, current=current, autocontinue=1, param1=p1, param2=0.0,
                       param3=0.0, param4=0.0, x=int(round((HOME[0] + dlat) * 1e7)),
                       y=int(round((HOME[1] + dlon) * 1e7)), z=float(alt), mission_type=0)


def home_item():
    return item(0, NAV_WAYPOINT, 0, 0, HOME[2], frame=0, current=1)


COPTER_MISSION = [home_item(), item(1, NAV_TAKEOFF, 0, 0, 20), item(2, NAV_WAYPOINT, 0.0005, 0, 20),
                  item(3, NAV_WAYPOINT, 0.0005, 0.0007, 25), item(4, NAV_WAYPOINT, 0, 0.0007, 25),
                  item(5, NAV_WAYPOINT, 0, 0.0010, 25)]
PLANE_MISSION = [home_item(), item(1, NAV_TAKEOFF, 0.001, 0, 40, p1=15), item(2, NAV_WAYPOINT, 0.004, 0, 60),
                 item(3, NAV_WAYPOINT, 0.004, 0.005, 60), item(4, NAV_WAYPOINT, 0, 0.005, 60),
                 item(5, NAV_WAYPOINT, 0, 0.001, 60)]


def start_sitl(processes, vehicle: str) -> int:
    port = free_udp_port()
    proc = processes.start("-m", "sitl", "--vehicle", vehicle, "--home", ",".join(map(str, HOME)),
                           "--gcs", "none", "--api-port-base", str(port), "--speedup", str(SPEEDUP))
    line = proc.stdout.readline()
    assert re.search(rf"sysid=1 type={vehicle} api=\S+->127\.0\.0\.1:{port}", line), line
    return port


async def first(gen, cond=lambda v: True, timeout=10.0):
    """First value of an async subscription that satisfies cond."""
    async def go():
        async for v in gen:
            if cond(v):
                return v
    try:
        return await asyncio.wait_for(go(), timeout)
    finally:
        await gen.aclose()


async def connect(port: int):
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.add_any_connection(f"udpin://0.0.0.0:{port}")
    drone = await m.first_autopilot(timeout_s=10.0)
    assert drone is not None, "MAVSDK saw no autopilot"
    return m, drone


def run(coro, timeout):
    return asyncio.run(asyncio.wait_for(coro, timeout))


@pytest.mark.parametrize("vehicle", ["fixedwing", "multirotor"])
def test_mavsdk_sees_autopilot_and_telemetry(processes, vehicle):
    port = start_sitl(processes, vehicle)

    async def body():
        m, drone = await connect(port)
        try:
            assert await drone.get_system_id() == 1
            assert await drone.has_autopilot()
            assert await drone.autopilot_type() == Autopilot.ARDUPILOT
            assert await drone.vehicle_type() == (Vehicle.FIXED_WING if vehicle == "fixedwing" else Vehicle.MULTICOPTER)
            tel = TelemetryAsync(drone)
            pos = await first(tel.subscribe_position(), lambda p: not math.isnan(p.latitude_deg))
            assert pos.latitude_deg == pytest.approx(HOME[0], abs=1e-4)
            assert pos.longitude_deg == pytest.approx(HOME[1], abs=1e-4)
            assert pos.absolute_altitude_m == pytest.approx(HOME[2], abs=1.0)
            assert pos.relative_altitude_m == pytest.approx(0.0, abs=1.0)
            home = await first(tel.subscribe_home(), lambda h: not math.isnan(h.latitude_deg))
            assert home.latitude_deg == pytest.approx(HOME[0], abs=1e-5)
            mode = await first(tel.subscribe_flight_mode(), lambda f: f != FlightMode.UNKNOWN)
            # ArduPlane MANUAL and ArduCopter STABILIZE, as MAVSDK maps them
            assert mode == (FlightMode.MANUAL if vehicle == "fixedwing" else FlightMode.STABILIZED)
            bat = await first(tel.subscribe_battery(), lambda b: not math.isnan(b.remaining_percent))
            assert 90.0 <= bat.remaining_percent <= 100.0
            assert 10.0 < bat.voltage_v < 30.0
            assert await first(tel.subscribe_armed()) is False
            health = await first(tel.subscribe_health(), lambda h: h.is_global_position_ok)
            assert health.is_home_position_ok and health.is_local_position_ok
        finally:
            m.destroy()

    run(body(), 40)


def _same_items(got, want):
    assert len(got) == len(want)
    for g, w in zip(got[1:], want[1:]):
        assert (g.seq, g.command, g.frame, g.x, g.y, g.autocontinue) == (w.seq, w.command, w.frame, w.x, w.y, 1), g
        assert g.z == pytest.approx(w.z, abs=1e-4)
        assert [g.param1, g.param2, g.param3, g.param4] == pytest.approx([w.param1, w.param2, w.param3, w.param4])
    h = got[0]
    assert (h.command, h.frame) == (NAV_WAYPOINT, 0)
    assert (h.x, h.y) == (int(round(HOME[0] * 1e7)), int(round(HOME[1] * 1e7)))


async def fly_mission(drone, mission, finish_timeout):
    """Upload, download, arm, start; follow MissionRaw progress to the end. Returns what was seen."""
    tel, act, mr = TelemetryAsync(drone), ActionAsync(drone), MissionRawAsync(drone)
    await first(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok)
    await mr.upload_mission(mission)
    _same_items(await mr.download_mission(), mission)
    await act.arm()
    assert await first(tel.subscribe_armed(), lambda a: a, timeout=5) is True
    await mr.start_mission()
    seen, modes, max_alt = [], set(), 0.0
    gen = mr.subscribe_mission_progress()
    try:
        async def follow():
            nonlocal max_alt
            async for pr in gen:
                seen.append((pr.current, pr.total))
                modes.add(await tel.flight_mode())
                max_alt = max(max_alt, (await tel.position()).relative_altitude_m)
                if pr.total and pr.current >= pr.total:
                    return
        await asyncio.wait_for(follow(), finish_timeout)
    finally:
        await gen.aclose()
    return seen, modes, max_alt, mr, tel


@pytest.mark.parametrize("vehicle,mission,budget", [("multirotor", COPTER_MISSION, 30.0),
                                                    ("fixedwing", PLANE_MISSION, 45.0)])
def test_mavsdk_mission_raw_flies_to_the_end(processes, vehicle, mission, budget):
    port = start_sitl(processes, vehicle)

    async def body():
        m, drone = await connect(port)
        try:
            seen, modes, max_alt, mr, tel = await fly_mission(drone, mission, budget)
            n = len(mission)
            assert seen[-1] == (n, n), seen
            currents = [c for c, _ in seen]
            assert currents == sorted(currents), seen                 # progress never goes back
            assert set(range(1, n + 1)) <= set(currents), seen        # every item reported
            assert FlightMode.MISSION in modes, modes                 # AUTO, as MAVSDK names it
            assert max_alt > 15.0
            # the same plugin instance: a new MissionRawAsync(drone) starts with no progress state
            end = time.time() + 5
            while not await mr.is_mission_finished():
                assert time.time() < end, "is_mission_finished() stayed False"
                await asyncio.sleep(0.1)
            assert (await tel.position()).relative_altitude_m > 10.0  # still flying (hover / plane RTL loiter)
        finally:
            m.destroy()

    run(body(), budget + 30)


def test_mavsdk_copter_mission_ending_in_land(processes):
    """NAV_LAND as the last item: progress reaches the end, the copter lands and disarms.

    (MAVSDK's is_mission_finished() is not asserted: see the report, the SITL never reports
    MISSION_STATE_COMPLETE after a mission-ending NAV_LAND.)"""
    mission = COPTER_MISSION[:5] + [item(5, NAV_LAND, 0, 0.0010, 0)]
    port = start_sitl(processes, "multirotor")

    async def body():
        m, drone = await connect(port)
        try:
            seen, modes, max_alt, mr, tel = await fly_mission(drone, mission, 30.0)
            assert seen[-1] == (6, 6), seen
            assert FlightMode.MISSION in modes
            assert await first(tel.subscribe_armed(), lambda a: not a, timeout=10) is False
            assert await first(tel.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND,
                               timeout=5) == LandedState.ON_GROUND
            pos = await first(tel.subscribe_position())
            assert pos.relative_altitude_m == pytest.approx(0.0, abs=0.5)
            assert pos.longitude_deg == pytest.approx(HOME[1] + 0.0010, abs=2e-5)
        finally:
            m.destroy()

    run(body(), 60)
