"""Client side of the MAVLink mission microservice (upload and download).

Pure state machines: they take messages and the mission time and return the
messages to send; the hub feeds them and sends what they return. Retries and
timeouts are in mission seconds, so they scale with the clock's speedup.
"""
from __future__ import annotations

import enum
import math
import struct
import zlib
from dataclasses import dataclass, field

from .wire import MAV, MissionItem, enum_name, prepare

ITEM_TIMEOUT = 0.25   # per item, as the spec and QGroundControl: then send it again
ACK_TIMEOUT = 1.5     # per answer (the spec's ACK timeout)
MAX_RETRIES = 5
# Give up when the transfer has made no progress (no new item requested or
# received) for the spec's whole retry budget, 5 x 1.5 s, rather than after 5
# resends of one item: at 30 % loss each way a round trip fails half the
# time and 6 tries in a row fail for 1 item in 60, so a long mission would
# rarely get through. 7.5 s stays within ArduPilot's 8 s upload timeout.
GIVE_UP = MAX_RETRIES * ACK_TIMEOUT
# A download also needs this many resends since its last step forward
# before it gives up. At a high speedup the hub's wall-time floor on resends
# (150 ms: 1.5 mission s at 10x) leaves only 5 in GIVE_UP, and at 30 % loss
# each way 6 tries in a row fail for 1 item in 55: a 20-item read-back then
# failed one time in three (the read-back that settles an upload's ambiguous
# end, tests/test_lossy_links.py). 11 tries fail for 1 item in 1600. An
# upload keeps the time bound alone: the vehicle drops an upload after its
# own timeout (ArduPilot 8 s, PX4 5 s), so waiting longer gains nothing.
DOWNLOAD_RESENDS = 2 * MAX_RETRIES
COUNT_RESEND = 2 * ITEM_TIMEOUT   # MISSION_COUNT / REQUEST_LIST until the first answer
_REQUEST_INT = MAV.MAVLINK_MSG_ID_MISSION_REQUEST_INT
_ITEM_INT = MAV.MAVLINK_MSG_ID_MISSION_ITEM_INT


class TransferResult(enum.Enum):
    SUCCESS = "success"
    REJECTED = "rejected"    # the vehicle answered with an error ACK
    TIMEOUT = "timeout"      # no answer after every retry
    CANCELLED = "cancelled"  # the planner gave the transfer up (its caller was cancelled)


@dataclass(frozen=True)
class TransferOutcome:
    result: TransferResult
    detail: str = ""
    item: int | None = None   # the item the transfer failed at, when known
    items: tuple[MissionItem, ...] = ()
    # An upload that ended after its last item was out, without the final
    # ACK and without a read-back: the vehicle holds either this mission or
    # its previous one, whole (never a mix), and nobody knows which.
    unsettled: bool = False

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
    progress_at: float = 0.0   # mission time of the last step forward
    rtt: float | None = None   # smoothed round trip, mission seconds
    _sends: dict = field(default_factory=dict, init=False)   # what -> (first sent, times sent)
    sent_count: int = field(default=0, init=False)   # datagrams sent, for metrics

    @property
    def done(self) -> bool:
        return self.outcome is not None

    def _ours(self, msg) -> bool:
        """From the vehicle's autopilot (not another of its components), this type."""
        return (msg.get_srcSystem() == self.target_system
                and (self.target_component == 0 or msg.get_srcComponent() == self.target_component)
                and getattr(msg, "mission_type", 0) == self.mission_type)

    def _finish(self, outcome: TransferOutcome) -> None:
        self.outcome = outcome

    # -- round-trip time ---------------------------------------------------
    # The spec's 250 ms per item assumes a link faster than that. At a high
    # speedup mission seconds are short while a relay (MAVProxy) or a busy
    # machine adds wall-clock latency that does not shrink: resending every
    # 250 ms of mission time then floods the link with duplicates, each
    # answered (ArduPilot: INVALID_SEQUENCE), and slows it further. So the
    # resend period is at least twice the measured round trip (Karn: only
    # answers to something sent once are measured).
    def _sent(self, key, now: float) -> None:
        self._sends[key] = (now, self._sends.get(key, (now, 0))[1] + 1)

    def _answered(self, key, now: float) -> None:
        first, times = self._sends.get(key, (now, 0))
        if times == 1:
            sample = now - first
            self.rtt = sample if self.rtt is None else 0.8 * self.rtt + 0.2 * sample

    def _period(self, base: float) -> float:
        return base if self.rtt is None else max(base, 2.0 * self.rtt)

    def _ack(self, result: int):
        return MAV.MAVLink_mission_ack_message(
            self.target_system, self.target_component, result, self.mission_type)

    def cancel(self, now: float, why: str) -> list:
        """Give the transfer up, as QGroundControl and MAVSDK do: end it with
        a CANCELLED outcome and return the MISSION_ACK
        MAV_MISSION_OPERATION_CANCELLED that tells the vehicle (PX4 goes
        idle on it; ArduPilot ignores it and drops the upload after its own
        8 s). The hub calls this when whoever awaited the transfer is
        cancelled: a transfer nobody awaits must not go on unseen."""
        if self.done:
            return []
        self._finish(TransferOutcome(TransferResult.CANCELLED, f"cancelled ({why})"))
        return [self._ack(MAV.MAV_MISSION_OPERATION_CANCELLED)]


