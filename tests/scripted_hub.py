"""A planner Hub that answers every command at once, for controller tests
without sockets: it records what was sent and fails the commands it is
told to."""
from __future__ import annotations

from planner.link.command_client import CommandOutcome, CommandResult
from planner.link.hub import Hub


class ScriptedHub(Hub):
    """Accepts every command but the first `failures[command]` of each kind
    (TIMEOUT, as a lossy link would)."""

    def __init__(self, clock, failures: dict[int, int] | None = None) -> None:
        super().__init__(clock)
        self.failures = dict(failures or {})
        self.sent: list[tuple[int, int, tuple]] = []     # (sysid, command, params)

    async def run(self, txn):
        self.sent.append((txn.target_system, txn.command, tuple(txn.params)))
        failed = self.failures.get(txn.command, 0) > 0
        if failed:
            self.failures[txn.command] -= 1
        return CommandOutcome(txn.command, CommandResult.TIMEOUT if failed else CommandResult.ACCEPTED, 1)


def paper_fleet_circling(hub_factory, speedup: float, max_duration: float):
    """The paper's controller, every aircraft ALIVE on its standby circle,
    heard just now, on a hub made by `hub_factory(clock)`; the run's
    deadline set as run() sets it."""
    from planner.clock import MissionClock
    from planner.mission.model import AircraftStatus
    from planner.mission.xmlio import load_mission
    from planner.profiles import ARDUPLANE
    from planner.runtime.controller import MissionController, RunOptions
    from planner.runtime.timeline import Timeline

    from .support import ROOT

    mission = load_mission(ROOT / "missions" / "paper.xml")
    clock = MissionClock(speedup)
    c = MissionController(mission, hub_factory(clock), clock, Timeline(),
                          RunOptions(max_duration=max_duration, tcas=False))
    for ac in c.state.aircraft.values():
        ac.profile, ac.status, ac.launched = ARDUPLANE, AircraftStatus.ALIVE, True
        sb, v = mission.waypoint(ac.spec.standby), c.vehicle(ac)
        v.x, v.y, v.alt, v.position_time, v.battery_remaining = sb.x, sb.y, 80.0, c.now(), 95
        v.seen = v.heard = c.now()
        v.landed_state = 2   # MAV_LANDED_STATE_IN_AIR
    c._t_end = c.now() + c.options.max_duration
    return c


async def run_control_loop(c, timeout_wall: float = 60.0) -> None:
    """The controller's control loop until it ends, its background tasks cancelled after."""
    import asyncio
    try:
        await asyncio.wait_for(c._control_loop(), timeout=timeout_wall)
    finally:
        for t in list(c._background):
            t.cancel()
