"""The planner's own account of a run, kept in its .tlog beside the MAVLink
traffic, so that the log alone is enough to replay the run: the mission file
at the start, every timeline event as it happens, and at the end the lanes,
advisories and phase timings.

Each record is a JSON document (zlib-compressed when longer than RAW_UP_TO
bytes; a short one, a timeline event, as it is) cut into MAVLink TUNNEL
messages (payload_type 49344, in the range the MAVLink spec leaves to local
use) from the planner (sysid 255, compid 190) to itself. They are written to
the log only, never sent on a link. Any MAVLink tool reads past them
(`mavlogdump.py --types TUNNEL` shows them).
"""
from __future__ import annotations

import json
import struct
import zlib
from typing import Any, Callable

from ..link.wire import GCS_COMPID, GCS_SYSID, MAV, frame_crc

PAYLOAD_TYPE = 0xC0C0        # 49344: > 32767, a "local" TUNNEL payload type
_HEADER = struct.Struct("<HHH")   # document id, chunk index, chunk count
CHUNK = 128 - _HEADER.size
RAW_UP_TO = 4 * CHUNK        # bytes: shorter documents are not compressed


_TUNNEL = MAV.MAVLink_tunnel_message
_FRAME_HEADER = struct.Struct("<BBBBBBBHB")   # MAVLink 2: magic, len, flags x2, seq, sysid, compid, msgid
_TUNNEL_FIELDS = struct.Struct("<HBBB")       # payload_type, target system, component, payload_length
_CRC = struct.Struct("<H")
_CRC_EXTRA = bytes((_TUNNEL.crc_extra,))


def tunnel_frame(seq: int, payload: bytes) -> bytes:
    """The MAVLink 2 TUNNEL frame (from and to the planner) pymavlink would
    pack for `payload` (<= 128 bytes): the journal writes one per timeline
    event, inside the phases being timed, and pymavlink's general packing
    (a 128-element list, trailing zeros stripped one by one in Python)
    cost several times the compression. Byte for byte the same frame
    (tests/test_journal_frames.py)."""
    body = (_TUNNEL_FIELDS.pack(PAYLOAD_TYPE, GCS_SYSID, GCS_COMPID, len(payload)) + payload).rstrip(b"\0")
    body = body or b"\0"    # MAVLink 2 truncates trailing zero bytes, keeping one
    header = _FRAME_HEADER.pack(MAV.PROTOCOL_MARKER_V2, len(body), 0, 0, seq, GCS_SYSID, GCS_COMPID,
                                _TUNNEL.id & 0xFFFF, _TUNNEL.id >> 16)
    return header + body + _CRC.pack(frame_crc(header[1:] + body + _CRC_EXTRA))


class JournalWriter:
    """Packs documents into TUNNEL packets and hands them to `write` (the
    tlog's writer)."""

    def __init__(self, write: Callable[[bytes], None]) -> None:
        self._write = write
        # A sequence of its own: the hub's sequence numbers stay those of the wire.
        self._seq = 0
        self._next_id = 0

    def record(self, kind: str, **data: Any) -> None:
        text = json.dumps({"kind": kind, **data}, allow_nan=True).encode()
        # Compressing a timeline event (written inside the phases being
        # timed) cost more than all the rest of its record and saved a
        # few dozen bytes: short documents go as they are.
        blob = text if len(text) <= RAW_UP_TO else zlib.compress(text)
        doc = self._next_id
        self._next_id = (self._next_id + 1) & 0xFFFF
        chunks = [blob[i:i + CHUNK] for i in range(0, len(blob), CHUNK)] or [b""]
        for k, part in enumerate(chunks):
            self._write(tunnel_frame(self._seq, _HEADER.pack(doc, k, len(chunks)) + part))
            self._seq = (self._seq + 1) % 256


class JournalReader:
    """Feed it TUNNEL messages in log order; it returns each document once
    its last chunk is in."""

    def __init__(self) -> None:
        self._parts: dict[int, dict[int, bytes]] = {}

    def feed(self, msg) -> dict | None:
        if msg.get_srcSystem() != GCS_SYSID or msg.payload_type != PAYLOAD_TYPE:
            return None
        raw = bytes(msg.payload[:msg.payload_length])
        if len(raw) < _HEADER.size:
            return None
        doc, k, n = _HEADER.unpack_from(raw)
        parts = self._parts.setdefault(doc, {})
        parts[k] = raw[_HEADER.size:]
        if len(parts) < n:
            return None
        del self._parts[doc]
        try:
            blob = b"".join(parts[i] for i in range(n))
            # JSON starts with "{"; a zlib stream never does (its first byte is 0x?8)
            return json.loads(blob if blob[:1] == b"{" else zlib.decompress(blob))
        except (zlib.error, ValueError, KeyError):
            return None
