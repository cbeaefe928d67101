"""Telemetry log in the .tlog format every MAVLink tool reads: records of an
8-byte big-endian timestamp (µs since the Unix epoch) and one raw packet.
Both directions go in, so the log alone tells the whole exchange."""
from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO, Callable

_STAMP = struct.Struct(">Q").pack   # written once per message heard or sent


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
