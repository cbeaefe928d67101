"""Client side of the MAVLink parameter microservice, as pure state machines
(messages and mission time in, messages out), like the mission and command
clients.

- `ParamList`: PARAM_REQUEST_LIST, then every PARAM_VALUE kept by index; when
  the stream goes quiet with indices missing, each missing one is asked for
  with PARAM_REQUEST_READ by index (QGroundControl's and MAVSDK's recovery).
- `ParamRead`: PARAM_REQUEST_READ by name (or index) until its PARAM_VALUE.
- `ParamSet`: PARAM_SET until the vehicle's PARAM_VALUE echoes the new value;
  an echo of another value (an old one overtaken on the way) is not an
  answer, and after every retry the client reports what the vehicle holds.

INT parameters travel either C-cast (ArduPilot: the float holds the number)
or byte-wise (PX4: the float's bytes are the int32's); `encode` / `decode`
convert, and the echo check compares the wire float bit for bit.
"""
from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field

from .wire import MAV

ACK_TIMEOUT = 0.5     # mission seconds before a PARAM_SET / READ is sent again
QUIET_TIMEOUT = 1.0   # mission seconds of silence before missing indices are asked for
# Give up after GIVE_UP without progress and at least MAX_RETRIES resends since
# that progress
# (not after N resends alone: at 30 % loss each way half the round trips
# fail, and a full list has hundreds; nor after the time alone: at a high
# speedup the hub's wall-time floor on resends leaves few in GIVE_UP).
# 16 resends at 50 % round-trip loss fail 1 time in 130 000 (8 failed 1 in
# 500, and a run of the suite makes a dozen transfers at that loss). A name
# the vehicle does not have costs 8.5 mission seconds to report.
MAX_RETRIES = 16
GIVE_UP = 5.0
READ_BATCH = 8        # missing indices asked for at once
INT_TYPES = {MAV.MAV_PARAM_TYPE_UINT8, MAV.MAV_PARAM_TYPE_INT8, MAV.MAV_PARAM_TYPE_UINT16,
             MAV.MAV_PARAM_TYPE_INT16, MAV.MAV_PARAM_TYPE_UINT32, MAV.MAV_PARAM_TYPE_INT32}


class ParamResult(enum.Enum):
    SUCCESS = "success"
    REJECTED = "rejected"   # the vehicle kept another value
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class Param:
    name: str
    value: float          # decoded: the number the parameter holds
    type: int             # MAV_PARAM_TYPE
    index: int


@dataclass(frozen=True)
class ParamOutcome:
    result: ParamResult
    detail: str = ""
    params: dict[str, Param] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.result is ParamResult.SUCCESS


