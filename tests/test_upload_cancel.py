"""An upload whose caller is cancelled half-way (the run ends, the aircraft
dies, a task is replanned) against `python -m sitl` in its own process, on
real UDP: the transfer stops on the wire with MISSION_ACK CANCELLED and an
outcome naming the item, and the vehicle keeps the mission it had, read
back over a second, separate link (as scripts/soak checks).

Before, the hub kept ticking a transaction nobody awaited: the upload went
on unseen, the vehicle took the whole new mission, and no record of it was
ever made (the soak's "held a mission never sent", seed 100173)."""
from __future__ import annotations

import asyncio
import random

import pytest

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.mission_client import (MissionUpload, TransferResult,
                                         mission_difference)
from planner.link.wire import MAV, MissionItem
from pymavlink.dialects.v20 import ardupilotmega as mav

from .support import free_udp_port, planner_and_readback, read_back_mission, wait_until
from .test_lossy_links import _mission

SPEEDUP = 20.0
CUT_AT = 4          # the upload is cancelled once the vehicle asks for this item
COUNT = 30


_wait = wait_until
_read_back = read_back_mission


@pytest.mark.parametrize("kind", ["fixedwing", "multirotor:px4"])
def test_cancelled_upload_stops_on_the_wire_and_leaves_the_old_mission(processes, kind):
    home0 = not kind.endswith(":px4")
    first = 1 if home0 else 0
    port, check_port = free_udp_port(), free_udp_port()
    processes.start("-m", "sitl", "--vehicle", kind, "--speedup", str(SPEEDUP),
                    "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0",
                    "--out", f"udp:127.0.0.1:{check_port}")

    async def main():
        clock = MissionClock(SPEEDUP)
        hub, check = await planner_and_readback(clock, port, check_port)
        try:
            rng = random.Random(3)
            old = _mission(rng, 8, home0)
            done = await hub.run(MissionUpload(1, 1, old, home_at_seq0=home0))
            assert done.ok, done

            new = _mission(rng, COUNT, home0)
            upload = MissionUpload(1, 1, new, home_at_seq0=home0)
            task = asyncio.get_running_loop().create_task(hub.run(upload))

            def cut(msg) -> None:
                if (msg.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST")
                        and msg.get_srcSystem() == 1 and msg.seq == CUT_AT):
                    task.cancel()
            hub.subscribe(cut)
            with pytest.raises(asyncio.CancelledError):
                await task
            assert upload.outcome is not None and upload.outcome.result is TransferResult.CANCELLED
            assert upload.outcome.item is not None and CUT_AT <= upload.outcome.item < COUNT - 1
            assert f"at item {upload.outcome.item} of {COUNT}" in upload.outcome.detail
            assert "MISSION_ACK CANCELLED sent" in upload.outcome.detail
            assert not upload.outcome.unsettled    # the last item never went: the old one stays
            assert hub.in_flight(MissionUpload) == 0
            # a ghost transaction would answer the vehicle's re-requests meanwhile
            await _wait(lambda: clock.now() > 10.0 + upload.progress_at, "the vehicle's own timeout")
            held = await _read_back(check)
            assert mission_difference(tuple(new), held, first) is not None, \
                "the cancelled upload went on unseen: the vehicle holds the whole new mission"
            assert mission_difference(tuple(old), held, first) is None, \
                f"the vehicle holds neither mission: {len(held)} items"
        finally:
            await hub.close()
            await check.close()

    asyncio.run(main())


def test_cancel_after_the_last_item_says_the_outcome_is_unknown():
    """Cut between the last item and its ACK: either mission may be on the
    vehicle, and the outcome says it could not be read back (the soak then
    accepts either)."""
    from .test_mission_final_ack import _wire

    items = _mission(random.Random(1), 3, True)
    up = MissionUpload(1, 1, items)
    up.start(0.0)
    for seq in range(3):
        up.handle(_wire(mav.MAVLink_mission_request_int_message(255, 190, seq, 0), 1, 1), 0.1 * seq)
    out = up.cancel(0.5, "the run ended")
    assert [m.type for m in out] == [MAV.MAV_MISSION_OPERATION_CANCELLED]
    assert up.outcome.result is TransferResult.CANCELLED
    assert "could not be read back" in up.outcome.detail and up.outcome.item == 2
    assert up.outcome.unsettled


def test_the_run_end_lets_an_upload_in_flight_end_and_reports_it(processes, tmp_path):
    """`python -m planner run` ends (its --max-duration) while its first
    standby upload is stuck half-way: the vehicle's requests from item
    CUT_AT on are lost. The run waits for the upload to end by itself (no
    progress for GIVE_UP, or the vehicle's own timeout: a failure naming the
    item) and reports it; before, the run's end cancelled it and no record
    of it was made at all."""
    import json
    import subprocess

    from planner.mission.xmlio import load_mission

    from .lossproxy import LossProxy
    from .support import ROOT, start_fleet

    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    planner_port, check_port = free_udp_port(), free_udp_port()

    async def main():
        proxy = await LossProxy(("127.0.0.1", planner_port)).start()
        forward = proxy._from_downstream

        def lose_late_requests(data: bytes, peer) -> None:
            msgs = MAV.MAVLink(None).parse_buffer(data) or []
            if any(m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.seq >= CUT_AT
                   for m in msgs):
                return
            forward(data, peer)
        proxy._from_downstream = lose_late_requests
        clock = MissionClock(SPEEDUP)
        check = Hub(clock, sysid=254)
        try:
            await check.connect(f"udpin:127.0.0.1:{check_port}")
            start_fleet(processes, mission, proxy.address[1], SPEEDUP,
                        "--out", f"udp:127.0.0.1:{check_port}")
            await _wait(lambda: 1 in check.routes, "the vehicle's heartbeat")
            before = await _read_back(check)
            planner = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--connect",
                                      f"udpin:127.0.0.1:{planner_port}", "--speedup", str(SPEEDUP),
                                      "--out", str(tmp_path), "--max-duration", "4", "--quiet",
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            await _wait(lambda: planner.poll() is not None, "the planner's end", wall=120.0)
            out = planner.stdout.read()
            assert "Traceback" not in out, out[-2000:]
            held = await _read_back(check)
            return out, before, held
        finally:
            proxy.close()
            await check.close()

    out, before, held = asyncio.run(main())
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert summary["finished"].startswith("gave up"), summary["finished"]
    ups = [u for u in summary["uploads"] if u["sysid"] == 1]
    assert len(ups) == 1, f"the standby upload in flight at the run's end was not reported: {summary['uploads']}"
    (u,) = ups
    # ended by the planner's give-up or by the vehicle's own 8 s timeout (its CANCELLED)
    assert u["result"] in ("timeout", "rejected") and u["item"] == CUT_AT - 1, u
    assert f"item {CUT_AT - 1}" in u["detail"], u
    errors = [e["text"] for e in summary["timeline"] if e["kind"] == "error" and e["subject"] == "near"]
    assert any("standby mission upload failed" in t for t in errors), errors
    assert mission_difference(before, held, 1) is None, "the vehicle lost its previous mission"


