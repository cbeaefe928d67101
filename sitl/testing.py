"""Helpers for driving the pure cores without sockets (tests, notebooks):
give a message the header a GCS would, by packing and re-parsing it."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav


class FakeGCS:
    def __init__(self, sysid: int = 255, compid: int = 190) -> None:
        self.tx = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.rx = mav.MAVLink(None)

    def wire(self, msg):
        """msg as the vehicle would receive it (with src sysid/compid)."""
        buf = msg.pack(self.tx)
        self.tx.seq = (self.tx.seq + 1) % 256
        out = self.rx.parse_buffer(buf)
        assert out and len(out) == 1
        return out[0]


def mission_items(target: int, home: tuple[float, float, float], wps: list[tuple[int, float, float, float, tuple]]):
    """[(cmd, lat, lon, alt, (p1,p2,p3,p4)), ...] -> MISSION_ITEM_INT messages, seq 0 = home."""
    out = [mav.MAVLink_mission_item_int_message(target, 1, 0, 0, 16, 0, 1, 0, 0, 0, 0,
                                                int(home[0] * 1e7), int(home[1] * 1e7), home[2], 0)]
    for i, (cmd, lat, lon, alt, p) in enumerate(wps, start=1):
        out.append(mav.MAVLink_mission_item_int_message(target, 1, i, 6, cmd, 0, 1, *p,
                                                        int(lat * 1e7), int(lon * 1e7), alt, 0))
    return out
