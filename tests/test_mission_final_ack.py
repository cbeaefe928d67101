"""The planner's upload against the vehicle's own mission servers (ArduPilot
and PX4 semantics), wired back to back without sockets, with chosen
messages lost: the end of an upload is the hard part."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.mission_client import MissionUpload, TransferResult, mission_difference
from planner.link.wire import MissionItem
from sitl.mavlink.mission_server import MissionServer
from sitl.mavlink.px4_mission import Px4MissionServer
from sitl.mission_item import MissionItem as StoredItem

HOME = StoredItem(0, 0, 16, x=435645000, y=14790000, z=150.0)


def _wire(msg, sysid, compid):
    """msg as the other side receives it (packed with this sender's header)."""
    buf = msg.pack(mav.MAVLink(None, srcSystem=sysid, srcComponent=compid))
    (out,) = mav.MAVLink(None).parse_buffer(buf)
    return out


def _items(n, alt=50.0):
    return [MissionItem(16, 6 if i else 0, param1=float(i % 3), x=435645000 + 1000 * i,
                        y=14790000 - 500 * i, z=alt + i) for i in range(n)]


def _held(server, home_at_seq0=True):
    stored = server.items if home_at_seq0 else server.items[1:]
    return tuple(MissionItem(it.command, it.frame, it.param1, it.param2, it.param3, it.param4,
                             it.x, it.y, it.z, it.autocontinue) for it in stored)


def _run(upload, server, drop, t_end=30.0, step=0.05):
    """Drive both state machines in mission time; `drop(msg)` True loses a
    vehicle->planner message. Returns the messages the vehicle sent."""
    t = 0.0
    to_vehicle = upload.start(t)
    sent = []
    while not upload.done and t < t_end:
        to_planner = []
        for m in to_vehicle:
            to_planner += server.handle(_wire(m, 255, 190), t)
        to_planner += server.tick(t)
        to_vehicle = []
        for m in to_planner:
            sent.append(m)
            if not drop(m):
                to_vehicle += upload.handle(_wire(m, 1, 1), t)
        t += step
        to_vehicle += upload.tick(t)
    return sent


def _is_accept(m):
    return m.get_type() == "MISSION_ACK" and m.type == 0


def test_ardupilot_lost_final_ack_is_settled_by_reading_back():
    """ArduPilot answers the resent last item with ERROR (no longer
    receiving); the client reads the mission back and finds it complete."""
    server = MissionServer(1, lambda: HOME)
    items = _items(5)
    up = MissionUpload(1, 1, items, home_at_seq0=True)
    sent = _run(up, server, drop=_is_accept)
    assert up.outcome.ok, up.outcome
    assert "read back and identical" in up.outcome.detail
    assert any(m.get_type() == "MISSION_ACK" and m.type == 1 for m in sent)   # the ERROR
    assert mission_difference(tuple(items), _held(server), 1) is None


def test_an_ambiguous_end_that_cannot_be_read_back_is_unsettled():
    """Every ACCEPTED and every item the read-back asks for are lost: the
    vehicle holds the new mission, and the outcome must not call it kept
    or failed. It is a TIMEOUT marked unsettled, so whoever checks accepts
    either whole mission; a clean failure (old mission kept) is not."""
    server = MissionServer(1, lambda: HOME)
    items = _items(5)
    up = MissionUpload(1, 1, items, home_at_seq0=True)
    _run(up, server, drop=lambda m: _is_accept(m) or (
        m.get_type() == "MISSION_ITEM_INT" and up._verify is not None), t_end=300.0)
    assert up.outcome.result is TransferResult.TIMEOUT and up.outcome.unsettled, up.outcome
    assert "could not be read back" in up.outcome.detail
    assert mission_difference(tuple(items), _held(server), 1) is None
    # a failure before the last item is out is settled: the old mission stays
    server = MissionServer(1, lambda: HOME)
    up = MissionUpload(1, 1, items, home_at_seq0=True)
    _run(up, server, drop=lambda m: m.get_type() == "MISSION_REQUEST_INT" and m.seq == 3, t_end=300.0)
    assert up.done and not up.outcome.ok and not up.outcome.unsettled, up.outcome
    assert len(_held(server)) == 1


def test_px4_lost_final_ack_is_acked_again():
    server = Px4MissionServer(1, lambda: HOME)
    items = _items(4)
    lost = []

    def drop_first_accept(m):
        if _is_accept(m) and not lost:
            lost.append(m)
            return True
        return False
    up = MissionUpload(1, 1, items, home_at_seq0=False)
    _run(up, server, drop=drop_first_accept)
    assert lost and up.outcome.ok and "resending the last item" in up.outcome.detail
    assert mission_difference(tuple(items), _held(server, False), 0) is None


def test_upload_cancelled_by_the_vehicle_keeps_the_old_mission_and_says_so():
    """The vehicle never gets the last item (ArduPilot cancels after 8 s):
    the failure names the item, and the old mission is still there."""
    server = MissionServer(1, lambda: HOME)
    old = _items(3, alt=90.0)
    first = MissionUpload(1, 1, old)
    _run(first, server, drop=lambda m: False)
    assert first.outcome.ok
    new = _items(6)

    def lose_requests_for_last(m):
        return m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.seq == 5
    up = MissionUpload(1, 1, new)
    _run(up, server, drop=lose_requests_for_last)
    assert up.outcome.result is TransferResult.TIMEOUT
    assert up.outcome.item == 4 and "after item 4" in up.outcome.detail
    assert mission_difference(tuple(old), _held(server), 1) is None


def test_duplicates_answered_invalid_sequence_do_not_end_the_upload():
    """Every item sent twice: ArduPilot answers each duplicate with
    INVALID_SEQUENCE, and the upload still completes."""
    server = MissionServer(1, lambda: HOME)
    items = _items(6)
    up = MissionUpload(1, 1, items)
    t = 0.0
    to_vehicle = up.start(t)
    acks = []
    while not up.done and t < 20:
        out = []
        for m in to_vehicle + [x for x in to_vehicle if x.get_type() == "MISSION_ITEM_INT"]:
            out += server.handle(_wire(m, 255, 190), t)
        out += server.tick(t)
        acks += [m.type for m in out if m.get_type() == "MISSION_ACK"]
        to_vehicle = [r for m in out for r in up.handle(_wire(m, 1, 1), t)]
        t += 0.05
        to_vehicle += up.tick(t)
    assert up.outcome.ok and 13 in acks
    assert mission_difference(tuple(items), _held(server), 1) is None
