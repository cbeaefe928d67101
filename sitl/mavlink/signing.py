"""MAVLink 2 signing on the vehicle side, as ArduPilot does it (GCS_Signing.cpp
over the MAVLink C library's `mavlink_signature_check`).

- Key file (`python -m sitl --signing-key FILE`): one passphrase line,
  secret = SHA-256(passphrase) as MAVProxy's `signing setup PASSPHRASE` sends
  it in SETUP_SIGNING. ArduPilot keeps the key it got that way in storage;
  the SITL reads it at start instead and ignores SETUP_SIGNING.
- Once a key is set, every link requires signed frames, except RADIO_STATUS
  and RADIO (ArduPilot's accept list: a radio modem injects them unsigned).
  ArduPilot also lets everything through on channel 0 (USB); the SITL has no
  such channel.
- A frame is accepted when its signature matches and its timestamp is newer
  than the last one of its stream (link id, sysid, compid); a new stream must
  be at most one minute behind our timestamp. One stream table per vehicle
  serves all its links and peers, as ArduPilot's single `signing_streams`.
- Outgoing frames are signed with a timestamp that never goes back and
  follows the wall clock (ArduPilot syncs it from GPS time).
"""
from __future__ import annotations

import hashlib
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

EPOCH_2015 = 1420070400
TICKS = 100_000                      # 10 µs units per second
MAX_NEW_STREAM_LAG = 60 * TICKS
UNSIGNED_ALLOWED = frozenset({mav.MAVLINK_MSG_ID_RADIO_STATUS, mav.MAVLINK_MSG_ID_RADIO})


class KeyFileError(ValueError):
    """`FILE: reason`; never quotes the file's contents."""


class Secret:
    """32 key bytes that print as a placeholder."""

    __slots__ = ("key", "path")

    def __init__(self, key: bytes, path: str) -> None:
        self.key, self.path = key, path

    def __repr__(self) -> str:
        return f"Secret(from {self.path!r})"


def read_key_file(path: str) -> Secret:
    try:
        raw = open(path, "rb").read()
    except OSError as e:
        raise KeyFileError(f"{path}: cannot read the signing key file: {e.strerror or e}") from None
    if any(b > 0x7E or (b < 0x20 and b not in (9, 10, 13)) for b in raw):
        raise KeyFileError(f"{path}: not a passphrase file (binary or non-ASCII bytes); "
                           "expected one line of printable ASCII")
    words = raw.decode("ascii").split()
    if len(words) != 1:
        raise KeyFileError(f"{path}: expected exactly one passphrase word, found {len(words)}")
    return Secret(hashlib.sha256(words[0].encode("ascii")).digest(), path)


class VehicleSigning:
    """One vehicle's signing state, shared by all its links."""

    def __init__(self, secret: Secret, unix_wall: Callable[[], float], link_id: int = 0) -> None:
        self.secret = secret
        self.unix_wall = unix_wall
        self.link_id = link_id
        self.stamp = 0
        self.streams: dict[tuple[int, int, int], int] = {}
        self.dropped = 0

    def _sync(self) -> int:
        self.stamp = max(self.stamp, int((self.unix_wall() - EPOCH_2015) * TICKS))
        return self.stamp

    def sign_next(self, packer) -> None:
        """Set up the pymavlink encoder to sign the frame it packs next."""
        self.stamp = self._sync() + 1
        s = packer.signing
        s.secret_key, s.link_id, s.sign_outgoing, s.timestamp = self.secret.key, self.link_id, True, self.stamp

    def allows(self, m) -> bool:
        """True if message m (parsed without a key) is authentic and fresh."""
        ok = self._verdict(bytes(m.get_msgbuf()), m.get_msgId())
        self.dropped += not ok
        return ok

    def _verdict(self, buf: bytes, msgid: int) -> bool:
        if not (len(buf) > 23 and buf[0] == 0xFD and buf[2] & 1):
            return msgid in UNSIGNED_ALLOWED
        if hashlib.sha256(self.secret.key + buf[:-6]).digest()[:6] != buf[-6:]:
            return False                     # checked first: a forgery must not touch the streams
        key, ts = (buf[-13], buf[5], buf[6]), int.from_bytes(buf[-12:-6], "little")
        last = self.streams.get(key)
        if (ts + MAX_NEW_STREAM_LAG < self._sync()) if last is None else ts <= last:
            return False                     # replayed, or a new stream from over a minute ago
        self.streams[key] = ts
        self.stamp = max(self.stamp, ts)
        return True
