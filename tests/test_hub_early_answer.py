"""The hub answers a mission transfer's step (the next item, the next
request) before it decodes the datagram that asks for it, once its checks
pass on the frame's bytes, and then does all its usual bookkeeping: the
tlog keeps each request before its answer, every item goes out once, and a
frame that fails a check (another GCS's, an impostor's, unsigned on a
signed link, a second transaction) gets nothing early."""
from __future__ import annotations

import asyncio
from pathlib import Path

from pymavlink import mavutil

from planner.clock import MissionClock
from planner.link.hub import Hub, Route
from planner.link.mission_client import MissionDownload, MissionUpload
from planner.link.signing import Signing, SigningKey
from planner.link.tlog import TlogWriter
from planner.link.wire import MAV, MissionItem

from .support import RecordingTransport

VEHICLE = ("127.0.0.1", 14555)


def _items(n: int) -> list[MissionItem]:
    return [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=435645000 + i, y=14790000, z=50.0 + i) for i in range(n)]


def _tlog(path: Path) -> list[tuple[int, str, int | None]]:
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while (m := log.recv_msg()) is not None:
        out.append((m.get_srcSystem(), m.get_type(), getattr(m, "seq", None)))
    return out


class _Vehicle:
    """Frames as sysid 1's autopilot sends them."""

    def __init__(self) -> None:
        self.enc = MAV.MAVLink(None, srcSystem=1, srcComponent=1)

    def frame(self, msg) -> bytes:
        return bytes(msg.pack(self.enc))


async def _upload(hub: Hub, link: RecordingTransport, n: int, sends_at_tap: list[tuple[int, int]]):
    v = _Vehicle()
    hub._on_datagram(link, v.frame(MAV.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)), VEHICLE)  # route
    txn = MissionUpload(1, 1, _items(n))
    task = asyncio.get_running_loop().create_task(hub.run(txn))
    await asyncio.sleep(0)
    for seq in range(n):
        hub._on_datagram(link, v.frame(MAV.MAVLink_mission_request_int_message(255, 190, seq, 0)), VEHICLE)
    hub._on_datagram(link, v.frame(MAV.MAVLink_mission_ack_message(255, 190, 0, 0)), VEHICLE)
    return await asyncio.wait_for(task, 1.0)


def _sent_types(link: RecordingTransport) -> list[tuple[str, int | None]]:
    parser = MAV.MAVLink(None)
    out = []
    for data in link.sent:
        m = parser.parse_char(data)
        out.append((m.get_type(), getattr(m, "seq", None)))
    return out


def test_an_upload_step_is_answered_before_the_request_is_handed_on_and_logged_after_it(tmp_path):
    tlog = TlogWriter(tmp_path / "up.tlog", lambda: 0.0)
    hub = Hub(MissionClock(1.0), tlog=tlog)
    link = RecordingTransport()
    at_tap: list[tuple[int, int]] = []
    hub.tap(lambda m: m.get_type() == "MISSION_REQUEST_INT" and at_tap.append((m.seq, len(link.sent))))
    outcome = asyncio.run(_upload(hub, link, 6, at_tap))
    tlog.close()
    assert outcome.ok
    # each item once, in order, after the COUNT
    assert _sent_types(link) == [("MISSION_COUNT", None)] + [("MISSION_ITEM_INT", s) for s in range(6)]
    # from item 1 on (prefetched), the item was out before the tap heard the request
    assert [(s, n) for s, n in at_tap] == [(0, 1)] + [(s, s + 2) for s in range(1, 6)]
    # and the tlog still holds each request before the item that answers it
    expected = [(255, "MISSION_COUNT", None)]
    for s in range(6):
        expected += [(1, "MISSION_REQUEST_INT", s), (255, "MISSION_ITEM_INT", s)]
    assert [r for r in _tlog(tmp_path / "up.tlog") if r[1] != "HEARTBEAT"] == expected + [(1, "MISSION_ACK", None)]


