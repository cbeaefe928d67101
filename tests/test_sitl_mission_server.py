"""MissionServer state machine: upload/download with loss, duplicates, reordering,
a competing GCS and silence; no sockets."""
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.mavlink.mission_server import (ACCEPTED, CANCELLED, DENIED, ERROR, INVALID_SEQUENCE, UNSUPPORTED,
                                         MissionServer)
from sitl.mission_item import MissionItem
from sitl.testing import FakeGCS, mission_items

HOME = MissionItem(0, 0, 16, x=435645000, y=14790000, z=150.0)


def _items(n, alt=50.0):
    return mission_items(1, (43.5645, 1.479, 150), [(16, 43.57 + i * 1e-3, 1.48, alt, (0, 0, 0, 0)) for i in range(n)])


def _server():
    return MissionServer(1, lambda: HOME)


def _types(out):
    return [m.get_type() for m in out]


def _upload(srv, g, items, t=0.0):
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, len(items), 0)), t)
    for it in items:
        out = srv.handle(g.wire(it), t)
    return out


def test_upload_then_download_roundtrip():
    srv, g = _server(), FakeGCS()
    items = _items(3)
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 4, 0)), 0.0)
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 0
    assert (out[0].target_system, out[0].target_component) == (255, 190)
    for i, it in enumerate(items):
        out = srv.handle(g.wire(it), 0.1)
        if i < 3:
            assert out[0].get_type() == "MISSION_REQUEST_INT" and out[0].seq == i + 1
    assert _types(out) == ["MISSION_ACK"] and out[0].type == ACCEPTED
    assert srv.count == 4 and srv.version == 1
    out = srv.handle(g.wire(mav.MAVLink_mission_request_list_message(1, 1, 0)), 1.0)
    assert out[0].get_type() == "MISSION_COUNT" and out[0].count == 4
    got = srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, 0, 0)), 1.0)[0]
    assert got.get_type() == "MISSION_ITEM_INT" and got.x == HOME.x and got.z == 150.0   # seq 0 = home
    # the deprecated request gets the deprecated MISSION_ITEM in float degrees, as ArduPilot's
    # MissionItemProtocol::handle_mission_request answers it
    got = srv.handle(g.wire(mav.MAVLink_mission_request_message(1, 1, 2, 0)), 1.0)[0]
    assert got.get_type() == "MISSION_ITEM" and got.seq == 2 and abs(got.x - items[2].x * 1e-7) < 1e-5


def test_lost_item_is_rerequested_after_1s():
    srv, g = _server(), FakeGCS()
    items = _items(2)
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 3, 0)), 0.0)
    srv.handle(g.wire(items[0]), 0.1)           # seq 1 requested next; its answer is "lost"
    assert srv.tick(0.5) == []
    out = srv.tick(1.2)
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 1
    for it in items[1:]:
        out = srv.handle(g.wire(it), 1.3)
    assert out[0].type == ACCEPTED


def test_duplicate_and_out_of_sequence_items_answer_invalid_sequence_and_go_on():
    """As ArduPilot's MissionItemProtocol::handle_mission_item: a wrong seq gets
    MISSION_ACK INVALID_SEQUENCE, the transfer stays open and the 1 s timer asks
    again; after the end, an item (the GCS lost our ACK) gets ERROR."""
    srv, g = _server(), FakeGCS()
    items = _items(3)
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 4, 0)), 0.0)
    srv.handle(g.wire(items[0]), 0.0)
    srv.handle(g.wire(items[1]), 0.0)
    out = srv.handle(g.wire(items[1]), 0.0)     # duplicate
    assert _types(out) == ["MISSION_ACK"] and out[0].type == INVALID_SEQUENCE
    out = srv.handle(g.wire(items[3]), 0.0)     # out of sequence: not taken
    assert out[0].type == INVALID_SEQUENCE and srv.upload is not None
    out = srv.tick(1.1)                         # the re-request names the expected item
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 2
    srv.handle(g.wire(items[2]), 1.2)
    out = srv.handle(g.wire(items[3]), 1.2)
    assert out[0].type == ACCEPTED and srv.count == 4
    assert [it.x for it in srv.items[1:]] == [it.x for it in items[1:]]
    out = srv.handle(g.wire(items[3]), 1.3)     # the GCS lost our ACK: not receiving any more
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == ERROR
    assert srv.count == 4


def test_download_and_clear_refused_while_receiving():
    srv, g = _server(), FakeGCS()
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 3, 0)), 0.0)
    out = srv.handle(g.wire(mav.MAVLink_mission_request_list_message(1, 1, 0)), 0.1)
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == DENIED
    out = srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, 0, 0)), 0.1)
    assert out[0].type == DENIED
    out = srv.handle(g.wire(mav.MAVLink_mission_clear_all_message(1, 1, 0)), 0.1)
    assert out[0].type == ERROR and srv.upload is not None


def test_second_gcs_denied_mid_transfer():
    srv, g1, g2 = _server(), FakeGCS(255, 190), FakeGCS(246, 1)
    srv.handle(g1.wire(mav.MAVLink_mission_count_message(1, 1, 3, 0)), 0.0)
    out = srv.handle(g2.wire(mav.MAVLink_mission_count_message(1, 1, 5, 0)), 0.1)
    assert out[0].get_type() == "MISSION_ACK" and out[0].type == DENIED
    assert (out[0].target_system, out[0].target_component) == (246, 1)
    items = _items(2)
    for it in items:
        out = srv.handle(g1.wire(it), 0.2)
    assert out[0].type == ACCEPTED


