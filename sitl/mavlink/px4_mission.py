"""Mission microservice, vehicle side, with PX4 semantics (pure state machine).

As src/modules/mavlink/mavlink_mission.{h,cpp} (MavlinkMissionManager):
- seq 0 is the first real mission item: no home item; a download returns exactly the
  uploaded items, the current one flagged `current = 1`.
- Items are asked for with MISSION_REQUEST_INT; an unanswered request is repeated after
  MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT = 250 ms, and after
  MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT = 5 s of silence the transfer is dropped with
  STATUSTEXT "Operation timeout" (critical) and no MISSION_ACK; a MISSION_ACK
  MAV_MISSION_OPERATION_CANCELLED from the uploading GCS drops it at once.
- A download asked with the deprecated MISSION_REQUEST is answered with MISSION_ITEM
  (float degrees), as PX4 follows the requester's int/float mode.
- After an upload the mission restarts from the item flagged current, else seq 0.
- An item that cannot be flown (unknown command, position off Earth, NaN altitude) ends
  the upload with its MAV_MISSION_RESULT; PX4 itself takes some of those and refuses the
  mission later in its feasibility check; the SITL refuses them at once, as ArduPilot.

Internally the mission is kept in the core's shape, [home] + items with seq + 1, so the
autopilot's mission executor is shared with the ArduPilot personality.

Fence and rally transfers (mission_type 1/2) go to an embedded ArduPilot-style server
(PX4 also numbers those from 0); its attributes (`fence`, `rally`, ...) show through.

Divergences: timers run on sim time like the rest of the SITL (at --speedup 25 the 5 s
timeout is 0.2 s of wall time); PX4's own resends of MISSION_COUNT / items during a
download are not modelled (the GCS drives a download by its requests).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..faults import FAULTS
from ..mission_item import MissionItem
from .mission_server import MISSION, MissionServer, check_item, decode_item

ACCEPTED, ERROR, INVALID_SEQUENCE, CANCELLED = 0, 1, 13, 15
RETRY_S = 0.25
TIMEOUT_S = 5.0
INT32_MAX = 0x7FFFFFFF


@dataclass
class _Upload:
    peer: tuple[int, int]
    count: int
    items: list
    expected: int = 0
    last_rx: float = 0.0
    last_req: float = 0.0


class Px4MissionServer:
    def __init__(self, sysid: int, home: Callable[[], MissionItem],
                 current: Callable[[], int] = lambda: 0) -> None:
        self.sysid = sysid
        self._home = home
        self._current = current          # wire seq of the active item
        self._stored: list[MissionItem] = []
        self._own_version = 0
        self.upload: _Upload | None = None
        self.pending_current: int | None = None   # set by a completed upload, taken by the vehicle
        self._last_done: tuple[tuple[int, int], int] | None = None
        self._other = MissionServer(sysid, home)    # fence / rally

    def __getattr__(self, name):               # fence, rally, other_version, ...
        if name.startswith("__") or name == "_other":
            raise AttributeError(name)
        return getattr(self._other, name)

    # -- view for the vehicle / autopilot ------------------------------------
    @property
    def version(self) -> int:
        return self._own_version + self._other.version

    @property
    def items(self) -> list[MissionItem]:
        """Core shape: home at index 0, wire seq s at index s + 1."""
        return [self._home()] + list(self._stored)

    @property
    def count(self) -> int:
        return len(self._stored)

    def set_items(self, items: list[MissionItem]) -> None:
        self._stored = list(items[1:])
        self._own_version += 1

    # -- protocol --------------------------------------------------------------
    def _for_us(self, m) -> bool:
        return m.target_system in (self.sysid, 0) and m.target_component in (1, 0)

    def _ack(self, peer, result: int):
        return mav.MAVLink_mission_ack_message(peer[0], peer[1], result, 0)

    def _req(self, up: _Upload):
        return mav.MAVLink_mission_request_int_message(up.peer[0], up.peer[1], up.expected, 0)

    def _commit(self, items: list[MissionItem]) -> None:
        self._stored = items
        self._own_version += 1

    def handle(self, m, now: float) -> list:
        t = m.get_type()
        if t not in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                     "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_CLEAR_ALL", "MISSION_WRITE_PARTIAL_LIST",
                     "MISSION_ACK"):
            return []
        if getattr(m, "mission_type", 0) != 0:
            return self._other.handle(m, now)
        if not self._for_us(m):
            return []
        peer = (m.get_srcSystem(), m.get_srcComponent())
        if t == "MISSION_ACK":
            # handle_mission_ack: the uploading GCS's CANCELLED ends the
            # transfer at once (idle, the stored mission untouched)
            if self.upload is not None and self.upload.peer == peer and m.type == CANCELLED:
                self.upload = None
            return []
        if t == "MISSION_COUNT":
            if self.upload is not None and self.upload.peer != peer:
                return [self._ack(peer, ERROR)]          # busy with another GCS
            self._last_done = None
            if m.count == 0:
                self.upload = None
                self._commit([])
                self.pending_current = 0
                return [self._ack(peer, ACCEPTED)]
            self.upload = _Upload(peer, m.count, [None] * m.count, 0, now, now)
            return [self._req(self.upload)]
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(m, peer, now)
        if t == "MISSION_REQUEST_LIST":
            return [mav.MAVLink_mission_count_message(peer[0], peer[1], len(self._stored), 0)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if not 0 <= m.seq < len(self._stored):
                return [self._ack(peer, INVALID_SEQUENCE)]
            it = self._stored[m.seq]
            cur = 1 if m.seq == self._current() else 0
            seq = m.seq + 1 if FAULTS.wrong_seq and m.seq >= 1 else m.seq     # test-only fault
            if t == "MISSION_REQUEST":
                return [mav.MAVLink_mission_item_message(
                    peer[0], peer[1], seq, it.frame, it.command, cur, it.autocontinue, it.param1, it.param2,
                    it.param3, it.param4, it.x * 1e-7, it.y * 1e-7, it.z, 0)]
            return [mav.MAVLink_mission_item_int_message(
                peer[0], peer[1], seq, it.frame, it.command, cur, it.autocontinue, it.param1, it.param2,
                it.param3, it.param4, it.x, it.y, it.z, 0)]
        if t == "MISSION_CLEAR_ALL":
            if self.upload is not None and self.upload.peer != peer:
                return [self._ack(peer, ERROR)]
            self.upload = None
            self._commit([])
            self.pending_current = 0
            return [self._ack(peer, ACCEPTED)]
        return [self._ack(peer, ERROR)]                  # partial writes: not in PX4's mission manager

    def _on_item(self, m, peer, now) -> list:
        up = self.upload
        if up is None or up.peer != peer:
            if self._last_done is not None and self._last_done[0] == peer and m.seq == self._last_done[1] - 1:
                return [self._ack(peer, ACCEPTED)]       # our ACK was lost: the GCS resent the last item
            if up is None:
                return [self._ack(peer, ERROR)]          # "IGN MISSION_ITEM: No transfer"
            return []                                    # partner id mismatch: rejected, no ACK
        up.last_rx = now
        if m.seq != up.expected:
            return []          # "Item sequence not expected, ignore item": the 250 ms timer asks again
        it = decode_item(m, seq_shift=1, mission_type=0)
        res = it if isinstance(it, int) else check_item(MISSION, it)
        if res != ACCEPTED:
            self.upload = None              # MavlinkMissionManager: NACK and end the transfer
            return [self._ack(peer, res)]
        up.items[m.seq] = it
        up.expected += 1
        if FAULTS.skip_item_request and up.expected == 1 and up.count >= 3:
            up.items[1], up.expected = replace(up.items[0], seq=2), 2   # test-only fault
        if up.expected < up.count:
            up.last_req = now
            return [self._req(up)]
        items = list(up.items)
        self.upload = None
        self._last_done = (peer, up.count)
        cur = next((i for i, it in enumerate(items) if it.current), 0)
        self._commit([replace(it, current=0) for it in items])
        self.pending_current = cur
        return [self._ack(peer, ACCEPTED)]

    def tick(self, now: float) -> list:
        out = self._other.tick(now)
        up = self.upload
        if up is None:
            return out
        if now - up.last_rx > TIMEOUT_S:
            self.upload = None
            return out + [mav.MAVLink_statustext_message(2, b"Operation timeout", 0, 0)]
        if now - up.last_req > RETRY_S:
            up.last_req = now
            out.append(self._req(up))
        return out