def test_a_download_step_is_answered_early_and_logged_in_order(tmp_path):
    tlog = TlogWriter(tmp_path / "down.tlog", lambda: 0.0)
    hub = Hub(MissionClock(1.0), tlog=tlog)
    link = RecordingTransport()
    at_tap: list[tuple[int, int]] = []
    hub.tap(lambda m: m.get_type() == "MISSION_ITEM_INT" and at_tap.append((m.seq, len(link.sent))))
    items = _items(5)

    async def run():
        v = _Vehicle()
        hub._on_datagram(link, v.frame(MAV.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)), VEHICLE)
        task = asyncio.get_running_loop().create_task(hub.run(MissionDownload(1, 1)))
        await asyncio.sleep(0)
        hub._on_datagram(link, v.frame(MAV.MAVLink_mission_count_message(255, 190, 5, 0)), VEHICLE)
        for seq, it in enumerate(items):
            hub._on_datagram(link, v.frame(it.to_message(255, 190, seq, 0)), VEHICLE)
        return await asyncio.wait_for(task, 1.0)

    outcome = asyncio.run(run())
    tlog.close()
    assert outcome.ok and list(outcome.items) == items
    assert _sent_types(link) == [("MISSION_REQUEST_LIST", None)] + [
        ("MISSION_REQUEST_INT", s) for s in range(5)] + [("MISSION_ACK", None)]
    # the request for item s + 1 was out before the tap heard item s (all but the last, answered by the ACK)
    assert at_tap == [(s, s + 3) for s in range(4)] + [(4, 6)]
    records = [r for r in _tlog(tmp_path / "down.tlog") if r[1] != "HEARTBEAT"]
    expected = [(255, "MISSION_REQUEST_LIST", None), (1, "MISSION_COUNT", None), (255, "MISSION_REQUEST_INT", 0)]
    for s in range(5):
        expected += [(1, "MISSION_ITEM_INT", s)] + ([(255, "MISSION_REQUEST_INT", s + 1)] if s < 4 else [])
    assert records == expected + [(255, "MISSION_ACK", None)]


def _one_request(hub: Hub, link: RecordingTransport, request, address=VEHICLE, txns: int = 1) -> tuple[int, int]:
    """Sends before the tap heard `request` (item 1 of an upload whose item 0
    went the usual way), and sends in all."""
    v = _Vehicle()
    heard: list[int] = []
    hub.tap(lambda m: m.get_type() == "MISSION_REQUEST_INT" and m.seq == 1 and heard.append(len(link.sent)))

    async def run():
        hub._on_datagram(link, v.frame(MAV.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)), VEHICLE)
        loop = asyncio.get_running_loop()
        tasks = [loop.create_task(hub.run(MissionUpload(1, 1, _items(4)))) for _ in range(txns)]
        await asyncio.sleep(0)
        hub._on_datagram(link, v.frame(MAV.MAVLink_mission_request_int_message(255, 190, 0, 0)), VEHICLE)
        before = len(link.sent)
        hub._on_datagram(link, v.frame(request), address)
        after = len(link.sent)   # before the cancels below send their MISSION_ACK CANCELLED
        for t in tasks:
            t.cancel()
        return before, after

    before, after = asyncio.run(run())
    return (heard[0] - before if heard else -1), after - before


def test_no_early_answer_when_a_check_on_the_frame_fails():
    request = MAV.MAVLink_mission_request_int_message(255, 190, 1, 0)
    # the control: answered before the tap
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), request) == (1, 1)
    # addressed to another ground station: never answered
    other_gcs = MAV.MAVLink_mission_request_int_message(245, 190, 1, 0)
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), other_gcs) == (0, 0)
    # a second sender of sysid 1 at another address: ignored, not even tapped
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), request, ("127.0.0.1", 9)) == (-1, 0)
    # another mission type than the upload's: not its answer
    fence = MAV.MAVLink_mission_request_int_message(255, 190, 1, 1)
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), fence) == (0, 0)
    # two transactions with the vehicle: the usual path alone (each answers, after the tap)
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), request, txns=2) == (0, 2)


def test_no_early_answer_to_an_unsigned_request_on_a_signed_link():
    hub = Hub(MissionClock(1.0), signing=Signing(SigningKey(bytes(range(32)), "test"), lambda: 1.7e9))
    link = RecordingTransport()

    async def run():
        v = _Vehicle()
        hub.routes[1] = Route(link, VEHICLE, hub.clock.now())   # as if heard signed
        task = asyncio.get_running_loop().create_task(hub.run(MissionUpload(1, 1, _items(3))))
        await asyncio.sleep(0)
        txn = hub._active[0][0]
        txn.handle(MAV.MAVLink_mission_request_int_message(255, 190, 0, 0), hub.clock.now())
        txn.prefetch()   # item 1 ready: only signing stands between a request and an early answer
        sent = len(link.sent)
        for seq in (1, 1, 1):
            hub._on_datagram(link, v.frame(MAV.MAVLink_mission_request_int_message(255, 190, seq, 0)), VEHICLE)
        task.cancel()
        return len(link.sent) - sent

    assert asyncio.run(run()) == 0 and hub.unauthenticated == 3


def test_answer_early_off_restores_the_old_order(monkeypatch):
    """hub.ANSWER_EARLY = False: each step is answered after the request
    went through routes, tlog and taps, as before."""
    import planner.link.hub as hub_module
    monkeypatch.setattr(hub_module, "ANSWER_EARLY", False)
    request = MAV.MAVLink_mission_request_int_message(255, 190, 1, 0)
    assert _one_request(Hub(MissionClock(1.0)), RecordingTransport(), request) == (0, 1)