def test_silence_cancels_and_keeps_old_mission():
    srv, g = _server(), FakeGCS()
    _upload(srv, g, _items(3))
    old = srv.items
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 6, 0)), 10.0)
    srv.handle(g.wire(_items(5, alt=99)[0]), 10.1)
    out = []
    t = 10.1
    while not any(m.get_type() == "MISSION_ACK" for m in out) and t < 30:
        t += 0.25
        out = srv.tick(t)
    assert out[0].type == CANCELLED and 18.0 <= t <= 18.5
    assert srv.items == old and srv.count == 4


def test_repeated_count_restarts_and_clear_and_types():
    srv, g = _server(), FakeGCS()
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 4, 0)), 0.0)
    srv.handle(g.wire(_items(3)[0]), 0.0)
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 2, 0)), 0.1)
    assert out[0].seq == 0
    out = _upload(srv, g, _items(1))
    assert out[0].type == ACCEPTED and srv.count == 2
    out = srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 3, 3)), 0.0)   # no such type
    assert out[0].type == UNSUPPORTED and out[0].mission_type == 3
    out = srv.handle(g.wire(mav.MAVLink_mission_clear_all_message(1, 1, 0)), 0.0)
    assert out[0].type == ACCEPTED and srv.count == 1


def test_other_targets_ignored_and_mission_item_float_accepted():
    srv, g = _server(), FakeGCS()
    assert srv.handle(g.wire(mav.MAVLink_mission_count_message(7, 1, 3, 0)), 0.0) == []
    assert srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 50, 3, 0)), 0.0) == []
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    srv.handle(g.wire(mav.MAVLink_mission_item_message(1, 1, 0, 0, 16, 0, 1, 0, 0, 0, 0, 43.5, 1.4, 150, 0)), 0)
    out = srv.handle(g.wire(mav.MAVLink_mission_item_message(1, 1, 1, 3, 16, 0, 1, 0, 0, 0, 0, 43.51, 1.41, 40, 0)), 0)
    assert out[0].type == ACCEPTED
    assert abs(srv.items[1].x - 435100000) < 50 and srv.items[1].z == 40   # float32 on the wire


def test_a_download_request_reads_one_item_not_a_copy_of_the_mission():
    """Each MISSION_REQUEST_INT answered from the stored list in place: a
    copy per request (with the home rebuilt) made a 1000-item download
    quadratic in the SITL. Seq 0 is still the current home."""
    homes = []
    srv, g = MissionServer(1, lambda: homes.append(1) or HOME), FakeGCS()
    items = _items(200)           # home + 200
    assert _upload(srv, g, items)[0].type == ACCEPTED
    srv.handle(g.wire(mav.MAVLink_mission_request_list_message(1, 1, 0)), 1.0)
    homes.clear()
    got = [srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, s, 0)), 1.0)[0] for s in range(201)]
    assert [m.seq for m in got] == list(range(201)) and got[0].x == HOME.x
    assert [m.x for m in got[1:]] == [it.x for it in items[1:]]
    assert len(homes) == 1     # seq 0's
    assert _types(srv.handle(g.wire(mav.MAVLink_mission_request_int_message(1, 1, 201, 0)), 1.0)) == ["MISSION_ACK"]


def test_in_place_store_cuts_at_count_and_writes_each_item_as_real_ardupilot():
    """--mission-store in-place, as ArduPilot's MissionItemProtocol: MISSION_COUNT cuts the
    stored mission to the new count, every item received replaces (or appends) at once,
    and neither a GCS's CANCELLED, a bad item nor the 8 s timeout undoes it: a mixed mission."""
    srv, g = MissionServer(1, lambda: HOME, in_place=True), FakeGCS()
    old = _items(6)
    assert _upload(srv, g, old)[0].type == ACCEPTED
    new = _items(3, alt=99)
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 4, 0)), 10.0)
    assert srv.count == 4 and [it.z for it in srv.items[1:]] == [50.0] * 3     # cut, not yet replaced
    srv.handle(g.wire(new[0]), 10.1)                                             # seq 0, home: never stored
    srv.handle(g.wire(new[1]), 10.1)
    assert [it.z for it in srv.items[1:]] == [99.0, 50.0, 50.0]                  # item 1 replaced now
    srv.handle(g.wire(mav.MAVLink_mission_ack_message(1, 1, CANCELLED, 0)), 10.2)   # ignored
    t, out = 10.1, []
    while not any(m.get_type() == "MISSION_ACK" for m in out) and t < 30:
        t += 0.25
        out = srv.tick(t)
    assert out[0].type == CANCELLED
    assert [it.z for it in srv.items[1:]] == [99.0, 50.0, 50.0] and srv.count == 4   # still mixed
    # a longer upload appends; a bad item aborts and keeps what was written before it
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 7, 0)), 40.0)
    for it in _items(4, alt=77)[:5]:
        srv.handle(g.wire(it), 40.1)
    bad = _items(5, alt=float("nan"))[5]
    assert srv.handle(g.wire(bad), 40.2)[0].get_type() == "MISSION_ACK"
    assert srv.upload is None and [it.z for it in srv.items[1:]] == [77.0] * 4


def test_staged_store_is_the_default():
    """Without the option nothing changes: the count does not cut the stored mission."""
    srv, g = _server(), FakeGCS()
    _upload(srv, g, _items(6))
    srv.handle(g.wire(mav.MAVLink_mission_count_message(1, 1, 3, 0)), 1.0)
    for it in _items(1, alt=99):
        srv.handle(g.wire(it), 1.1)
    assert srv.count == 7 and all(it.z == 50.0 for it in srv.items[1:])
