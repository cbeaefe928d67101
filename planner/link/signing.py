"""MAVLink 2 message signing for the planner: the key file, signing what the
hub sends, and checking what it receives.

Key file: one line holding a passphrase (printable ASCII, no spaces), the
secret key being SHA-256 of it, exactly as MAVProxy's `signing setup
PASSPHRASE` and `signing key PASSPHRASE` derive it, so one file serves the
planner, the built-in SITL and a MAVProxy console on the same vehicles.

Checking follows the MAVLink C library (`mavlink_signature_check`), not
pymavlink: the signature is verified *before* the timestamp is recorded (so a
forged frame cannot push a stream's timestamp forward and lock the real
sender out), and one stream table serves every link and every peer (so a
frame replayed from another socket is still a replay). Timestamps are 10 µs
units since 2015-01-01 taken from the wall clock, as ArduPilot sets them from
GPS time: they must mean real time for replay protection to work.
"""
from __future__ import annotations

import hashlib
from collections import Counter
from pathlib import Path
from typing import Callable

from ..errors import MavcoopError
from .wire import MAV

SIGNING_EPOCH = 1420070400          # 2015-01-01T00:00:00Z, Unix seconds
TICKS_PER_SECOND = 100_000          # timestamp unit: 10 µs
NEW_STREAM_MAX_AGE = 60 * TICKS_PER_SECOND   # a new stream may start at most 1 minute back
SIGNATURE_LEN = 13                  # link id (1) + timestamp (6) + signature (6)
# What MAVProxy lets through unsigned: messages a radio modem injects itself.
ACCEPT_UNSIGNED = frozenset({MAV.MAVLINK_MSG_ID_RADIO_STATUS, MAV.MAVLINK_MSG_ID_RADIO})


class SigningKeyError(MavcoopError):
    """The key file cannot be used; the message names the file, never its contents."""


class SigningKey:
    """A 32-byte secret that never shows itself in a repr, a log or an error."""

    __slots__ = ("_secret", "source")

    def __init__(self, secret: bytes, source: str) -> None:
        if len(secret) != 32:
            raise ValueError("a MAVLink signing key is 32 bytes")
        self._secret = bytes(secret)
        self.source = source

    @property
    def secret(self) -> bytes:
        return self._secret

    def __repr__(self) -> str:
        return f"SigningKey(from {self.source!r})"

    __str__ = __repr__


def key_from_passphrase(passphrase: str, source: str = "passphrase") -> SigningKey:
    """SHA-256 of the ASCII passphrase (MAVProxy's passphrase_to_key)."""
    return SigningKey(hashlib.sha256(passphrase.encode("ascii")).digest(), source)


def load_key(path: str | Path) -> SigningKey:
    """Read a key file; SigningKeyError `FILE: reason` (no contents) otherwise."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"{name}: cannot read the signing key file: {exc.strerror or exc}") from None
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as exc:
        raise SigningKeyError(f"{name}: not a passphrase file: byte {exc.start + 1} is not ASCII "
                              "(expected one line of printable ASCII, as MAVProxy's "
                              "'signing setup PASSPHRASE')") from None
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    if not lines:
        raise SigningKeyError(f"{name}: the signing key file is empty (expected one passphrase line)")
    if len(lines) > 1:
        raise SigningKeyError(f"{name}: the signing key file has {len(lines)} lines "
                              "(expected one passphrase line)")
    bad = next((i for i, ch in enumerate(lines[0]) if not "!" <= ch <= "~"), None)
    if bad is not None:
        raise SigningKeyError(f"{name}: character {bad + 1} of the passphrase is a space or a "
                              "control character (MAVProxy takes one word)")
    return key_from_passphrase(lines[0], name)


def to_ticks(unix_seconds: float) -> int:
    """Unix seconds -> signing timestamp (10 µs units since 2015-01-01)."""
    return max(int((unix_seconds - SIGNING_EPOCH) * TICKS_PER_SECOND), 0)


class Signing:
    """Signs outgoing frames and checks incoming ones for one process.

    `unix` is the wall clock in Unix seconds (real time, not mission time:
    a signing timestamp must mean the same to every peer)."""

    def __init__(self, key: SigningKey, unix: Callable[[], float], link_id: int = 0,
                 accept_unsigned: frozenset[int] = ACCEPT_UNSIGNED) -> None:
        self.key = key
        self.link_id = link_id
        self.accept_unsigned = accept_unsigned
        self._unix = unix
        self._timestamp = 0
        self.streams: dict[tuple[int, int, int], int] = {}   # (link id, sysid, compid) -> last timestamp
        self.rejected: Counter[str] = Counter()

    def __repr__(self) -> str:
        return f"Signing({self.key!r}, link_id={self.link_id})"

    def now(self) -> int:
        """Our timestamp: never behind real time, never behind any we accepted."""
        self._timestamp = max(self._timestamp, to_ticks(self._unix()))
        return self._timestamp

    def prepare(self, encoder: MAV.MAVLink) -> None:
        """Make `encoder` sign its next frame with a fresh, strictly increasing timestamp."""
        stamp = self.now() + 1
        self._timestamp = stamp
        sig = encoder.signing
        sig.secret_key = self.key.secret
        sig.link_id = self.link_id
        sig.sign_outgoing = True
        sig.timestamp = stamp

    def check(self, msg) -> str | None:
        """Why a received message must be dropped (None: accept it)."""
        frame = bytes(msg.get_msgbuf())
        signed = frame[:1] == b"\xfd" and len(frame) > 10 + SIGNATURE_LEN and frame[2] & 1
        if not signed:
            return None if msg.get_msgId() in self.accept_unsigned else "unsigned"
        expected = hashlib.sha256(self.key.secret + frame[:-6]).digest()[:6]
        if expected != frame[-6:]:
            return "bad signature"
        link_id = frame[-SIGNATURE_LEN]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, frame[5], frame[6])
        last = self.streams.get(stream)
        if last is None:
            if stamp + NEW_STREAM_MAX_AGE < self.now():
                return "old timestamp"
        elif stamp <= last:
            return "replay"
        self.streams[stream] = stamp
        self._timestamp = max(self._timestamp, stamp)
        return None

    def accept(self, msg) -> bool:
        """check(), counting what was dropped and why."""
        reason = self.check(msg)
        if reason is not None:
            self.rejected[reason] += 1
        return reason is None
