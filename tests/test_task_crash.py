"""An exception in one of the planner's background tasks (a launch, a TCAS
command, the hub's resend ticker) ends the run at once with an error that
names the task and the exception, instead of leaving the run waiting for
its --max-duration with nobody doing what the dead task was for.

Before: the launch task's exception stayed inside its asyncio.Task, the
control loop kept waiting for the fleet to be launched, and the run ended
only at --max-duration (the soak's "stuck" runs)."""
from __future__ import annotations

import asyncio
import time

import pytest

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.wire import MAV
from planner.mission.xmlio import load_mission
from planner.runtime.controller import MissionController, RunError, RunOptions
from planner.runtime.timeline import Timeline

from .support import ROOT

MAX_DURATION = 3600.0     # mission s: far beyond what the test waits


def _heard_fleet(c: MissionController) -> None:
    """Every aircraft heard, on the ground at its standby point's spot, so
    the run goes straight to its launches."""
    for ac in c.state.aircraft.values():
        v, sb = c.vehicle(ac), c.mission.waypoint(ac.spec.standby)
        v.autopilot, v.vehicle_type = MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_FIXED_WING
        v.heard, v.seen, v.position_time = 0.0, 1e9, 0.0
        v.x, v.y, v.alt, v.battery_remaining = sb.x, sb.y, 0.0, 95


def _run(controller_class, hub_class=Hub) -> tuple[str, float]:
    """Run a controller; the RunError it ends with and the wall s it took."""
    async def scenario():
        mission = load_mission(ROOT / "missions" / "paper.xml")
        clock = MissionClock(10.0)
        c = controller_class(mission, hub_class(clock), clock, Timeline(),
                             RunOptions(max_duration=MAX_DURATION, tcas=False))
        _heard_fleet(c)
        await c.hub.connect("udpin:127.0.0.1:0")      # starts the hub's own loops
        try:
            with pytest.raises(RunError) as err:
                await asyncio.wait_for(c.run(), timeout=60)
        finally:
            await c.hub.close()
        return str(err.value)

    started = time.monotonic()
    message = asyncio.run(scenario())
    return message, time.monotonic() - started


def test_a_crashed_launch_ends_the_run_with_an_error_naming_it():
    class Crashing(MissionController):
        async def _launch_with_retries(self, ac):
            raise ZeroDivisionError(f"launching {ac.name}")

    message, wall = _run(Crashing)
    assert "_launch_with_retries" in message or "_launch_then_leave" in message, message
    assert "ZeroDivisionError: launching" in message, message
    assert "test_task_crash.py:" in message, message      # where it was raised
    assert wall < 30, wall     # not MAX_DURATION / 10 = 360 s


def test_a_dead_resend_ticker_ends_the_run():
    """Without its ticker the hub resends nothing and times nothing out:
    every transfer in flight would wait for ever."""
    class NoTicker(Hub):
        async def _tick_loop(self):
            await asyncio.sleep(0.05)
            raise RuntimeError("ticker broke")

    class Idle(MissionController):
        async def _launch_with_retries(self, ac):
            await asyncio.Event().wait()      # a launch that waits on the hub

    message, wall = _run(Idle, NoTicker)
    assert "_tick_loop" in message and "RuntimeError: ticker broke" in message, message
    assert wall < 30, wall


def test_a_crashed_tcas_command_ends_the_run():
    """A TCAS command task that raises fails TCAS's own loop, which the
    controller watches like its other tasks."""
    from planner.link.telemetry import FleetTelemetry
    from planner.runtime.avoidance import Avoidance

    async def scenario():
        mission = load_mission(ROOT / "missions" / "paper.xml")
        clock = MissionClock(10.0)
        hub = Hub(clock)
        avoidance = Avoidance(mission.tcas, hub, clock, Timeline(), FleetTelemetry(None, clock.now), lambda: [], None)

        async def broken():
            raise KeyError("no such aircraft")
        with pytest.raises(KeyError):
            runner = asyncio.get_running_loop().create_task(avoidance.run())
            await asyncio.sleep(0)
            avoidance._spawn(broken())
            await asyncio.wait_for(runner, timeout=30)

    asyncio.run(scenario())
