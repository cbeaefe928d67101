"""A mission transfer's hot messages decoded straight from the datagram.

An upload is a run of MISSION_REQUEST_INT -> MISSION_ITEM_INT steps and a
download the other way round; pymavlink's parser (parse_char, its buffer and
decode()) cost about half the planner's CPU of such a step. A datagram that
holds exactly one unsigned MAVLink 2 frame of one of these types (and
MISSION_REQUEST, which ArduPilot may still send), with a
good CRC, is decoded here in a few C calls into the very object pymavlink's
decode() builds (same class, fields and header attributes; tests/
test_fastpath.py); anything else (signed, MAVLink 1, several frames, a bad
CRC, another type) goes to the peer's parser as before.
"""
from __future__ import annotations

import struct

from .wire import MAV, frame_crc

_TYPES = {kind.id: (kind, bytes((kind.crc_extra,)), tuple(kind.orders))
          for kind in (MAV.MAVLink_mission_request_int_message, MAV.MAVLink_mission_item_int_message,
                       MAV.MAVLink_mission_request_message)}   # ArduPilot may still request with 40
# none has an array or a char field: decode()'s reordering is all there is
assert all(sum(k.lengths) == len(k.lengths) and "char" not in "".join(k.fieldtypes)
           for k, _, _ in _TYPES.values())


def decode_single(data: bytes):
    """The message in `data` when it is one unsigned MAVLink 2 frame of a
    mission transfer's hot types with a good CRC, else None."""
    n = len(data)
    if n < 12 or data[0] != 0xFD or data[2] != 0 or n != data[1] + 12:
        return None
    msgid = data[7] | data[8] << 8 | data[9] << 16
    known = _TYPES.get(msgid)
    if known is None:
        return None
    kind, crc_extra, orders = known
    crc = data[-2] | data[-1] << 8
    if frame_crc(data[1:-2] + crc_extra) != crc:
        return None          # the parser reports it as pymavlink always has
    size = kind.unpacker.size
    payload = data[10:-2]
    if len(payload) < size:
        payload = payload + bytes(size - len(payload))   # MAVLink 2 trailing zeros
    fields = kind.unpacker.unpack(payload[:size])
    msg = kind(*[fields[i] for i in orders])
    buf = bytearray(data)
    msg._signed = False
    msg._msgbuf = buf
    msg._payload = buf[6:-2]      # as decode() keeps it
    msg._crc = crc
    msg._header = MAV.MAVLink_header(msgid, 0, data[3], data[1], data[4], data[5], data[6])
    return msg


def _offsets(kind) -> tuple[int, int, int, int]:
    """Byte offsets of seq, target_system, target_component and mission_type
    in `kind`'s payload (fields in wire order, none an array)."""
    fmt = kind.native_format.decode()[1:]
    at = {name: struct.calcsize("<" + fmt[:i]) for i, name in enumerate(kind.ordered_fieldnames)}
    return at["seq"], at["target_system"], at["target_component"], at["mission_type"]


_PEEK = {kind.id: (crc_extra, kind.unpacker.size, _offsets(kind))
         for kind, crc_extra, _ in (_TYPES[MAV.MAVLINK_MSG_ID_MISSION_REQUEST_INT],
                                    _TYPES[MAV.MAVLINK_MSG_ID_MISSION_ITEM_INT])}


def peek_transfer(data: bytes) -> tuple[int, int, int, int, int, int, int] | None:
    """(msgid, sysid, compid, seq, target_system, target_component,
    mission_type) of `data` when it is one unsigned MAVLink 2 frame of
    MISSION_REQUEST_INT or MISSION_ITEM_INT with a good CRC, else None:
    what the hub needs to answer a transfer's step before decoding it
    (decode_single builds the whole message afterwards)."""
    n = len(data)
    if n < 12 or data[0] != 0xFD or data[2] != 0 or n != data[1] + 12:
        return None
    msgid = data[7] | data[8] << 8 | data[9] << 16
    known = _PEEK.get(msgid)
    if known is None:
        return None
    crc_extra, size, (seq_at, ts_at, tc_at, mt_at) = known
    if frame_crc(data[1:-2] + crc_extra) != data[-2] | data[-1] << 8:
        return None
    payload = data[10:-2]
    if len(payload) < size:
        payload = payload + bytes(size - len(payload))   # MAVLink 2 trailing zeros
    return (msgid, data[5], data[6], payload[seq_at] | payload[seq_at + 1] << 8, payload[ts_at],
            payload[tc_at], payload[mt_at])
