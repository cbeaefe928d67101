"""An upload that fails part way against `python -m sitl` in its own process,
on real UDP, through the controller: the new mission's item BAD is refused
(NaN altitude: MISSION_ACK INVALID_PARAM7) after the vehicle took items
1..BAD-1. With `--mission-store in-place` (what real ArduPilot does:
MissionItemProtocol cut the stored mission to the new count and wrote each
item as it came) the vehicle then holds a mixed mission; the controller
reads it back, uploads the previous plan again and says so. Staged (the
default, as PX4) the previous mission is read back intact and nothing more
is sent. The vehicle's mission is read over a second, separate link."""
from __future__ import annotations

import asyncio
import random

import pytest

from planner.clock import MissionClock
from planner.link.mission_client import mission_crc, mission_difference
from planner.link.wire import MissionItem
from planner.mission.xmlio import load_mission
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.missions import PlannedMission
from planner.runtime.timeline import Timeline

from .support import ROOT, free_udp_port, planner_and_readback, read_back_mission, wait_until
from .test_lossy_links import _mission

SPEEDUP = 20.0
BAD = 6         # the refused item of the new mission
COUNT = 12      # longer than the old one: in place, items 1..BAD-1 replaced, the rest cut


_wait = wait_until
_read_back = read_back_mission


@pytest.mark.parametrize("store", ["in-place", "staged"])
def test_a_failed_upload_leaves_the_previous_mission(processes, store):
    port, check_port = free_udp_port(), free_udp_port()
    processes.start("-m", "sitl", "--vehicle", "fixedwing", "--speedup", str(SPEEDUP),
                    "--mission-store", store,
                    "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0",
                    "--out", f"udp:127.0.0.1:{check_port}")

    async def main():
        clock = MissionClock(SPEEDUP)
        hub, check = await planner_and_readback(clock, port, check_port)
        try:
            c = MissionController(load_mission(ROOT / "missions" / "two-planes.xml"), hub, clock,
                                  Timeline(), RunOptions(tcas=False))
            ac = next(a for a in c.state.aircraft.values() if a.spec.sysid == 1)
            rng = random.Random(5)
            old = PlannedMission(tuple(_mission(rng, 8, True)), loiter_seq=7)
            assert (await c.upload(ac, old)).ok
            ac.plan = old
            items = _mission(rng, COUNT, True)
            items[BAD] = MissionItem(items[BAD].command, items[BAD].frame, x=items[BAD].x,
                                     y=items[BAD].y, z=float("nan"))
            new = PlannedMission(tuple(items), loiter_seq=COUNT - 1)
            restarts = []       # the vehicle asking for item 0: one per upload it receives
            hub.subscribe(lambda m: restarts.append(1) if m.get_type() == "MISSION_REQUEST_INT"
                          and m.get_srcSystem() == 1 and m.seq == 0 else None)

            outcome = await c.upload(ac, new)
            assert not outcome.ok and outcome.item == BAD and "INVALID_PARAM7" in outcome.detail
            held = await _read_back(check)
            assert mission_difference(old.items, held, 1) is None, (
                f"the vehicle holds a mixed mission ({len(held)} items): {outcome.detail}")
            records = c.uploads
            if store == "in-place":
                assert "read back mixed" in outcome.detail
                assert "previous mission restored (read back)" in outcome.detail
                assert "upload a mission again" not in outcome.detail   # the guess gives way to the read-back
                assert len(restarts) == 2                       # the failed upload, the restore
                assert [r.result for r in records] == ["success", "rejected", "success"]
            else:
                assert "previous mission read back intact" in outcome.detail
                assert len(restarts) == 1, "a restore upload was sent to a vehicle that kept its mission"
                assert [r.result for r in records] == ["success", "rejected"]
            # the soak's verdict: the vehicle must hold the last successful upload
            last_good = [r for r in records if r.result == "success"][-1]
            assert last_good.crc == mission_crc(held, 1) == mission_crc(old.items, 1)
            if store == "in-place":
                # the run's end: no read-back nor restore (its settle bounds every upload)
                c.stop("the test ends")
                outcome = await c.upload(ac, new)
                assert not outcome.ok and "not checked nor restored: the run is ending" in outcome.detail
                assert len(restarts) == 3 and len(c.uploads) == 4
        finally:
            await hub.close()
            await check.close()

    asyncio.run(main())


def test_an_upload_cut_by_the_link_is_restored_on_an_in_place_vehicle(processes):
    """The link loses the vehicle's requests from item `cut` on, until a
    MISSION_ACK ends the upload (the planner's CANCELLED, which ArduPilot
    ignores, or the vehicle's own):
    the in-place vehicle holds the new mission's first items over its old
    ones and still receives (downloads DENIED until its own 8 s timeout).
    The controller waits that out, restores the previous plan and says so."""
    from .lossproxy import LossProxy

    cut = 4
    port, check_port = free_udp_port(), free_udp_port()

    async def main():
        proxy = await LossProxy(("127.0.0.1", port)).start()
        cutting = [True]
        to_planner, to_vehicle = proxy._from_downstream, proxy._from_upstream

        def lose_late_requests(data: bytes, peer) -> None:
            msgs = mav_parser().parse_buffer(data) or []
            if cutting[0] and any(m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST")
                                  and m.seq >= cut for m in msgs):
                return
            to_planner(data, peer)

        def heal_on_give_up(peer, data: bytes) -> None:
            msgs = mav_parser().parse_buffer(data) or []
            if any(m.get_type() == "MISSION_ACK" for m in msgs):
                cutting[0] = False            # the link is back for the read-back and the restore
            to_vehicle(peer, data)
        proxy._from_downstream, proxy._from_upstream = lose_late_requests, heal_on_give_up
        processes.start("-m", "sitl", "--vehicle", "fixedwing", "--speedup", str(SPEEDUP),
                        "--mission-store", "in-place", "--gcs", f"udp:127.0.0.1:{proxy.address[1]}",
                        "--api-port-base", "0", "--out", f"udp:127.0.0.1:{check_port}")
        clock = MissionClock(SPEEDUP)
        hub, check = await planner_and_readback(clock, port, check_port)
        try:
            c = MissionController(load_mission(ROOT / "missions" / "two-planes.xml"), hub, clock,
                                  Timeline(), RunOptions(tcas=False))
            ac = next(a for a in c.state.aircraft.values() if a.spec.sysid == 1)
            rng = random.Random(9)
            cutting[0] = False
            old = PlannedMission(tuple(_mission(rng, 10, True)), loiter_seq=9)
            assert (await c.upload(ac, old)).ok
            ac.plan = old
            cutting[0] = True
            new = PlannedMission(tuple(_mission(rng, 16, True)), loiter_seq=15)
            outcome = await c.upload(ac, new)
            # ended by the planner's give-up or the vehicle's own 8 s timeout (its CANCELLED)
            assert outcome.result.value in ("timeout", "rejected") and outcome.item == cut - 1, outcome
            held = await _read_back(check)
            assert mission_difference(old.items, held, 1) is None, (
                f"the vehicle holds a mixed mission ({len(held)} items): {outcome.detail}")
            assert "previous mission restored (read back)" in outcome.detail, outcome.detail
            assert [r.result for r in c.uploads] == ["success", outcome.result.value, "success"]
        finally:
            proxy.close()
            await hub.close()
            await check.close()

    asyncio.run(main())


def mav_parser():
    from pymavlink.dialects.v20 import ardupilotmega as mav
    return mav.MAVLink(None)