class MissionUpload(_Transaction):
    """MISSION_COUNT -> (MISSION_REQUEST[_INT] -> MISSION_ITEM_INT)* -> MISSION_ACK.

    What the two autopilot families do on a bad link decides the details:
    - ArduPilot answers a duplicated or overtaken item with MISSION_ACK
      INVALID_SEQUENCE and carries on (MissionItemProtocol::handle_mission_item):
      that ACK is not an end, the vehicle's 1 s re-request follows.
    - When the final ACK is lost we send the last item again. PX4 answers with
      ACCEPTED again; ArduPilot, no longer receiving, answers ERROR, and no
      answer at all is possible too. After the last item, any end but
      ACCEPTED is therefore ambiguous: the upload reads the mission back
      (`verify`) and succeeds only if the vehicle holds exactly what was
      sent, else it fails naming the first item that differs.
    """

    def __init__(self, target_system: int, target_component: int,
                 items: list[MissionItem] | tuple[MissionItem, ...],
                 mission_type: int = MAV.MAV_MISSION_TYPE_MISSION, *,
                 home_at_seq0: bool = True) -> None:
        super().__init__(target_system, target_component, mission_type)
        self.items = tuple(items)
        self.home_at_seq0 = home_at_seq0   # ArduPilot replaces item 0 by its home
        self.requested: set[int] = set()
        self._last_sent: int | None = None
        self._verify: MissionDownload | None = None
        self._why_verify = ""
        self._verify_tries = 0
        self._resent_last = False
        self._refused = False      # an error answered before the first item request (see _on_ack)
        self._ready: dict[int, object] = {}   # seq -> the item message prefetch packed

    def _count(self):
        return MAV.MAVLink_mission_count_message(
            self.target_system, self.target_component, len(self.items), self.mission_type)

    def _item(self, seq: int):
        msg = self._ready.pop(seq, None)
        if msg is None:
            msg = self.items[seq].to_message(self.target_system, self.target_component, seq,
                                             self.mission_type)
        return msg

    def prefetch(self) -> None:
        """Pack the item the vehicle will request next (the hub calls this
        once an answer is out): its request -> item step then only frames."""
        seq = -1 if self._last_sent is None else self._last_sent
        if seq + 1 < len(self.items) and not self._ready:
            self._ready[seq + 1] = prepare(self.items[seq + 1].to_message(
                self.target_system, self.target_component, seq + 1, self.mission_type))

    def quick(self, msgid: int, seq: int, src: int, comp: int, mission_type: int):
        """The answer handle() will give to a MISSION_REQUEST_INT with these
        fields, when prefetch already packed it, else None. The hub sends it
        before decoding the request, then runs handle() as usual (which
        returns this very message): the vehicle starts on the next step while
        the bookkeeping runs here."""
        if (msgid != _REQUEST_INT or self.outcome is not None or src != self.target_system
                or (self.target_component and comp != self.target_component)
                or mission_type != self.mission_type or not 0 <= seq < len(self.items)):
            return None
        return self._ready.get(seq)

    @property
    def _all_sent(self) -> bool:
        return len(self.requested) == len(self.items)

    def start(self, now: float) -> list:
        self.deadline = now + COUNT_RESEND
        self.progress_at = now
        self._sent("count", now)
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
            self._verify = None            # still receiving: the upload goes on
            if seq not in self.requested or seq != self._last_sent:
                self.progress_at = now
                self._answered("count" if seq == 0 else seq - 1, now)
            self.requested.add(seq)
            self._last_sent = seq
            self.deadline = now + self._resend_period(seq)
            self._sent(seq, now)
            return [self._item(seq)]
        if kind == "MISSION_ACK":
            return self._on_ack(msg, now)
        if self._verify is not None:
            return self._verify_step(self._verify.handle(msg, now), now)
        return []

    def _on_ack(self, msg, now: float) -> list:
        if msg.type == MAV.MAV_MISSION_ACCEPTED:
            if self._all_sent:
                again = self._verify is not None or self._resent_last
                detail = "accepted (after resending the last item)" if again else "accepted"
                self._finish(TransferOutcome(TransferResult.SUCCESS, detail, None, self.items))
            # An early ACCEPTED (before every item) is a stale ACK of an
            # older transfer: ignore it, the vehicle will keep requesting.
            return []
        if msg.type == MAV.MAV_MISSION_INVALID_SEQUENCE and not self._all_sent:
            return []      # ArduPilot: a duplicate reached it; it asks again itself
        if msg.type == MAV.MAV_MISSION_DENIED and self._last_sent is not None and not self._all_sent:
            # Once it asks for our items it has taken our upload: ArduPilot
            # denies only another GCS's items, and a download (ours: a late
            # copy of an earlier MISSION_REQUEST_LIST) while it receives.
            return []
        reason = f"vehicle answered {enum_name('MAV_MISSION_RESULT', msg.type)}"
        if self._last_sent is None and not self._refused:
            # Before it has asked for any item, an error may be a stale one:
            # its answer to a late copy of the last upload's final item
            # (ArduPilot, no longer receiving, answers ERROR), which a lossy
            # link delivers after this COUNT. A vehicle that refuses this
            # upload (NO_SPACE, DENIED, PX4's ERROR while busy) refuses the
            # COUNT sent again as well; only then is it a refusal.
            self._refused = True
            self.deadline = now + self._period(COUNT_RESEND)
            self._sent("count", now)
            return [self._count()]
        if self._all_sent:
            if self._verify is None:
                return self._start_verify(reason + " after the last item", now)
            return []
        failed_at = self._last_sent
        self._finish(TransferOutcome(
            TransferResult.REJECTED,
            reason + (f" after item {failed_at}" if failed_at is not None else "")
            + self._in_place_note(refused=True),
            failed_at))
        return []

    # -- read-back after an ambiguous end -----------------------------------
    def _start_verify(self, why: str, now: float) -> list:
        self._why_verify = why
        self._verify_tries += 1
        self._verify = MissionDownload(self.target_system, self.target_component, self.mission_type)
        self._verify.rtt = self.rtt
        return self._verify.start(now)

    def _verify_step(self, out: list, now: float) -> list:
        down = self._verify
        if down is None or not down.done:
            return out
        outcome = down.outcome
        assert outcome is not None
        if not outcome.ok:
            if self._verify_tries < 3:
                return out + self._start_verify(self._why_verify, now)
            self._finish(TransferOutcome(
                TransferResult.TIMEOUT,
                f"{self._why_verify}, and the mission could not be read back ({outcome.detail})",
                len(self.items) - 1, unsettled=True))
            return out
        diff = mission_difference(self.items, outcome.items, 1 if self.home_at_seq0 else 0)
        if diff is None:
            self._finish(TransferOutcome(
                TransferResult.SUCCESS, f"read back and identical ({self._why_verify})", None, self.items))
        else:
            seq, what = diff
            self._finish(TransferOutcome(
                TransferResult.REJECTED,
                f"{self._why_verify}; read back, the vehicle's mission differs at item {seq}: {what}", seq))
        return out

    def cancel(self, now: float, why: str) -> list:
        """As _Transaction.cancel, naming the item the upload stopped at and
        what the vehicle may hold then. Once the last item is out, the
        vehicle may have taken the whole mission before it hears the cancel:
        the outcome says it could not be read back, so whoever checks knows
        that either mission may be there. Before that, a vehicle that stages
        uploads (PX4, the built-in SITL) keeps its previous mission, while
        ArduPilot writes each item in place as it arrives
        (MissionItemProtocol: the count truncates the stored mission, items
        replace or append) and keeps the items it got over its old ones."""
        if self.done:
            return []
        n = len(self.items)
        if self._all_sent and self._verify is None:
            detail = (f"cancelled ({why}) after the last item (item {n - 1} of {n}) was sent, before "
                      "the vehicle's final ACK: it may hold this mission or its previous one, "
                      "and the mission could not be read back")
            item = n - 1
        elif self._verify is not None:
            detail = (f"cancelled ({why}) while reading the mission back ({self._why_verify}): "
                      "the vehicle may hold this mission or its previous one, and the mission "
                      "could not be read back")
            item = n - 1
        else:
            at = ("before the first item request" if self._last_sent is None
                  else f"at item {self._last_sent} of {n}")
            detail = f"cancelled ({why}) {at}: MISSION_ACK CANCELLED sent" + self._in_place_note()
            item = self._last_sent
        self._finish(TransferOutcome(TransferResult.CANCELLED, detail, item,
                                     unsettled=self._all_sent))
        return [self._ack(MAV.MAV_MISSION_OPERATION_CANCELLED)]

    def _in_place_note(self, refused: bool = False) -> str:
        """What a failure part way leaves on an ArduPilot vehicle, which
        writes an upload in place (MissionItemProtocol::handle_mission_count
        truncates the stored mission to the new count, each item accepted
        then replaces or appends; a failure or its 8 s timeout undoes
        nothing): said in the outcome, since such a vehicle does not keep
        its previous mission (the controller then reads it back and restores
        the previous plan: MissionController._after_failed_upload). PX4 (and
        the built-in SITL, unless `--mission-store in-place`) write to a spare
        slot and switch on the final ACK only."""
        if not self.home_at_seq0:
            return ""
        if self._last_sent is None:
            # never asked for an item: refused at the count (DENIED, NO_SPACE:
            # before the truncation), or its requests were all lost (after it)
            if refused:
                return ""
            return (f" (real ArduPilot, which writes uploads in place, may now hold its previous "
                    f"mission cut to {len(self.items)} items: upload a mission again)")
        taken = self._last_sent           # the vehicle asked for this one: those below were stored
        kept = ("" if not taken else ", item 0 replaced by this upload's" if taken == 1
                else f", items 0-{taken - 1} replaced by this upload's")
        return (f" (real ArduPilot, which writes uploads in place, now holds its previous "
                f"mission cut to {len(self.items)} items{kept}: upload a mission again)")

    def _resend_period(self, seq: int) -> float:
        # the last item waits a little longer: its answer is the final ACK
        return self._period(ITEM_TIMEOUT * (2 if seq == len(self.items) - 1 else 1))

    def tick(self, now: float) -> list:
        if self.done:
            return []
        if self._verify is not None:
            return self._verify_step(self._verify.tick(now), now)
        if now < self.deadline:
            return []
        self.retries += 1
        if now - self.progress_at > GIVE_UP and self.retries > MAX_RETRIES:
            if self._all_sent:
                return self._start_verify(
                    f"no final ACK after resending the last item for {GIVE_UP:.1f} s", now)
            where = (f"waiting for the request after item {self._last_sent}"
                     if self._last_sent is not None else "waiting for the first item request")
            self._finish(TransferOutcome(
                TransferResult.TIMEOUT, f"no answer {where} for {GIVE_UP:.1f} s "
                f"({self.retries - 1} resends)" + self._in_place_note(), self._last_sent))
            return [self._ack(MAV.MAV_MISSION_OPERATION_CANCELLED)]
        if self._last_sent is None:
            self.deadline = now + self._period(COUNT_RESEND)
            self._sent("count", now)
            return [self._count()]
        # The vehicle's next request (or our item) was lost: send the item again.
        self._resent_last = self._all_sent
        self.deadline = now + self._resend_period(self._last_sent)
        self._sent(self._last_sent, now)
        return [self._item(self._last_sent)]


