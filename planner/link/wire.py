"""The MAVLink dialect and the wire structs the planner builds.

Kept apart from the domain: the rest of the planner talks in `MissionItem`s
and local metres; only this module and the protocol clients know field names.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from operator import attrgetter
from typing import Any, Callable, Iterable

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

MAV = mavlink
GCS_SYSID = 255
GCS_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190, as QGroundControl uses
AUTOPILOT_COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1
_MCRF4XX = getattr(mavlink, "mcrf4xx", None)   # fastcrc's C function, when pymavlink found it


def frame_crc(data: bytes) -> int:
    """MAVLink's CRC-16/MCRF4XX of `data` (a frame after its magic byte, plus
    CRC_EXTRA): fastcrc's C function called directly when pymavlink uses it
    (x25crc's object and type checks cost five times the CRC), else x25crc."""
    if _MCRF4XX is not None:
        return _MCRF4XX(data, 0xFFFF)
    return mavlink.x25crc(data).crc


@dataclass(frozen=True)
class MissionItem:
    """One mission item as the mission protocol carries it (MISSION_ITEM_INT)."""

    command: int
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude degE7 for *_INT frames
    y: int = 0  # longitude degE7
    z: float = 0.0  # altitude metres in the frame's reference
    autocontinue: int = 1

    def to_message(self, target_system: int, target_component: int, seq: int,
                   mission_type: int = 0) -> mavlink.MAVLink_message:
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, seq, self.frame, self.command, 0,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, mission_type)

    @classmethod
    def from_message(cls, msg: mavlink.MAVLink_message) -> "MissionItem":
        return cls.quick(msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
                         msg.x, msg.y, msg.z, msg.autocontinue)

    @classmethod
    def quick(cls, command: int, frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
              param1: float = 0.0, param2: float = 0.0, param3: float = 0.0, param4: float = 0.0,
              x: int = 0, y: int = 0, z: float = 0.0, autocontinue: int = 1) -> "MissionItem":
        """MissionItem(...) without the frozen dataclass's __init__, which
        sets each field through object.__setattr__ (a third of a download
        step's bookkeeping; half of building a survey's items)."""
        item = object.__new__(cls)
        item.__dict__.update(command=command, frame=frame, param1=param1, param2=param2, param3=param3,
                             param4=param4, x=x, y=y, z=z, autocontinue=autocontinue)
        return item

    @classmethod
    def at_each(cls, command: int, points: Iterable[tuple[int, int]], z: float) -> list["MissionItem"]:
        """One item of `command` at each (x, y) point (degE7), all at `z`,
        its other fields the defaults: a survey's waypoints, at a quarter of
        quick()'s cost each."""
        fields = {"command": command, "frame": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, "param1": 0.0,
                  "param2": 0.0, "param3": 0.0, "param4": 0.0, "x": 0, "y": 0, "z": z, "autocontinue": 1}
        items = []
        new = object.__new__
        for x, y in points:
            item = new(cls)
            d = item.__dict__
            d.update(fields)
            d["x"], d["y"] = x, y
            items.append(item)
        return items


def enum_name(enum: str, value: int) -> str:
    """MAV_MISSION_RESULT 13 -> 'MAV_MISSION_INVALID_SEQUENCE' (or the number)."""
    entry = mavlink.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum}({value})"


def _payload(mav, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
    """Stands in for MAVLink_message._pack: hands back the payload the
    generated pack() built, unframed."""
    return payload


def _plain_fields(kind: type) -> Callable[[Any], tuple] | None:
    """For a message class whose generated pack() hands its fields to its
    struct unchanged (no arrays, no strings), a getter of those fields in
    wire order; else None (pack() itself is called)."""
    if any(n != 1 for n in kind.lengths) or any(t.startswith("char") for t in kind.fieldtypes):
        return None
    names = kind.ordered_fieldnames
    return attrgetter(*names) if len(names) > 1 else (lambda m, n=names[0]: (getattr(m, n),))


_PLAIN: dict[type, Callable[[Any], tuple] | None] = {}


def payload_v2(msg) -> bytes:
    """`msg`'s MAVLink 2 payload, trailing zero bytes truncated: the one
    prepare() kept, or packed as the message's own generated pack() packs it
    (its struct, straight from the fields when pack() does nothing else)."""
    body = msg.__dict__.get(_PREPARED)
    if body is not None:
        return body
    kind = type(msg)
    try:
        fields = _PLAIN[kind]
    except KeyError:
        fields = _PLAIN[kind] = _plain_fields(kind)
    if fields is not None:
        payload = kind.unpacker.pack(*fields(msg))
    else:
        msg._pack = _payload
        try:
            payload = msg.pack(None)
        finally:
            del msg._pack
    return payload[:max(1, len(payload.rstrip(b"\0")))]   # MAVLink 2 truncates trailing zero bytes


_PREPARED = "_mavcoop_payload"


def prepare(msg):
    """Pack `msg`'s payload now, for a frame_v2 later (a protocol client
    readies its next answer while the vehicle works on the last one). The
    message must not change afterwards. Returns `msg`."""
    msg.__dict__[_PREPARED] = payload_v2(msg)
    return msg
