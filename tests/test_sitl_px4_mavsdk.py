"""Interop: MAVSDK 4.x and its PX4-style `Mission` plugin (MissionPlan, seq 0 = first item)
against `python -m sitl --vehicle multirotor:px4`."""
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
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402

from .support import free_udp_port  # noqa: E402
from .test_interop_mavsdk import first  # noqa: E402

SPEEDUP = 10
HOME = (43.5645, 1.4790, 150.0)


def start_sitl(processes, vehicle: str) -> int:
    port = free_udp_port()
    proc = processes.start("-m", "sitl", "--vehicle", vehicle, "--home", ",".join(map(str, HOME)),
                           "--gcs", "none", "--api-port-base", str(port), "--speedup", str(SPEEDUP))
    line = proc.stdout.readline()
    assert re.search(rf"sysid=1 type=multirotor api=\S+->127\.0\.0\.1:{port}.* autopilot=px4", line), line
    return port


def item(dlat, dlon, alt, action=MissionItem.VehicleAction.NONE):
    return MissionItem(latitude_deg=HOME[0] + dlat, longitude_deg=HOME[1] + dlon, relative_altitude_m=alt,
                       speed_m_s=float("nan"), is_fly_through=True, gimbal_pitch_deg=float("nan"),
                       gimbal_yaw_deg=float("nan"), camera_action=MissionItem.CameraAction.NONE,
                       loiter_time_s=float("nan"), camera_photo_interval_s=1.0, acceptance_radius_m=float("nan"),
                       yaw_deg=float("nan"), camera_photo_distance_m=float("nan"), vehicle_action=action)


def test_mavsdk_mission_plugin_flies_px4_multirotor(processes):
    port = start_sitl(processes, "multirotor:px4")
    plan = MissionPlan([item(0.0004, 0, 15), item(0.0004, 0.0006, 20), item(0, 0.0006, 20), item(0, 0.0009, 15)])

    async def body():
        m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await m.add_any_connection(f"udpin://0.0.0.0:{port}")
        drone = await m.first_autopilot(timeout_s=10.0)
        assert drone is not None
        try:
            assert await drone.autopilot_type() == Autopilot.PX4
            assert await drone.vehicle_type() == Vehicle.MULTICOPTER
            tel, act, mis = TelemetryAsync(drone), ActionAsync(drone), MissionAsync(drone)
            assert await first(tel.subscribe_flight_mode(), lambda f: f != FlightMode.UNKNOWN) == FlightMode.POSCTL
            await first(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok)
            await mis.upload_mission(plan)
            got = await mis.download_mission()
            assert len(got.mission_items) == 4
            for g, w in zip(got.mission_items, plan.mission_items):
                assert g.latitude_deg == pytest.approx(w.latitude_deg, abs=1e-6)
                assert g.longitude_deg == pytest.approx(w.longitude_deg, abs=1e-6)
                assert g.relative_altitude_m == pytest.approx(w.relative_altitude_m, abs=0.01)
            await act.arm()
            assert await first(tel.subscribe_armed(), lambda a: a, timeout=5) is True
            await mis.start_mission()
            seen, modes = [], set()
            gen = mis.subscribe_mission_progress()
            try:
                async def follow():
                    async for pr in gen:
                        seen.append((pr.current, pr.total))
                        modes.add(await tel.flight_mode())
                        if pr.total and pr.current >= pr.total:
                            return
                await asyncio.wait_for(follow(), 40)
            finally:
                await gen.aclose()
            assert seen[-1] == (4, 4), seen
            currents = [c for c, _ in seen]
            assert currents == sorted(currents), seen
            assert FlightMode.MISSION in modes, modes
            end = time.time() + 5
            while not await mis.is_mission_finished():
                assert time.time() < end, "is_mission_finished() stayed False"
                await asyncio.sleep(0.1)
            assert await tel.flight_mode() == FlightMode.MISSION         # PX4 loiters in Mission at the end
            # it holds over the last waypoint (PX4 loiters at the last setpoint)
            pos = await first(tel.subscribe_position(),
                              lambda p: abs(p.longitude_deg - (HOME[1] + 0.0009)) < 3e-5, timeout=10)
            assert pos.relative_altitude_m == pytest.approx(15, abs=2)
            assert not math.isnan(pos.latitude_deg)
        finally:
            m.destroy()

    asyncio.run(asyncio.wait_for(body(), 90))


def test_mavsdk_action_and_params_against_px4_multirotor(processes):
    """Param (byte-wise INT32, floats), takeoff to MIS_TAKEOFF_ALT, goto_location (DO_REPOSITION),
    hold, return to launch: the PX4 paths of MAVSDK's Action plugin."""
    from mavsdk.asyncio.plugins.param import ParamAsync

    port = start_sitl(processes, "multirotor:px4")

    async def body():
        m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await m.add_any_connection(f"udpin://0.0.0.0:{port}")
        drone = await m.first_autopilot(timeout_s=10.0)
        assert drone is not None
        try:
            tel, act, par = TelemetryAsync(drone), ActionAsync(drone), ParamAsync(drone)
            assert await par.get_param_int("MAV_SYS_ID") == 1
            assert await par.get_param_int("COM_LOW_BAT_ACT") == 3
            assert await par.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(2.5)
            await first(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok)
            await act.set_takeoff_altitude(8.0)
            assert await par.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(8.0)
            await act.arm()
            await act.takeoff()
            assert await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.TAKEOFF) == FlightMode.TAKEOFF
            assert await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, timeout=20)
            assert (await tel.position()).relative_altitude_m == pytest.approx(8, abs=1)
            await act.goto_location(HOME[0] + 0.0003, HOME[1], HOME[2] + 18, float("nan"))
            pos = await first(tel.subscribe_position(),
                              lambda p: abs(p.relative_altitude_m - 18) < 0.5 and abs(p.latitude_deg - HOME[0] - 0.0003) < 2e-5,
                              timeout=20)
            assert pos.absolute_altitude_m == pytest.approx(HOME[2] + 18, abs=1)
            assert await tel.flight_mode() == FlightMode.HOLD
            await act.return_to_launch()
            assert await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.RETURN_TO_LAUNCH)
        finally:
            m.destroy()

    asyncio.run(asyncio.wait_for(body(), 90))
