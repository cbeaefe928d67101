"""planner.link.tlog.read_tlog cuts each record by its frame's own length:
a MAVLink 1 frame among version 2 ones (a vehicle's, or the socket fuzz's
forged one) made pymavlink's file readers lose the records after it, the
first of them the planner's journal (its mission): `planner run` then
failed at its own report ("the log has no mission record")."""
from __future__ import annotations

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.tlog import TlogWriter, read_tlog

V1_FRAME = bytes.fromhex("fe0200febe2e0100c074")   # MISSION_ITEM_REACHED 1 from sysid 254, as the fuzz sent it


def _v2(msg, sysid: int) -> bytes:
    return msg.pack(mav.MAVLink(None, srcSystem=sysid, srcComponent=1))


def _log(tmp_path, frames: list[bytes]):
    t = iter(range(1000, 2000))
    w = TlogWriter(tmp_path / "x.tlog", lambda: float(next(t)))
    for f in frames:
        w.write(f)
    w.close()
    return tmp_path / "x.tlog"


def test_every_record_is_read_around_a_mavlink1_frame(tmp_path):
    hb = _v2(mav.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3), 1)
    text = _v2(mav.MAVLink_statustext_message(6, b"after the v1 frame"), 1)
    path = _log(tmp_path, [hb, V1_FRAME, text, hb])
    got = [(t, m.get_type(), m.get_srcSystem()) for t, m in read_tlog(path)]
    assert got == [(1000.0, "HEARTBEAT", 1), (1001.0, "MISSION_ITEM_REACHED", 254),
                   (1002.0, "STATUSTEXT", 1), (1003.0, "HEARTBEAT", 1)]
    # the control: pymavlink's streaming reader loses what follows the v1 frame
    stream = mavutil.mavlogfile(str(path), robust_parsing=True)
    kinds = []
    while (m := stream.recv_msg()) is not None:
        kinds.append(m.get_type())
    assert kinds.count("STATUSTEXT") + kinds.count("HEARTBEAT") < 3, kinds


def test_garbage_between_records_is_skipped(tmp_path):
    hb = _v2(mav.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3), 7)
    path = _log(tmp_path, [hb])
    with open(path, "ab") as f:
        f.write(b"\x00\x01garbage\xff" * 3)
    with open(path, "ab") as f:
        f.write((2000 * 10**6).to_bytes(8, "big") + hb)
    got = [(t, m.get_srcSystem()) for t, m in read_tlog(path)]
    assert got[0] == (1000.0, 7) and got[-1] == (2000.0, 7) and len(got) == 2
