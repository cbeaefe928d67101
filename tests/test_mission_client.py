"""The planner's mission upload/download state machines against a scripted
vehicle, with messages lost and duplicated on the way (no sockets)."""
from __future__ import annotations

from planner.link.mission_client import (COUNT_RESEND, DOWNLOAD_RESENDS, GIVE_UP, ITEM_TIMEOUT,
                                         MissionDownload, MissionUpload, TransferResult)
from planner.link.wire import MAV, MissionItem

VEHICLE = 7


def _from_vehicle(msg):
    """Give a message the header a vehicle's packet would have."""
    mav = MAV.MAVLink(None, srcSystem=VEHICLE, srcComponent=1)
    msg.pack(mav)
    return msg


def _items(n: int) -> list[MissionItem]:
    return [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=int(43e7) + i, y=int(1e7) + i, z=50.0 + i)
            for i in range(n)]


def _request(seq: int, kind: str = "MISSION_REQUEST_INT"):
    cls = (MAV.MAVLink_mission_request_int_message if kind == "MISSION_REQUEST_INT"
           else MAV.MAVLink_mission_request_message)
    return _from_vehicle(cls(255, 190, seq, 0))


def _ack(result: int):
    return _from_vehicle(MAV.MAVLink_mission_ack_message(255, 190, result, 0))


def test_upload_sends_each_requested_item_and_succeeds_on_accept():
    items = _items(3)
    up = MissionUpload(VEHICLE, 1, items)
    (count,) = up.start(0.0)
    assert count.get_type() == "MISSION_COUNT" and count.count == 3
    sent = []
    for seq in range(3):
        (item,) = up.handle(_request(seq, "MISSION_REQUEST" if seq == 1 else "MISSION_REQUEST_INT"), 0.1)
        assert item.get_type() == "MISSION_ITEM_INT" and item.seq == seq
        sent.append(MissionItem.from_message(item))
    assert sent == items
    assert not up.done
    up.handle(_ack(MAV.MAV_MISSION_ACCEPTED), 0.2)
    assert up.done and up.outcome.result is TransferResult.SUCCESS


def test_upload_lost_count_is_resent_and_lost_item_is_resent():
    up = MissionUpload(VEHICLE, 1, _items(2))
    up.start(0.0)
    assert up.tick(COUNT_RESEND / 2) == []         # not yet
    (again,) = up.tick(COUNT_RESEND + 0.01)         # MISSION_COUNT was lost
    assert again.get_type() == "MISSION_COUNT"
    up.handle(_request(0), 2.0)
    assert up.tick(2.0 + ITEM_TIMEOUT / 2) == []
    (resent,) = up.tick(2.0 + ITEM_TIMEOUT + 0.01)  # the vehicle's next request was lost
    assert resent.get_type() == "MISSION_ITEM_INT" and resent.seq == 0
    up.handle(_request(1), 2.5)
    up.handle(_ack(MAV.MAV_MISSION_ACCEPTED), 2.6)
    assert up.outcome.ok


def test_upload_duplicated_request_answers_again_and_stale_accept_is_ignored():
    up = MissionUpload(VEHICLE, 1, _items(3))
    up.start(0.0)
    first = up.handle(_request(0), 0.1)
    dup = up.handle(_request(0), 0.1)               # duplicated datagram
    assert [m.seq for m in first] == [m.seq for m in dup] == [0]
    up.handle(_ack(MAV.MAV_MISSION_ACCEPTED), 0.2)   # an old transfer's ACK
    assert not up.done
    up.handle(_request(1), 0.3)
    up.handle(_request(2), 0.4)
    up.handle(_ack(MAV.MAV_MISSION_ACCEPTED), 0.5)
    assert up.outcome.ok


def test_upload_error_ack_names_the_item_and_reason():
    up = MissionUpload(VEHICLE, 1, _items(4))
    up.start(0.0)
    up.handle(_request(0), 0.1)
    up.handle(_request(1), 0.2)
    up.handle(_ack(MAV.MAV_MISSION_NO_SPACE), 0.3)
    assert up.outcome.result is TransferResult.REJECTED
    assert up.outcome.item == 1
    assert "NO_SPACE" in up.outcome.detail


def _complete(up: MissionUpload, first: int, t: float) -> None:
    """The vehicle asks for items `first`.. in turn, then accepts the upload."""
    for seq in range(first, len(up.items)):
        t += 0.1
        up.handle(_request(seq), t)
    up.handle(_ack(MAV.MAV_MISSION_ACCEPTED), t + 0.1)


def test_upload_outlives_a_stale_error_before_its_first_request():
    """A lossy link delivered the vehicle's ERROR to a late copy of the
    last upload's final item just after this COUNT: not a refusal of it."""
    up = MissionUpload(VEHICLE, 1, _items(2))
    up.start(0.0)
    (again,) = up.handle(_ack(MAV.MAV_MISSION_ERROR), 0.05)
    assert not up.done and again.get_type() == "MISSION_COUNT" and again.count == 2
    _complete(up, 0, 0.05)
    assert up.outcome.ok, up.outcome


def test_upload_refused_at_its_count_is_refused_again_then_fails():
    up = MissionUpload(VEHICLE, 1, _items(2))
    up.start(0.0)
    assert up.handle(_ack(MAV.MAV_MISSION_NO_SPACE), 0.05)      # the COUNT again
    up.handle(_ack(MAV.MAV_MISSION_NO_SPACE), 0.1)              # its answer: a refusal
    assert up.outcome.result is TransferResult.REJECTED and "NO_SPACE" in up.outcome.detail