def _f32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def mission_crc(items: tuple[MissionItem, ...] | list[MissionItem], first: int = 0) -> int:
    """CRC-32 of a mission as the wire carries it (count, then every field of
    the items from `first`: float32 params and z, integer x/y), so a mission
    read back can be matched against an upload without keeping the items."""
    crc = zlib.crc32(struct.pack("<H", len(items)))
    for it in items[first:]:
        crc = zlib.crc32(struct.pack("<HBBffffiif", it.command, it.frame, it.autocontinue,
                                     it.param1, it.param2, it.param3, it.param4,
                                     it.x, it.y, it.z), crc)
    return crc


def mission_difference(sent: tuple[MissionItem, ...], got: tuple[MissionItem, ...],
                       first: int = 0) -> tuple[int, str] | None:
    """The first item (from `first`) where `got` is not what was `sent`, and
    how, or None when they agree. Fields are compared as the wire carries
    them (float32 params and z, integer x/y); before `first` only the count
    counts (ArduPilot answers its own home at seq 0)."""
    if len(got) != len(sent):
        return (min(len(got), len(sent)), f"{len(got)} items instead of {len(sent)}")
    for seq in range(first, len(sent)):
        a, b = sent[seq], got[seq]
        for name in ("command", "frame", "autocontinue", "x", "y"):
            if getattr(a, name) != getattr(b, name):
                return seq, f"{name} {getattr(b, name)} instead of {getattr(a, name)}"
        for name in ("param1", "param2", "param3", "param4", "z"):
            va, vb = _f32(getattr(a, name)), _f32(getattr(b, name))
            if not (va == vb or (math.isnan(va) and math.isnan(vb))):
                return seq, f"{name} {vb:g} instead of {va:g}"
    return None


