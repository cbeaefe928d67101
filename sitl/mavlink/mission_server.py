"""Mission microservice, vehicle side, as a pure state machine with ArduPilot semantics.

`handle(msg, now)` and `tick(now)` return the messages to send; nothing here does
I/O or reads a clock. seq 0 is home. Uploads are staged and only swapped in on
success, so a failed or cancelled transfer leaves the previous mission intact.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..mission_item import MissionItem

ACCEPTED, ERROR, UNSUPPORTED, INVALID_SEQUENCE, DENIED, CANCELLED = 0, 1, 3, 13, 14, 15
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


def _item_from_msg(m) -> MissionItem:
    """MISSION_ITEM_INT or (deprecated, float degrees) MISSION_ITEM -> MissionItem."""
    if m.get_type() == "MISSION_ITEM":
        x, y = int(round(m.x * 1e7)), int(round(m.y * 1e7))
    else:
        x, y = int(m.x), int(m.y)
    return MissionItem(m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                       m.param3, m.param4, x, y, float(m.z), getattr(m, "mission_type", 0))


class MissionServer:
    """Holds the committed mission (index 0 = home) and runs transfers."""

    def __init__(self, sysid: int, home: Callable[[], MissionItem]) -> None:
        self.sysid = sysid
        self._home = home
        self._items: list[MissionItem] = [home()]
        self.upload: _Upload | None = None
        self.version = 0          # bumped on every commit/clear
        self._last_done: tuple[tuple[int, int], int] | None = None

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
        return mav.MAVLink_mission_request_int_message(up.peer[0], up.peer[1], up.expected, 0)

    def handle(self, m, now: float) -> list:
        t = m.get_type()
        if t not in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                     "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_CLEAR_ALL"):
            return []
        if not self._for_us(m):
            return []
        peer = (m.get_srcSystem(), m.get_srcComponent())
        mtype = getattr(m, "mission_type", 0)
        if t == "MISSION_COUNT":
            return self._on_count(m, peer, mtype, now)
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(m, peer, mtype, now)
        if t == "MISSION_REQUEST_LIST":
            if mtype != 0:
                return [self._ack(peer, UNSUPPORTED, mtype)]
            return [mav.MAVLink_mission_count_message(peer[0], peer[1], self.count, 0)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if mtype != 0:
                return [self._ack(peer, UNSUPPORTED, mtype)]
            items = self.items
            if not 0 <= m.seq < len(items):
                return [self._ack(peer, INVALID_SEQUENCE)]
            it = items[m.seq]
            return [mav.MAVLink_mission_item_int_message(
                peer[0], peer[1], it.seq, it.frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, 0)]
        # MISSION_CLEAR_ALL
        if mtype != 0:
            return [self._ack(peer, UNSUPPORTED, mtype)]
        if self.upload is not None and self.upload.peer != peer:
            return [self._ack(peer, DENIED)]
        self.upload = None
        self._items = [self._home()]
        self.version += 1
        return [self._ack(peer, ACCEPTED)]

    def _on_count(self, m, peer, mtype, now) -> list:
        if mtype != 0:
            return [self._ack(peer, UNSUPPORTED, mtype)]
        if self.upload is not None and self.upload.peer != peer:
            return [self._ack(peer, DENIED)]
        self._last_done = None
        if m.count == 0:
            self.upload = None
            self._items = [self._home()]
            self.version += 1
            return [self._ack(peer, ACCEPTED)]
        # a repeated COUNT from the same GCS restarts the transfer
        self.upload = _Upload(peer, m.count, [None] * m.count, 0, now, now)
        return [self._req(self.upload)]

    def _on_item(self, m, peer, mtype, now) -> list:
        up = self.upload
        if up is None or up.peer != peer:
            if self._last_done is not None and self._last_done[0] == peer and m.seq == self._last_done[1] - 1:
                return [self._ack(peer, ACCEPTED)]        # duplicate of the last item: re-ACK
            return []
        if mtype != 0:
            return []
        up.last_rx = now
        if m.seq != up.expected:
            # duplicate (seq < expected) or out of sequence (seq > expected): ask again
            up.last_req = now
            return [self._req(up)]
        up.items[m.seq] = _item_from_msg(m)
        up.expected += 1
        if up.expected < up.count:
            up.last_req = now
            return [self._req(up)]
        # complete: swap in atomically
        self._items = [self._home()] + [it for it in up.items[1:]]  # type: ignore[misc]
        self.version += 1
        self.upload = None
        self._last_done = (peer, up.count)
        return [self._ack(peer, ACCEPTED)]

    def tick(self, now: float) -> list:
        up = self.upload
        if up is None:
            return []
        if now - up.last_rx >= TIMEOUT_S:
            self.upload = None
            return [self._ack(up.peer, CANCELLED)]
        if now - up.last_req >= RETRY_S:
            up.last_req = now
            return [self._req(up)]
        return []