def test_upload_ignores_a_denied_download_once_its_items_flow():
    """ArduPilot denies a download while it receives: a late copy of our own
    MISSION_REQUEST_LIST, not a refusal of the upload it is taking."""
    up = MissionUpload(VEHICLE, 1, _items(3))
    up.start(0.0)
    up.handle(_request(0), 0.1)
    assert up.handle(_ack(MAV.MAV_MISSION_DENIED), 0.15) == [] and not up.done
    _complete(up, 1, 0.15)
    assert up.outcome.ok, up.outcome


def test_upload_gives_up_after_retries_and_cancels_on_the_vehicle():
    up = MissionUpload(VEHICLE, 1, _items(2))
    up.start(0.0)
    now, out, sent = 0.0, [], 0
    while not up.done:
        now += 0.05
        out = up.tick(now)
        sent += bool(out)
    assert up.outcome.result is TransferResult.TIMEOUT
    assert GIVE_UP < now < GIVE_UP + 0.1 and sent >= GIVE_UP / COUNT_RESEND - 1
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == MAV.MAV_MISSION_OPERATION_CANCELLED


def test_upload_ignores_other_systems():
    up = MissionUpload(VEHICLE, 1, _items(1))
    up.start(0.0)
    other = MAV.MAVLink_mission_request_int_message(255, 190, 0, 0)
    other.pack(MAV.MAVLink(None, srcSystem=VEHICLE + 1, srcComponent=1))
    assert up.handle(other, 0.1) == []


def _item_msg(item: MissionItem, seq: int):
    return _from_vehicle(item.to_message(255, 190, seq))


def test_download_with_lost_and_duplicated_items():
    items = _items(3)
    down = MissionDownload(VEHICLE, 1)
    (req,) = down.start(0.0)
    assert req.get_type() == "MISSION_REQUEST_LIST"
    (r0,) = down.handle(_from_vehicle(MAV.MAVLink_mission_count_message(255, 190, 3, 0)), 0.1)
    assert r0.seq == 0
    (r1,) = down.handle(_item_msg(items[0], 0), 0.2)
    assert r1.seq == 1
    assert down.handle(_item_msg(items[0], 0), 0.2) == []    # duplicate: ignored
    (again,) = down.tick(5.0)                                # item 1 lost: ask again
    assert again.get_type() == "MISSION_REQUEST_INT" and again.seq == 1
    down.handle(_item_msg(items[1], 1), 5.1)
    (ack,) = down.handle(_item_msg(items[2], 2), 5.2)
    assert ack.get_type() == "MISSION_ACK" and ack.type == MAV.MAV_MISSION_ACCEPTED
    assert down.outcome.ok and list(down.outcome.items) == items


def _stalled_download(period: float) -> tuple[MissionDownload, float, int]:
    """A download whose item 1 never comes, ticked every `period` mission s
    (as the hub's wall floor spaces resends at a high speedup): the mission
    time it gave up at and the requests it sent for item 1."""
    items = _items(3)
    down = MissionDownload(VEHICLE, 1)
    down.start(0.0)
    down.handle(_from_vehicle(MAV.MAVLink_mission_count_message(255, 190, 3, 0)), 0.1)
    down.handle(_item_msg(items[0], 0), 0.2)       # progress at 0.2; then nothing
    now, sent = 0.2, 0
    while not down.done and now < 120:
        now += period
        sent += bool(down.tick(now))
    return down, now, sent


def test_download_gives_up_after_the_time_and_enough_resends():
    # ticked often (1x, a fast link): the time bound ends it
    down, now, sent = _stalled_download(0.05)
    assert down.outcome.result is TransferResult.TIMEOUT and down.outcome.item == 1
    assert GIVE_UP < now - 0.2 < GIVE_UP + 0.5 and sent > DOWNLOAD_RESENDS
    assert "item 1" in down.outcome.detail and f"{sent} resends" in down.outcome.detail
    # resends spaced 1.5 mission s (10x, the hub's 150 ms floor): GIVE_UP
    # holds only 5; it waits for DOWNLOAD_RESENDS of them
    down, now, sent = _stalled_download(1.5)
    assert down.outcome.result is TransferResult.TIMEOUT
    assert sent == DOWNLOAD_RESENDS and now - 0.2 > DOWNLOAD_RESENDS * 1.5 > GIVE_UP


def test_download_counts_resends_from_its_last_step_forward():
    items = _items(3)
    down = MissionDownload(VEHICLE, 1)
    down.start(0.0)
    down.handle(_from_vehicle(MAV.MAVLink_mission_count_message(255, 190, 3, 0)), 0.1)
    now = 0.1
    for _ in range(DOWNLOAD_RESENDS - 1):        # item 0 lost many times ...
        now += 1.5
        assert down.tick(now)
    down.handle(_item_msg(items[0], 0), now)     # ... then it came
    for _ in range(DOWNLOAD_RESENDS - 1):        # as many again for item 1: not given up
        now += 1.5
        assert down.tick(now) and not down.done
    down.handle(_item_msg(items[1], 1), now)
    down.handle(_item_msg(items[2], 2), now)
    assert down.outcome.ok and list(down.outcome.items) == items


def test_download_of_empty_mission():
    down = MissionDownload(VEHICLE, 1)
    down.start(0.0)
    (ack,) = down.handle(_from_vehicle(MAV.MAVLink_mission_count_message(255, 190, 0, 0)), 0.1)
    assert ack.get_type() == "MISSION_ACK"
    assert down.outcome.ok and down.outcome.items == ()