class MissionDownload(_Transaction):
    """MISSION_REQUEST_LIST -> MISSION_COUNT -> (MISSION_REQUEST_INT -> MISSION_ITEM_INT)* -> ACK."""

    def __init__(self, target_system: int, target_component: int,
                 mission_type: int = MAV.MAV_MISSION_TYPE_MISSION) -> None:
        super().__init__(target_system, target_component, mission_type)
        self.count: int | None = None
        self.received: list[MissionItem] = []
        self._ready: dict[int, object] = {}   # seq -> the request prefetch packed

    def _request_list(self):
        return MAV.MAVLink_mission_request_list_message(
            self.target_system, self.target_component, self.mission_type)

    def _request(self, seq: int):
        msg = self._ready.pop(seq, None)
        if msg is None:
            msg = MAV.MAVLink_mission_request_int_message(
                self.target_system, self.target_component, seq, self.mission_type)
        return msg

    def prefetch(self) -> None:
        """Pack the request after the one just sent (see MissionUpload.prefetch)."""
        seq = len(self.received) + 1
        if self.count is not None and seq < self.count and not self._ready:
            self._ready[seq] = prepare(MAV.MAVLink_mission_request_int_message(
                self.target_system, self.target_component, seq, self.mission_type))

    def quick(self, msgid: int, seq: int, src: int, comp: int, mission_type: int):
        """The request handle() will send after a MISSION_ITEM_INT with
        these fields (the next item's), when prefetch already packed it, else
        None (see MissionUpload.quick). Not the last item: its answer is the ACK."""
        if (msgid != _ITEM_INT or self.outcome is not None or self.count is None
                or seq != len(self.received) or seq + 1 >= self.count or src != self.target_system
                or (self.target_component and comp != self.target_component)
                or mission_type != self.mission_type):
            return None
        return self._ready.get(seq + 1)

    def start(self, now: float) -> list:
        self.deadline = now + COUNT_RESEND
        self.progress_at = now
        self._sent("list", now)
        return [self._request_list()]

    def handle(self, msg, now: float) -> list:
        if self.done or not self._ours(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT" and self.count is None:
            self.count = msg.count
            self.progress_at = now
            self.retries = 0
            self._answered("list", now)
            if self.count == 0:
                self._finish(TransferOutcome(TransferResult.SUCCESS, "empty", None, ()))
                return [self._ack(MAV.MAV_MISSION_ACCEPTED)]
            self.deadline = now + self._period(ITEM_TIMEOUT)
            self._sent(0, now)
            return [self._request(0)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.count is not None:
            if msg.seq != len(self.received):
                return []   # duplicate or out of order: our request stands
            item = MissionItem.from_message(msg)
            if kind == "MISSION_ITEM":   # float degrees: normalise to the INT form
                item = MissionItem(item.command, item.frame, item.param1, item.param2,
                                   item.param3, item.param4, round(msg.x * 1e7),
                                   round(msg.y * 1e7), msg.z, item.autocontinue)
            self._answered(len(self.received), now)
            self.received.append(item)
            self.progress_at = now
            self.retries = 0   # resends since the last step forward are what count
            if len(self.received) == self.count:
                self._finish(TransferOutcome(TransferResult.SUCCESS, "downloaded", None,
                                             tuple(self.received)))
                return [self._ack(MAV.MAV_MISSION_ACCEPTED)]
            self.deadline = now + self._period(ITEM_TIMEOUT)
            self._sent(len(self.received), now)
            return [self._request(len(self.received))]
        if kind == "MISSION_ACK" and msg.type not in (
                MAV.MAV_MISSION_ACCEPTED, MAV.MAV_MISSION_ERROR, MAV.MAV_MISSION_INVALID_SEQUENCE):
            # ERROR / INVALID_SEQUENCE are what ArduPilot answers to late
            # duplicates of an earlier upload's items: not about this download.
            self._finish(TransferOutcome(
                TransferResult.REJECTED,
                f"vehicle answered {enum_name('MAV_MISSION_RESULT', msg.type)}",
                len(self.received)))
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        if now - self.progress_at > GIVE_UP and self.retries > DOWNLOAD_RESENDS:
            quiet = now - self.progress_at
            self._finish(TransferOutcome(
                TransferResult.TIMEOUT,
                f"no answer for item {len(self.received)} for {quiet:.1f} s ({self.retries - 1} resends)"
                if self.count is not None
                else f"no MISSION_COUNT for {quiet:.1f} s ({self.retries - 1} resends)",
                len(self.received) if self.count is not None else None))
            return []
        if self.count is None:
            self.deadline = now + self._period(COUNT_RESEND)
            self._sent("list", now)
            return [self._request_list()]
        self.deadline = now + self._period(ITEM_TIMEOUT)
        self._sent(len(self.received), now)
        return [self._request(len(self.received))]
