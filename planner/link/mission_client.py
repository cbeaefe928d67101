"""Client side of the MAVLink mission microservice (upload and download).

Pure state machines: they take messages and the mission time and return the
messages to send; the hub feeds them and sends what they return. Retries and
timeouts are in mission seconds, so they scale with the clock's speedup.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

from .wire import MAV, MissionItem, enum_name

ITEM_TIMEOUT = 0.25   # per item, as the spec and QGroundControl
ACK_TIMEOUT = 1.5     # waiting for the first request or the final ACK
MAX_RETRIES = 5


class TransferResult(enum.Enum):
    SUCCESS = "success"
    REJECTED = "rejected"    # the vehicle answered with an error ACK
    TIMEOUT = "timeout"      # no answer after every retry


@dataclass(frozen=True)
class TransferOutcome:
    result: TransferResult
    detail: str = ""
    item: int | None = None   # the item the transfer failed at, when known
    items: tuple[MissionItem, ...] = ()

    @property
    def ok(self) -> bool:
        return self.result is TransferResult.SUCCESS


@dataclass
class _Transaction:
    target_system: int
    target_component: int
    mission_type: int = MAV.MAV_MISSION_TYPE_MISSION
    outcome: TransferOutcome | None = None
    retries: int = 0
    deadline: float = 0.0
    sent_count: int = field(default=0, init=False)   # datagrams sent, for metrics

    @property
    def done(self) -> bool:
        return self.outcome is not None

    def _ours(self, msg) -> bool:
        return (msg.get_srcSystem() == self.target_system
                and getattr(msg, "mission_type", 0) == self.mission_type)

    def _finish(self, outcome: TransferOutcome) -> None:
        self.outcome = outcome

    def _ack(self, result: int):
        return MAV.MAVLink_mission_ack_message(
            self.target_system, self.target_component, result, self.mission_type)


class MissionUpload(_Transaction):
    """MISSION_COUNT -> (MISSION_REQUEST[_INT] -> MISSION_ITEM_INT)* -> MISSION_ACK."""

    def __init__(self, target_system: int, target_component: int,
                 items: list[MissionItem] | tuple[MissionItem, ...],
                 mission_type: int = MAV.MAV_MISSION_TYPE_MISSION) -> None:
        super().__init__(target_system, target_component, mission_type)
        self.items = tuple(items)
        self.requested: set[int] = set()
        self._last_sent: int | None = None

    def _count(self):
        return MAV.MAVLink_mission_count_message(
            self.target_system, self.target_component, len(self.items), self.mission_type)

    def start(self, now: float) -> list:
        self.deadline = now + ACK_TIMEOUT
        return [self._count()]

    def handle(self, msg, now: float) -> list:
        if self.done or not self._ours(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if not 0 <= seq < len(self.items):
                self._finish(TransferOutcome(
                    TransferResult.REJECTED, f"vehicle requested item {seq} of {len(self.items)}", seq))
                return [self._ack(MAV.MAV_MISSION_INVALID_SEQUENCE)]
            self.requested.add(seq)
            self._last_sent = seq
            self.retries = 0
            last = seq == len(self.items) - 1
            self.deadline = now + (ACK_TIMEOUT if last else ITEM_TIMEOUT * 4)
            return [self.items[seq].to_message(self.target_system, self.target_component, seq,
                                               self.mission_type)]
        if kind == "MISSION_ACK":
            if msg.type == MAV.MAV_MISSION_ACCEPTED:
                if len(self.requested) == len(self.items):
                    self._finish(TransferOutcome(TransferResult.SUCCESS, "accepted", None, self.items))
                # An early ACCEPTED (before every item) is a stale ACK of an
                # older transfer: ignore it, the vehicle will keep requesting.
                return []
            failed_at = self._last_sent
            self._finish(TransferOutcome(
                TransferResult.REJECTED,
                f"vehicle answered {enum_name('MAV_MISSION_RESULT', msg.type)}"
                + (f" after item {failed_at}" if failed_at is not None else ""),
                failed_at))
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        if self.retries > MAX_RETRIES:
            where = (f"waiting for the request after item {self._last_sent}"
                     if self._last_sent is not None else "waiting for the first item request")
            self._finish(TransferOutcome(
                TransferResult.TIMEOUT, f"no answer {where} after {MAX_RETRIES} retries",
                self._last_sent))
            return [self._ack(MAV.MAV_MISSION_OPERATION_CANCELLED)]
        if self._last_sent is None:
            self.deadline = now + ACK_TIMEOUT
            return [self._count()]
        # The vehicle's next request (or our item) was lost: send the item again.
        self.deadline = now + ITEM_TIMEOUT * 4
        return [self.items[self._last_sent].to_message(
            self.target_system, self.target_component, self._last_sent, self.mission_type)]


class MissionDownload(_Transaction):
    """MISSION_REQUEST_LIST -> MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)* -> ACK."""

    def __init__(self, target_system: int, target_component: int,
                 mission_type: int = MAV.MAV_MISSION_TYPE_MISSION) -> None:
        super().__init__(target_system, target_component, mission_type)
        self.count: int | None = None
        self.received: list[MissionItem] = []

    def _request_list(self):
        return MAV.MAVLink_mission_request_list_message(
            self.target_system, self.target_component, self.mission_type)

    def _request(self, seq: int):
        return MAV.MAVLink_mission_request_int_message(
            self.target_system, self.target_component, seq, self.mission_type)

    def start(self, now: float) -> list:
        self.deadline = now + ACK_TIMEOUT
        return [self._request_list()]

    def handle(self, msg, now: float) -> list:
        if self.done or not self._ours(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT" and self.count is None:
            self.count = msg.count
            self.retries = 0
            if self.count == 0:
                self._finish(TransferOutcome(TransferResult.SUCCESS, "empty", None, ()))
                return [self._ack(MAV.MAV_MISSION_ACCEPTED)]
            self.deadline = now + ITEM_TIMEOUT * 4
            return [self._request(0)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.count is not None:
            if msg.seq != len(self.received):
                return []   # duplicate or out of order: our request stands
            item = MissionItem.from_message(msg)
            if kind == "MISSION_ITEM":   # float degrees: normalise to the INT form
                item = MissionItem(item.command, item.frame, item.param1, item.param2,
                                   item.param3, item.param4, round(msg.x * 1e7),
                                   round(msg.y * 1e7), msg.z, item.autocontinue)
            self.received.append(item)
            self.retries = 0
            if len(self.received) == self.count:
                self._finish(TransferOutcome(TransferResult.SUCCESS, "downloaded", None,
                                             tuple(self.received)))
                return [self._ack(MAV.MAV_MISSION_ACCEPTED)]
            self.deadline = now + ITEM_TIMEOUT * 4
            return [self._request(len(self.received))]
        if kind == "MISSION_ACK" and msg.type != MAV.MAV_MISSION_ACCEPTED:
            self._finish(TransferOutcome(
                TransferResult.REJECTED,
                f"vehicle answered {enum_name('MAV_MISSION_RESULT', msg.type)}",
                len(self.received)))
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        if self.retries > MAX_RETRIES:
            self._finish(TransferOutcome(
                TransferResult.TIMEOUT,
                f"no answer for item {len(self.received)} after {MAX_RETRIES} retries"
                if self.count is not None else "no MISSION_COUNT after retries",
                len(self.received) if self.count is not None else None))
            return []
        if self.count is None:
            self.deadline = now + ACK_TIMEOUT
            return [self._request_list()]
        self.deadline = now + ITEM_TIMEOUT * 4
        return [self._request(len(self.received))]
