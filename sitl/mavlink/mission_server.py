"""Mission microservice, vehicle side, as a pure state machine with ArduPilot semantics.

`handle(msg, now)` and `tick(now)` return the messages to send; nothing here does
I/O or reads a clock. seq 0 is home. By default uploads are staged and only
swapped in on success, so a failed or cancelled transfer leaves the previous
mission intact. Real ArduPilot writes an upload in place instead
(MissionItemProtocol::handle_mission_count truncates the stored mission to the
new count, each item received replaces or appends, and neither a bad item, a
GCS's CANCELLED nor its 8 s timeout undoes that), as PX4 does not: `in_place=True`
(`python -m sitl --mission-store in-place`) does the same, for the MISSION type
(ArduPilot's fence and rally loaders keep their own staging), so that a planner
can be tested against the mixed mission a failed upload leaves.

As ArduPilot's MissionItemProtocol / GCS_MAVLINK::handle_mission_item: an item
whose seq is not the one requested (a duplicate, or one overtaken on the way)
is answered MISSION_ACK INVALID_SEQUENCE and the transfer goes on (the 1 s
re-request timer asks again); an item while no upload is in progress is
answered MISSION_ACK ERROR, so a GCS that lost the final ACK and sends the last
item again gets ERROR, not a second ACCEPTED (PX4 re-ACKs it; see
px4_mission.py). Downloads and clears are refused while an upload runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..faults import FAULTS
from ..mission_item import MissionItem

ACCEPTED, ERROR, UNSUPPORTED, INVALID_SEQUENCE, DENIED, CANCELLED = 0, 1, 3, 13, 14, 15
UNSUPPORTED_FRAME = 2
INVALID_PARAM1, INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 6, 10, 11, 12
LOCATION_ALT_MAX_M = 83000      # AP_Common/Location.h
# commands whose x/y/z are a position (AP_Mission::stored_in_location, the ones flown here)
LOCATION_CMDS = {16, 17, 18, 19, 21, 22, 189}
DO_JUMP = 177
MISSION, FENCE, RALLY = 0, 1, 2     # MAV_MISSION_TYPE
# fence items (MissionItemProtocol_Fence.cpp): return point, polygon vertices, circles
FENCE_RETURN, FENCE_POLY_IN, FENCE_POLY_EX, FENCE_CIRCLE_IN, FENCE_CIRCLE_EX = 5000, 5001, 5002, 5003, 5004
RALLY_POINT = 5100
_FENCE_FRAMES = {0, 3, 5, 6, 10, 11}   # global, relative, terrain (float and INT)
_RALLY_FRAMES = {3, 6}                 # MissionItemProtocol_Rally: relative-alt frames only
RETRY_S = 1.0     # ArduPilot re-requests an unanswered item after 1 s
TIMEOUT_S = 8.0   # ... and cancels the upload after 8 s of silence


@dataclass
class _Upload:
    peer: tuple[int, int]
    count: int
    items: list[MissionItem | None]
    expected: int = 0
    last_rx: float = 0.0
    last_req: float = 0.0
    mtype: int = MISSION
    end: int | None = None     # MISSION_WRITE_PARTIAL_LIST: last seq asked for (inclusive)


def _e7(deg: float) -> int | None:
    """Float degrees (MISSION_ITEM) -> degE7; None when no int32 can carry it (NaN, inf, huge)."""
    if not math.isfinite(deg) or abs(deg) > 214.7483647:
        return None
    return int(round(deg * 1e7))


def decode_item(m, seq_shift: int = 0, mission_type: int | None = None) -> MissionItem | int:
    """MISSION_ITEM_INT or (deprecated, float degrees) MISSION_ITEM -> MissionItem, or the
    MAV_MISSION_RESULT refusing it when its x/y cannot be stored."""
    if m.get_type() == "MISSION_ITEM":
        x, y = _e7(m.x), _e7(m.y)
        if x is None:
            return INVALID_PARAM5_X
        if y is None:
            return INVALID_PARAM6_Y
    else:
        x, y = int(m.x), int(m.y)
    mtype = getattr(m, "mission_type", 0) if mission_type is None else mission_type
    return MissionItem(m.seq + seq_shift, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                       m.param3, m.param4, x, y, float(m.z), mtype)


def _check_mission_item(it: MissionItem) -> int:
    """As AP_Mission::mavlink_int_to_mission_cmd: an unknown command is UNSUPPORTED; a
    position must be on Earth with a finite altitude under LOCATION_ALT_MAX_M. The SITL
    also refuses infinite params 1-4 and a DO_JUMP without numbers (ArduPilot would cast
    them to integers, which C leaves undefined)."""
    if it.command not in mav.enums["MAV_CMD"]:
        return UNSUPPORTED
    for i, p in enumerate((it.param1, it.param2, it.param3, it.param4)):
        if math.isinf(p) or (it.command == DO_JUMP and i < 2 and math.isnan(p)):
            return INVALID_PARAM1 + i
    if it.command in LOCATION_CMDS:
        if not -900000000 <= it.x <= 900000000:
            return INVALID_PARAM5_X
        if not -1800000000 <= it.y <= 1800000000:
            return INVALID_PARAM6_Y
        if math.isnan(it.z) or abs(it.z) >= LOCATION_ALT_MAX_M:
            return INVALID_PARAM7
    return ACCEPTED


def check_item(mtype: int, it: MissionItem) -> int:
    """MAV_MISSION_RESULT for one uploaded item (as ArduPilot converts them)."""
    if mtype == MISSION:
        return _check_mission_item(it)
    if mtype == FENCE:
        if it.frame not in _FENCE_FRAMES:
            return UNSUPPORTED_FRAME
        if it.command not in (FENCE_RETURN, FENCE_POLY_IN, FENCE_POLY_EX, FENCE_CIRCLE_IN, FENCE_CIRCLE_EX):
            return UNSUPPORTED
        return ACCEPTED
    if mtype == RALLY:
        if it.command != RALLY_POINT:
            return UNSUPPORTED
        if it.frame not in _RALLY_FRAMES:
            return UNSUPPORTED_FRAME
        if not -900000000 <= it.x <= 900000000:
            return INVALID_PARAM5_X
        if not -1800000000 <= it.y <= 1800000000:
            return INVALID_PARAM6_Y
        if not -32768 <= it.z <= 32767:       # False for NaN too
            return INVALID_PARAM7
        return ACCEPTED
    return ACCEPTED


def check_fence(items: list[MissionItem]) -> bool:
    """Polygons must be runs of >= 3 vertices, each carrying the run length in param1
    (AC_PolyFence_loader::validate_fence); circles need a positive radius."""
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (FENCE_POLY_IN, FENCE_POLY_EX):
            n = int(it.param1)
            if n < 3 or i + n > len(items):
                return False
            if any(items[j].command != it.command or int(items[j].param1) != n for j in range(i, i + n)):
                return False
            i += n
            continue
        if it.command in (FENCE_CIRCLE_IN, FENCE_CIRCLE_EX) and it.param1 <= 0:
            return False
        i += 1
    return True


class MissionServer:
    """Holds the committed mission (index 0 = home) and runs transfers."""

    def __init__(self, sysid: int, home: Callable[[], MissionItem], in_place: bool = False) -> None:
        self.sysid = sysid
        self.in_place = in_place  # real ArduPilot's store: uploads written as they arrive
        self._home = home
        self._items: list[MissionItem] = [home()]
        self.upload: _Upload | None = None
        self.version = 0          # bumped on every commit/clear
        self._other: dict[int, list[MissionItem]] = {FENCE: [], RALLY: []}   # stored apart, seq 0 = first
        self.other_version = {FENCE: 0, RALLY: 0}

    @property
    def fence(self) -> list[MissionItem]:
        return list(self._other[FENCE])

    @property
    def rally(self) -> list[MissionItem]:
        return list(self._other[RALLY])

    # -- public view -------------------------------------------------------
    @property
    def items(self) -> list[MissionItem]:
        """Committed mission with seq 0 replaced by the current home."""
        return [self._home()] + self._items[1:]

    @property
    def count(self) -> int:
        return len(self._items)

    def set_items(self, items: list[MissionItem]) -> None:
        self._items = [self._home()] + list(items[1:])
        self.version += 1

    # -- protocol ----------------------------------------------------------
    def _for_us(self, m) -> bool:
        return m.target_system in (self.sysid, 0) and m.target_component in (1, 0)

    def _ack(self, peer, result: int, mtype: int = 0):
        return mav.MAVLink_mission_ack_message(peer[0], peer[1], result, mtype)

    def _req(self, up: _Upload):
        return mav.MAVLink_mission_request_int_message(up.peer[0], up.peer[1], up.expected, up.mtype)

    def stored(self, mtype: int) -> list[MissionItem]:
        return self.items if mtype == MISSION else self._other[mtype]

    def _stored_item(self, mtype: int, seq: int) -> MissionItem | None:
        """stored(mtype)[seq], or None out of range, without building the
        list: a download asks once per item, and copying a 1000-item mission
        each time made it quadratic."""
        items = self._items if mtype == MISSION else self._other[mtype]
        if not 0 <= seq < len(items):
            return None
        return self._home() if mtype == MISSION and seq == 0 else items[seq]

    def _commit(self, mtype: int, items: list[MissionItem]) -> None:
        if mtype == MISSION:
            self._items = [self._home()] + list(items[1:])
            self.version += 1
        else:
            self._other[mtype] = [MissionItem(i, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
                                              it.param4, it.x, it.y, it.z, mtype) for i, it in enumerate(items)]
            self.other_version[mtype] += 1

    def _busy(self, mtype: int, peer) -> bool:
        """Another GCS is uploading this type (MISSION_COUNT / partial write: DENIED)."""
        up = self.upload
        return up is not None and up.mtype == mtype and up.peer != peer

    def _receiving(self, mtype: int) -> bool:
        """An upload of this type is in progress, from anyone (downloads: DENIED)."""
        return self.upload is not None and self.upload.mtype == mtype

    def handle(self, m, now: float) -> list:
        t = m.get_type()
        if t not in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                     "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_CLEAR_ALL", "MISSION_WRITE_PARTIAL_LIST"):
            return []
        if not self._for_us(m):
            return []
        peer = (m.get_srcSystem(), m.get_srcComponent())
        mtype = getattr(m, "mission_type", 0)
        if FAULTS.missing_capability and mtype == RALLY:
            return [self._ack(peer, UNSUPPORTED, mtype)]     # test-only fault: claimed, not backed
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(m, peer, mtype, now)
        if mtype not in (MISSION, FENCE, RALLY):
            return [self._ack(peer, UNSUPPORTED, mtype)]
        if t == "MISSION_COUNT":
            return self._on_count(m, peer, mtype, now)
        if t == "MISSION_WRITE_PARTIAL_LIST":
            return self._on_partial(m, peer, mtype, now)
        if t == "MISSION_REQUEST_LIST":
            if self._receiving(mtype):
                return [self._ack(peer, DENIED, mtype)]     # ArduPilot: no download during an upload
            return [mav.MAVLink_mission_count_message(peer[0], peer[1], len(self.stored(mtype)), mtype)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if self._receiving(mtype):
                return [self._ack(peer, DENIED, mtype)]
            it = self._stored_item(mtype, m.seq)
            if it is None:
                return [self._ack(peer, INVALID_SEQUENCE, mtype)]
            z = 0.0 if mtype == FENCE else it.z          # ArduPilot stores no fence altitude
            frame = it.frame if mtype == MISSION else (3 if mtype == RALLY else it.frame)
            seq = it.seq + 1 if FAULTS.wrong_seq and mtype == MISSION and it.seq >= 1 else it.seq
            if t == "MISSION_REQUEST":
                # MissionItemProtocol::handle_mission_request: the deprecated request gets
                # the deprecated MISSION_ITEM (float degrees), as the spec says
                return [mav.MAVLink_mission_item_message(
                    peer[0], peer[1], seq, frame, it.command, 0, it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4, it.x * 1e-7, it.y * 1e-7, z, mtype)]
            return [mav.MAVLink_mission_item_int_message(
                peer[0], peer[1], seq, frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, z, mtype)]
        # MISSION_CLEAR_ALL (handle_mission_clear_all: ERROR while receiving)
        if self._receiving(mtype):
            return [self._ack(peer, ERROR, mtype)]
        self._commit(mtype, [self._home()] if mtype == MISSION else [])
        return [self._ack(peer, ACCEPTED, mtype)]

    def _on_partial(self, m, peer, mtype, now) -> list:
        """MISSION_WRITE_PARTIAL_LIST (MissionItemProtocol::handle_mission_write_partial_list):
        start/end within the stored list (end == count appends one), else ERROR; then
        request start..end; items replace (or append at count) when all have arrived."""
        if self._busy(mtype, peer):
            return [self._ack(peer, DENIED, mtype)]
        n = len(self.stored(mtype))
        s, e = m.start_index, m.end_index
        if s < 0 or e < 0 or s > n or e > n or e < s:
            return [self._ack(peer, ERROR, mtype)]
        self.upload = _Upload(peer, e + 1, list(self.stored(mtype)) + [None] * max(e + 1 - n, 0), s, now, now,
                              mtype, e)
        return [self._req(self.upload)]

    def _on_count(self, m, peer, mtype, now) -> list:
        if self.upload is not None and self.upload.peer != peer:
            return [self._ack(peer, DENIED, mtype)]
        if m.count == 0:
            self.upload = None
            self._commit(mtype, [self._home()] if mtype == MISSION else [])
            return [self._ack(peer, ACCEPTED, mtype)]
        # a repeated COUNT from the same GCS restarts the transfer
        self.upload = _Upload(peer, m.count, [None] * m.count, 0, now, now, mtype)
        if self._writes_in_place(mtype):
            # MissionItemProtocol_Waypoints::truncate: the stored mission is cut to the new count now
            self._items = self._items[:max(m.count, 1)]
            self.version += 1
        return [self._req(self.upload)]

    def _writes_in_place(self, mtype: int) -> bool:
        return self.in_place and mtype == MISSION

    def _on_item(self, m, peer, mtype, now) -> list:
        up = self.upload
        if up is None or mtype != up.mtype:
            return [self._ack(peer, ERROR, mtype)]               # not receiving (this type)
        if m.seq != up.expected:
            # a duplicate or an overtaken item: say so; the transfer goes on and
            # the re-request timer (not reset here) asks for the expected one
            return [self._ack(peer, INVALID_SEQUENCE, mtype)]
        if up.peer != peer:
            return [self._ack(peer, DENIED, mtype)]              # not the GCS that started it
        up.last_rx = now
        it = decode_item(m)
        res = it if isinstance(it, int) else check_item(mtype, it)
        if res != ACCEPTED:
            # ArduPilot aborts the transfer on a bad item; the stored list stays as it was
            self.upload = None
            return [self._ack(peer, res, mtype)]
        if up.expected < len(up.items):
            up.items[m.seq] = it
        else:
            up.items.append(it)
        if self._writes_in_place(mtype) and m.seq >= 1:
            # AP_Mission::replace_cmd / add_cmd: stored at once (seq 0, home, is never written)
            if m.seq < len(self._items):
                self._items[m.seq] = it
            else:
                self._items.append(it)
            self.version += 1
        up.expected += 1
        if FAULTS.skip_item_request and mtype == MISSION and up.expected == 1 and up.count >= 3:
            up.items[1], up.expected = replace(it, seq=1), 2                  # test-only fault: item 1 never asked
        if up.expected < up.count:
            up.last_req = now
            return [self._req(up)]
        # complete: validate, then swap in atomically
        self.upload = None
        if mtype == FENCE and not check_fence(up.items):          # type: ignore[arg-type]
            return [self._ack(peer, ERROR, mtype)]
        self._commit(mtype, up.items)                             # type: ignore[arg-type]
        return [self._ack(peer, ACCEPTED, mtype)]

    def tick(self, now: float) -> list:
        up = self.upload
        if up is None:
            return []
        if now - up.last_rx >= TIMEOUT_S:
            self.upload = None
            return [self._ack(up.peer, CANCELLED, up.mtype)]
        if now - up.last_req >= RETRY_S:
            up.last_req = now
            return [self._req(up)]
        return []