def _f2i(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def _i2f(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def _bits(value: float) -> bytes:
    return struct.pack("<f", value)


def encode(value: float, param_type: int, bytewise: bool) -> float:
    """The wire float for `value`."""
    if param_type in INT_TYPES:
        return _i2f(int(round(value))) if bytewise else float(int(round(value)))
    return value


def decode(wire: float, param_type: int, bytewise: bool) -> float:
    """The number a PARAM_VALUE's float carries."""
    if param_type in INT_TYPES and bytewise:
        return float(_f2i(wire))
    return float(wire)


def _name(msg) -> str:
    pid = msg.param_id
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", errors="replace")
    return pid.split("\x00", 1)[0]


class _ParamTransaction:
    def __init__(self, target_system: int, target_component: int, bytewise: bool) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self.bytewise = bytewise
        self.outcome: ParamOutcome | None = None
        self.retries = 0
        self.deadline = 0.0
        self.progress_at = 0.0

    @property
    def done(self) -> bool:
        return self.outcome is not None

    def _value(self, msg) -> Param | None:
        """A PARAM_VALUE from the vehicle's autopilot, decoded; else None."""
        if (msg.get_type() != "PARAM_VALUE" or msg.get_srcSystem() != self.target_system
                or (self.target_component and msg.get_srcComponent() != self.target_component)):
            return None
        return Param(_name(msg), decode(msg.param_value, msg.param_type, self.bytewise),
                     msg.param_type, msg.param_index)

    def _read(self, name: str = "", index: int = -1):
        return MAV.MAVLink_param_request_read_message(
            self.target_system, self.target_component, name.encode(), index)


class ParamList(_ParamTransaction):
    def __init__(self, target_system: int, target_component: int, *, bytewise: bool = False) -> None:
        super().__init__(target_system, target_component, bytewise)
        self.count: int | None = None
        self.by_index: dict[int, Param] = {}

    def _request_list(self):
        return MAV.MAVLink_param_request_list_message(self.target_system, self.target_component)

    def start(self, now: float) -> list:
        self.deadline = now + ACK_TIMEOUT
        self.progress_at = now
        return [self._request_list()]

    def _missing(self) -> list[int]:
        assert self.count is not None
        return [i for i in range(self.count) if i not in self.by_index]

    def handle(self, msg, now: float) -> list:
        p = self._value(msg)
        if self.done or p is None:
            return []
        if self.count is None:
            self.count = msg.param_count
        if 0 <= p.index < (self.count or 0) and p.index not in self.by_index:
            self.by_index[p.index] = p
            self.progress_at = now
            self.retries = 0   # resends since the last progress are what count
        self.deadline = now + QUIET_TIMEOUT   # the stream is alive
        if not self._missing():
            params = {q.name: q for q in self.by_index.values()}
            self.outcome = ParamOutcome(ParamResult.SUCCESS, f"{self.count} parameters", params)
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        if now - self.progress_at > GIVE_UP and self.retries > MAX_RETRIES:
            if self.count is None:
                self.outcome = ParamOutcome(ParamResult.TIMEOUT,
                                            f"no PARAM_VALUE for {GIVE_UP:.0f} s of PARAM_REQUEST_LIST")
                return []
            missing = self._missing()
            self.outcome = ParamOutcome(
                ParamResult.TIMEOUT,
                f"{len(missing)} of {self.count} parameters never came (first: index {missing[0]}) "
                f"after {GIVE_UP:.0f} s of PARAM_REQUEST_READ",
                {q.name: q for q in self.by_index.values()})
            return []
        if self.count is None:
            self.deadline = now + ACK_TIMEOUT
            return [self._request_list()]
        batch = self._missing()[:READ_BATCH]
        self.deadline = now + ACK_TIMEOUT
        return [self._read(index=i) for i in batch]


class ParamRead(_ParamTransaction):
    def __init__(self, target_system: int, target_component: int, name: str = "", index: int = -1,
                 *, bytewise: bool = False) -> None:
        if not name and index < 0:
            raise ValueError("a parameter is read by name or by index")
        super().__init__(target_system, target_component, bytewise)
        self.name, self.index = name, index

    def start(self, now: float) -> list:
        self.deadline = now + ACK_TIMEOUT
        self.progress_at = now
        return [self._read(self.name, -1 if self.name else self.index)]

    def handle(self, msg, now: float) -> list:
        p = self._value(msg)
        if self.done or p is None:
            return []
        if (self.name and p.name == self.name) or (not self.name and p.index == self.index):
            self.outcome = ParamOutcome(ParamResult.SUCCESS, f"{p.name} = {p.value:g}", {p.name: p})
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        what = self.name or f"index {self.index}"
        if now - self.progress_at > GIVE_UP and self.retries > MAX_RETRIES:
            self.outcome = ParamOutcome(ParamResult.TIMEOUT, f"no PARAM_VALUE for {what} "
                                        f"after {self.retries - 1} requests")
            return []
        self.deadline = now + ACK_TIMEOUT
        return [self._read(self.name, -1 if self.name else self.index)]


class ParamSet(_ParamTransaction):
    def __init__(self, target_system: int, target_component: int, name: str, value: float,
                 param_type: int = MAV.MAV_PARAM_TYPE_REAL32, *, bytewise: bool = False) -> None:
        if not 0 < len(name.encode()) <= 16:
            raise ValueError(f"parameter name {name!r} must be 1..16 characters")
        super().__init__(target_system, target_component, bytewise)
        self.name, self.param_type = name, param_type
        self.value = value
        self.wire = encode(value, param_type, bytewise)
        self.last_seen: Param | None = None

    def _set(self):
        return MAV.MAVLink_param_set_message(self.target_system, self.target_component,
                                             self.name.encode(), self.wire, self.param_type)

    def start(self, now: float) -> list:
        self.deadline = now + ACK_TIMEOUT
        self.progress_at = now
        return [self._set()]

    def handle(self, msg, now: float) -> list:
        p = self._value(msg)
        if self.done or p is None or p.name != self.name:
            return []
        self.last_seen = p
        if _bits(msg.param_value) == _bits(self.wire):
            self.outcome = ParamOutcome(ParamResult.SUCCESS, f"{self.name} = {p.value:g}", {p.name: p})
        return []   # another value: an old echo, or the vehicle refused; the timer decides

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        self.retries += 1
        if now - self.progress_at > GIVE_UP and self.retries > MAX_RETRIES:
            if self.last_seen is not None:
                self.outcome = ParamOutcome(
                    ParamResult.REJECTED,
                    f"{self.name}: vehicle keeps {self.last_seen.value:g}, not {self.value:g}",
                    {self.name: self.last_seen})
            else:
                self.outcome = ParamOutcome(ParamResult.TIMEOUT,
                                            f"{self.name}: no PARAM_VALUE after {self.retries - 1} "
                                            f"PARAM_SET (no such parameter?)")
            return []
        self.deadline = now + ACK_TIMEOUT
        return [self._set()]
