"""Telemetry log in the .tlog format every MAVLink tool reads: records of an
8-byte big-endian timestamp (µs since the Unix epoch) and one raw packet.
Both directions go in, so the log alone tells the whole exchange."""
from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO, Callable, Iterator

from .wire import MAV

_STAMP = struct.Struct(">Q").pack   # written once per message heard or sent
_READ_STAMP = struct.Struct(">Q").unpack_from


class TlogWriter:
    def __init__(self, path: Path | str, unix_time: Callable[[], float]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO = open(self.path, "wb")
        self._unix_time = unix_time
        self.records = 0

    def write(self, packet: bytes) -> None:
        self._file.write(_STAMP(int(self._unix_time() * 1e6)) + packet)
        self.records += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def _frame_length(data: bytes, at: int) -> int | None:
    """Bytes of the MAVLink frame starting at `at` (from its own header:
    version 2, signed or not, or version 1), or None if none starts there."""
    if at + 3 > len(data):
        return None
    if data[at] == MAV.PROTOCOL_MARKER_V2:
        return data[at + 1] + 12 + (13 if data[at + 2] & MAV.MAVLINK_IFLAG_SIGNED else 0)
    if data[at] == MAV.PROTOCOL_MARKER_V1:
        return data[at + 1] + 8
    return None


def read_tlog(path: Path | str) -> Iterator[tuple[float, object]]:
    """(unix time, message) of every record a .tlog holds, in order; a
    record that does not decode is skipped. Each record's frame is cut by
    its own length before it is parsed: pymavlink's readers parse the file
    as one stream, and a MAVLink 1 frame among version 2 ones (a vehicle's,
    or a forged one the socket fuzz sent) made both lose records after it
    (mavlogfile read two bytes of the next timestamp as part of it; the
    index mavlink_connection() builds lost the log's first record, the
    planner's mission). A record whose length cannot be read (another
    tool's garbage) is skipped by looking for the next frame start behind
    a timestamp."""
    data = Path(path).read_bytes()
    parser = MAV.MAVLink(None)
    parser.robust_parsing = True
    at = 0
    while at + 8 < len(data):
        n = _frame_length(data, at + 8)
        if n is None or at + 8 + n > len(data):
            at += 1            # not a record boundary: look further on
            continue
        (stamp,) = _READ_STAMP(data, at)
        frame = data[at + 8:at + 8 + n]
        at += 8 + n
        try:
            msgs = parser.parse_buffer(frame) or []
        except Exception:     # pymavlink raises on some corrupt input even when robust
            msgs = []
        if parser.buf_len():
            parser = MAV.MAVLink(None)     # a bad frame's leftovers must not run into the next
            parser.robust_parsing = True
        for msg in msgs:
            if msg.get_type() != "BAD_DATA":
                msg._timestamp = stamp * 1e-6
                yield msg._timestamp, msg
