"""Aircraft that fall silent while their uploads keep failing are declared
DEAD (controller and a scripted hub, no sockets).

Soak seed 100020: the SITL process was gone (killed from outside), every
task upload timed out after 7.5 s and the aircraft, ALIVE again after
"start failed", was given the task at once. The control loop judged the
whole allocation, awaited uploads included, as time the process had not
been scheduled, and skipped its health check every cycle: the run circled
for 820 s of mission time with two silent aircraft never declared DEAD."""
from __future__ import annotations

import asyncio

from planner.link.hub import Hub
from planner.link.mission_client import MissionUpload, TransferOutcome, TransferResult
from planner.mission.model import AircraftStatus

from .scripted_hub import paper_fleet_circling, run_control_loop

UPLOAD_TIMEOUT = 7.5     # mission s: the mission client's give-up time


class DeadVehicleHub(Hub):
    """Every mission upload times out, after as long as a real one takes to
    give up; the allocation sends nothing else."""

    async def run(self, txn):
        await self.clock.sleep(UPLOAD_TIMEOUT)
        if isinstance(txn, MissionUpload):
            return TransferOutcome(TransferResult.TIMEOUT, "no answer waiting for the first item request")
        raise AssertionError(f"only uploads expected here, not {type(txn).__name__}")


def test_aircraft_silent_while_their_uploads_fail_are_declared_dead():
    async def scenario():
        c = paper_fleet_circling(DeadVehicleHub, 100.0, 120.0)   # heard once, then never again
        await run_control_loop(c)
        return c

    c = asyncio.run(scenario())
    assert c.timeline.of_kind("allocate"), "the first allocation ran, and its uploads failed"
    statuses = {ac.name: (ac.status, ac.death_reason) for ac in c.state.aircraft.values()}
    assert all(s is AircraftStatus.DEAD and why.startswith("no heartbeat") for s, why in statuses.values()), statuses
    deaths = [e.time for e in c.timeline.of_kind("status") if "DEAD" in e.text]
    # within a cycle of the first failed allocation, not at the run's end
    assert deaths and max(deaths) < 2 * UPLOAD_TIMEOUT + 1.0, deaths