@pytest.mark.parametrize("home0", [True, False])
def test_a_failure_part_way_says_what_an_ardupilot_vehicle_is_left_holding(home0):
    """ArduPilot writes an upload in place (the count truncates, each item
    replaces): a failure at item 3 leaves items 0-2 of it over the old
    mission, and the outcome says so; PX4 switches on the final ACK only."""
    from .test_mission_final_ack import _run   # the two state machines back to back
    from sitl.mavlink.mission_server import MissionServer
    from sitl.mavlink.px4_mission import Px4MissionServer
    from sitl.mission_item import MissionItem as StoredItem

    home = StoredItem(0, 0, 16, x=435645000, y=14790000, z=150.0)
    server = MissionServer(1, lambda: home) if home0 else Px4MissionServer(1, lambda: home)
    items = _mission(random.Random(2), 6, home0)
    items[3] = MissionItem(60000, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=items[3].x, y=items[3].y,
                           z=50.0)   # no such command: UNSUPPORTED
    up = MissionUpload(1, 1, items, home_at_seq0=home0)
    _run(up, server, drop=lambda m: False)
    assert up.outcome.result is TransferResult.REJECTED and up.outcome.item == 3, up.outcome
    note = "cut to 6 items, items 0-2 replaced by this upload's"
    assert (note in up.outcome.detail) is home0, up.outcome.detail


def test_px4_drops_an_upload_its_gcs_cancels():
    """PX4's handle_mission_ack: CANCELLED from the uploading GCS ends the
    transfer at once (another GCS may upload now, not after 5 s), the stored
    mission untouched."""
    from .test_mission_final_ack import HOME, _wire
    from sitl.mavlink.px4_mission import Px4MissionServer

    server = Px4MissionServer(1, lambda: HOME)
    up = MissionUpload(1, 1, _mission(random.Random(4), 5, False), home_at_seq0=False)
    out = up.start(0.0)
    for _ in range(3):                        # items 0 and 1 taken, item 2 asked for
        replies = [r for m in out for r in server.handle(_wire(m, 255, 190), 0.0)]
        out = [o for r in replies for o in up.handle(_wire(r, 1, 1), 0.0)]
    assert server.upload is not None
    for m in up.cancel(0.1, "test"):
        server.handle(_wire(m, 255, 190), 0.1)
    assert server.upload is None and server.count == 0
    other = mav.MAVLink_mission_count_message(1, 1, 2, 0)
    (answer,) = server.handle(_wire(other, 254, 190), 0.2)
    assert answer.get_type() == "MISSION_REQUEST_INT", answer


def test_an_upload_cut_off_is_in_the_run_report(processes):
    """The planner's own upload (MissionController.upload, what the run
    report lists) cancelled half-way against `python -m sitl`: the report
    gets a cancelled upload naming its item, and the timeline an error;
    before, a cancelled upload left no trace at all."""
    from planner.mission.xmlio import load_mission
    from planner.runtime.controller import MissionController, RunOptions
    from planner.runtime.timeline import Timeline

    from .support import ROOT, start_fleet

    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)

    async def main():
        clock = MissionClock(SPEEDUP)
        hub = Hub(clock)
        try:
            await hub.connect(f"udpin:127.0.0.1:{port}")
            timeline = Timeline()
            c = MissionController(mission, hub, clock, timeline, RunOptions(tcas=False, fleet_timeout=1200.0))
            await c._wait_for_fleet()
            ac = c.state.aircraft["near"]
            plan = c.builder.standby(ac.spec, ac.profile, takeoff=True)
            task = asyncio.get_running_loop().create_task(c.upload(ac, plan))

            def cut(msg) -> None:
                if msg.get_type() == "MISSION_REQUEST_INT" and msg.get_srcSystem() == 1 and msg.seq == 2:
                    task.cancel()
            hub.subscribe(cut)
            with pytest.raises(asyncio.CancelledError):
                await task
            return c.uploads, timeline.events
        finally:
            await hub.close()

    uploads, events = asyncio.run(main())
    assert len(uploads) == 1, uploads
    (u,) = uploads
    assert u.result == "cancelled" and u.item is not None and 2 <= u.item < u.items - 1, u
    assert f"at item {u.item} of {u.items}" in u.detail, u
    assert any(e.kind == "error" and e.subject == "near" and "cancelled" in e.text for e in events), events
