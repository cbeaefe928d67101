"""Hostile input for both programs, and the figures the soak prints.

One seeded generator (a `random.Random`) makes every kind of bad input: the
property tests draw it from hypothesis (`st.randoms()`, so hypothesis records,
explores and shrinks the choices), the socket fuzzer and `scripts/soak` from
a plain seed. Kinds of datagram:

- random bytes, with and without a MAVLink start byte;
- valid frames with bits flipped, a wrong CRC, a wrong length byte, cut
  short or run into the next frame;
- unknown message ids (pymavlink hands those up undecoded, CRC unchecked);
- MAVLink 1 frames; several frames in one datagram;
- well-formed frames with out-of-range fields: NaN and infinite floats,
  extreme integers, sequence numbers past the count, unknown modes,
  commands and mission types, addressed to the vehicle, to all (0), or to
  another sysid, sent from unexpected systems.

Left out on purpose: well-formed requests a vehicle must obey because they
are legal (MAV_CMD_INJECT_FAILURE, a finite SET_MESSAGE_INTERVAL, a finite
PARAM_SET): a fuzzer that switches the battery off proves nothing about
robustness. Their non-finite forms stay in.

Figures for the soak (each returns a dict):
- `fuzz_figures(seed, n)`: n datagrams against a running SITL; inputs tried,
  crashes (tracebacks or a dead process), heartbeat rate after.
- `bad_file_figures()`: every broken mission file through `planner validate`:
  files tried, tracebacks, wrong exits.
- `signing_figures()`: unsigned, wrongly signed and replayed commands sent to
  a signing SITL, and how many it accepted.
"""
from __future__ import annotations

import math
import random
import re
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

ROOT = Path(__file__).resolve().parent.parent
BROKEN = ROOT / "tests" / "data" / "broken"

FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, 1e38, -3.4e38, 65535.0, 2.0 ** 31, 1e-45,
          float(0x7FFFFFFF)]
INT_RANGES = {"uint8_t": (0, 0xFF), "int8_t": (-0x80, 0x7F), "uint16_t": (0, 0xFFFF), "int16_t": (-0x8000, 0x7FFF),
              "uint32_t": (0, 0xFFFFFFFF), "int32_t": (-0x80000000, 0x7FFFFFFF),
              "uint64_t": (0, 0xFFFFFFFFFFFFFFFF), "int64_t": (-0x8000000000000000, 0x7FFFFFFFFFFFFFFF)}

# what a vehicle listens to, and what a GCS listens to
VEHICLE_INPUTS = ["COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
                  "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_CLEAR_ALL",
                  "MISSION_WRITE_PARTIAL_LIST", "MISSION_SET_CURRENT", "MISSION_ACK", "PARAM_SET",
                  "PARAM_REQUEST_READ", "PARAM_REQUEST_LIST", "SET_POSITION_TARGET_GLOBAL_INT", "HEARTBEAT",
                  "RADIO_STATUS", "SETUP_SIGNING", "REQUEST_DATA_STREAM", "MANUAL_CONTROL"]
GCS_INPUTS = ["HEARTBEAT", "GLOBAL_POSITION_INT", "BATTERY_STATUS", "SYS_STATUS", "EXTENDED_SYS_STATE",
              "MISSION_CURRENT", "MISSION_ITEM_REACHED", "STATUSTEXT", "COMMAND_ACK", "MISSION_ACK",
              "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
              "HOME_POSITION", "PARAM_VALUE", "ATTITUDE", "VFR_HUD", "GPS_RAW_INT", "AUTOPILOT_VERSION"]
LEGAL_BUT_DESTRUCTIVE = {mav.MAV_CMD_INJECT_FAILURE}
KNOWN_COMMANDS = sorted(mav.enums["MAV_CMD"])
PARAM_NAMES = ["SYSID_THISMAV", "BATT_CAPACITY", "BATT_LOW_TIMER", "AIRSPEED_MAX", "AIRSPEED_CRUISE", "TKOFF_ALT",
               "WPNAV_SPEED", "LAND_SPEED", "FS_GCS_ENABL", "BATT_FS_CRT_ACT", "MIS_TAKEOFF_ALT", "NAV_DLL_ACT",
               "COM_LOW_BAT_ACT", "FW_AIRSPD_MAX", "MPC_XY_CRUISE", "RTL_RETURN_ALT"]
KINDS = ("random", "random_stx", "bitflip", "crc", "length", "truncated", "unknown_id", "out_of_range",
         "other_sysid", "many", "mavlink1")
_BY_NAME = {cls.msgname: cls for cls in mav.mavlink_map.values()}


def _int(rng: random.Random, kind: str) -> int:
    lo, hi = INT_RANGES[kind]
    return rng.choice([lo, hi, 0, 1, hi // 2 + 1, rng.randint(lo, hi), rng.randint(max(lo, -3), min(hi, 300))])


def _value(rng: random.Random, name: str, kind: str, targets: list[int]):
    """One field: biased towards the values that break things, any value possible."""
    if kind in ("float", "double"):
        return rng.choice(FLOATS) if rng.random() < 0.5 else rng.uniform(-1e4, 1e4)
    if name == "param_id":
        return rng.choice(PARAM_NAMES).encode() if rng.random() < 0.8 else bytes(rng.randrange(256) for _ in range(16))
    if kind == "char":
        return bytes(rng.randrange(256) for _ in range(rng.randrange(0, 17)))
    if name == "target_system":
        return rng.choice(targets + [0, 0, rng.randrange(256)])
    if name == "target_component":
        return rng.choice([1, 1, 0, rng.randrange(256)])
    if name == "mission_type":
        return rng.choice([0, 0, 1, 2, 255, rng.randrange(256)])
    if name in ("seq", "count", "start_index", "end_index", "param_index"):
        lo, hi = INT_RANGES[kind]
        return rng.choice([0, 1, 2, 3, hi, lo, rng.randint(lo, hi), -1 if lo < 0 else 4])
    if name == "command":
        return rng.choice([rng.choice(KNOWN_COMMANDS), rng.randrange(65536)])
    return _int(rng, kind)


def random_message(rng: random.Random, types: list[str], targets: list[int]) -> mav.MAVLink_message:
    """A well-formed message of one of `types` with hostile field values."""
    while True:
        cls = _BY_NAME[rng.choice(types)]
        arrays = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
        args = []
        for name, kind in zip(cls.fieldnames, cls.fieldtypes):
            n = arrays.get(name, 0)
            if kind == "char" or n == 0:
                args.append(_value(rng, name, kind, targets))
            else:
                args.append([_value(rng, name, kind, targets) for _ in range(n)])
        msg = cls(*args)
        if _legal_but_destructive(msg):
            continue
        return msg


def _legal_but_destructive(msg) -> bool:
    t = msg.get_type()
    if t in ("COMMAND_LONG", "COMMAND_INT"):
        if msg.command in LEGAL_BUT_DESTRUCTIVE:
            return True
        if msg.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL and math.isfinite(msg.param2):
            return True
    return t == "PARAM_SET" and math.isfinite(msg.param_value)


def pack(msg, src: tuple[int, int] = (255, 190), seq: int = 0, mavlink1: bool = False) -> bytes:
    """Frame msg; MAVLink 1 only for ids it can carry (< 256)."""
    enc = mav.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    enc.seq = seq
    return msg.pack(enc, force_mavlink1=mavlink1 and msg.get_msgId() < 256)


def _unknown_id_frame(rng: random.Random) -> bytes:
    while True:
        msgid = rng.randrange(1 << 24)
        if msgid not in mav.mavlink_map:
            break
    payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, rng.randrange(256), rng.randrange(256),
                         rng.randrange(256), msgid & 0xFFFF, msgid >> 16)
    return header + payload + struct.pack("<H", rng.randrange(65536))


def hostile_datagram(rng: random.Random, targets: list[int], types: list[str] = VEHICLE_INPUTS,
                     sources: list[tuple[int, int]] | None = None) -> tuple[str, bytes]:
    """(kind, bytes) of one hostile datagram for a peer whose sysids are `targets`."""
    sources = sources or [(255, 190), (255, 0), (rng.randrange(256), rng.randrange(256))]

    def frame() -> bytes:
        return pack(random_message(rng, types, targets), rng.choice(sources), rng.randrange(256),
                    mavlink1=rng.random() < 0.1)

    kind = rng.choice(KINDS + ("out_of_range", "out_of_range"))
    if kind == "random":
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))
    elif kind == "random_stx":
        data = bytes([rng.choice([0xFD, 0xFE])]) + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 280)))
    elif kind == "bitflip":
        data = bytearray(frame())
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
        data = bytes(data)
    elif kind == "crc":
        data = bytearray(frame())
        data[-1] ^= 0xFF
        data = bytes(data)
    elif kind == "length":
        data = bytearray(frame())
        data[1] = rng.randrange(256)
        data = bytes(data)
    elif kind == "truncated":
        f = frame()
        data = f[:rng.randrange(len(f))] + (frame() if rng.random() < 0.5 else b"")
    elif kind == "unknown_id":
        data = _unknown_id_frame(rng)
    elif kind == "other_sysid":
        others = [s for s in range(1, 255) if s not in targets]
        data = pack(random_message(rng, types, [rng.choice(others)]), rng.choice(sources))
    elif kind == "many":
        data = b"".join(frame() for _ in range(rng.randint(2, 6)))
    elif kind == "mavlink1":
        data = pack(random_message(rng, types, targets), rng.choice(sources), mavlink1=True)
    else:
        data = frame()
    return kind, data


# ---------------------------------------------------------------- the SITL under fire
def start_sitl(args: list[str], stdout=None) -> subprocess.Popen:
    import os
    env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "sitl", *args], cwd=ROOT, env=env, text=True,
                            stdout=stdout or subprocess.PIPE, stderr=subprocess.STDOUT)


class Listener:
    """The GCS end of a vehicle's link: a UDP socket that hears it and talks back."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.peers: dict[int, tuple[str, int]] = {}
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True

    def close(self) -> None:
        self.sock.close()

    def datagrams(self, seconds: float):
        """(data, address) of every datagram heard for `seconds` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                yield self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                return

    def poll(self, seconds: float):
        for data, addr in self.datagrams(seconds):
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "BAD_DATA":
                    continue
                if m.get_srcComponent() == 1:
                    self.peers.setdefault(m.get_srcSystem(), addr)
                yield m

    def wait_for_vehicles(self, sysids: list[int], seconds: float = 60.0) -> bool:
        for _ in self.poll(seconds):
            if all(s in self.peers for s in sysids):
                return True
        return all(s in self.peers for s in sysids)

    def heartbeat_rate(self, sysid: int, sim_seconds: float = 10.0, wall_limit: float = 60.0) -> float:
        """Heartbeats per *sim* second (sim time from GLOBAL_POSITION_INT.time_boot_ms), so the
        figure does not depend on how loaded the machine is."""
        t0 = t1 = None
        beats = 0
        for m in self.poll(wall_limit):
            if m.get_srcSystem() != sysid:
                continue
            if m.get_type() == "GLOBAL_POSITION_INT":
                t0 = m.time_boot_ms if t0 is None else t0
                t1 = m.time_boot_ms
                if (t1 - t0) / 1000.0 >= sim_seconds:
                    break
            elif m.get_type() == "HEARTBEAT" and t0 is not None:
                beats += 1
        span = ((t1 or 0) - (t0 or 0)) / 1000.0
        return beats / span if span > 0 else 0.0


def crash_count(output: str) -> int:
    """Tracebacks and asyncio's "Exception in callback" reports in a process's output."""
    return len(re.findall(r"^Traceback \(most recent call last\)", output, re.M)) + \
        len(re.findall(r"^Exception in callback", output, re.M))


def fuzz(listener: Listener, targets: list[int], seed: int, n: int, pace_every: int = 50) -> dict[str, int]:
    """Send n hostile datagrams to each vehicle's link; returns the count per kind."""
    rng = random.Random(seed)
    kinds: dict[str, int] = {}
    for i in range(n):
        sysid = rng.choice(targets)
        kind, data = hostile_datagram(rng, targets)
        kinds[kind] = kinds.get(kind, 0) + 1
        try:
            listener.sock.sendto(data, listener.peers[sysid])
        except OSError:
            pass
        if i % pace_every == pace_every - 1:
            for _ in listener.poll(0.01):   # drain, and let the vehicle breathe
                pass
    return kinds


def fuzz_figures(seed: int = 1, n: int = 2000, speedup: float = 10.0) -> dict:
    """Socket-level fuzz of a separate `python -m sitl` (an ArduPilot-like plane and a
    PX4-like copter): inputs tried, crashes, and each vehicle's heartbeat rate after."""
    listener = Listener()
    proc = start_sitl(["--vehicle", "fixedwing", "--vehicle", "multirotor:px4", "--gcs",
                       f"udp:127.0.0.1:{listener.port}", "--api-port-base", "0", "--speedup", str(speedup)])
    try:
        if not listener.wait_for_vehicles([1, 2]):
            raise RuntimeError("the SITL did not start")
        kinds = fuzz(listener, [1, 2], seed, n)
        rates = {s: listener.heartbeat_rate(s) for s in (1, 2)}
        alive = proc.poll() is None
    finally:
        listener.close()
        if proc.poll() is None:
            proc.terminate()
        out, _ = proc.communicate(timeout=30)
    return {"inputs": n, "kinds": kinds, "crashes": crash_count(out) + (0 if alive else 1),
            "alive": alive, "heartbeat_rate": rates}


def bad_file_figures(files: list[Path] | None = None) -> dict:
    """Every broken mission file through `python -m planner validate`: files tried,
    tracebacks, exits other than 2, and lines not in FILE:LINE: form."""
    import os
    files = sorted(files or BROKEN.glob("*.xml"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    tracebacks = wrong_exit = unlocated = 0
    for f in files:
        proc = subprocess.run([sys.executable, "-m", "planner", "validate", str(f)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=120)
        tracebacks += "Traceback" in proc.stderr + proc.stdout
        wrong_exit += proc.returncode != 2
        lines = proc.stderr.splitlines()
        unlocated += not lines or any(not re.match(re.escape(str(f)) + r":\d+: \S", ln) for ln in lines)
    return {"files": len(files), "tracebacks": tracebacks, "wrong_exit": wrong_exit, "unlocated": unlocated}


def gcs_signer(key: bytes | None, link_id: int = 1, age_s: float = 0.0) -> mav.MAVLink:
    """A GCS encoder (255/190) signing with pymavlink's own signer (independent of
    ours), its timestamp `age_s` behind the wall clock; key None: unsigned."""
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        enc.signing.secret_key, enc.signing.sign_outgoing, enc.signing.link_id = key, True, link_id
        enc.signing.timestamp = int((time.time() - age_s - 1420070400) * 100_000)
    return enc


def signing_figures(n: int = 20, speedup: float = 10.0) -> dict:
    """Commands sent to a `--signing-key` SITL per kind, and how many it obeyed
    (a COMMAND_ACK each): unsigned, wrong key, replayed, over a minute old must
    all be 0 obeyed; correctly signed ones must all be obeyed."""
    import hashlib
    import tempfile
    passphrase = "soak-" + "".join(random.choice("abcdefghjkmnpqrstuvwxyz23456789") for _ in range(20))
    key = hashlib.sha256(passphrase.encode()).digest()
    listener = Listener()
    with tempfile.TemporaryDirectory() as tmp:
        keyfile = Path(tmp) / "fleet.key"
        keyfile.write_text(passphrase + "\n")
        proc = start_sitl(["--fixedwing", "1", "--gcs", f"udp:127.0.0.1:{listener.port}", "--api-port-base", "0",
                           "--speedup", str(speedup), "--signing-key", str(keyfile)])
        try:
            if not listener.wait_for_vehicles([1]):
                raise RuntimeError("the signing SITL did not start")

            def obeyed(frames: list[bytes]) -> int:
                for f in frames:
                    listener.sock.sendto(f, listener.peers[1])
                acks = beats = 0
                for m in listener.poll(30.0):
                    acks += m.get_type() == "COMMAND_ACK" and m.result == mav.MAV_RESULT_ACCEPTED
                    beats += m.get_type() == "HEARTBEAT"
                    if beats >= 6:
                        break
                return acks

            def set_mode(enc, mode: int, i: int) -> bytes:
                return mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, mode, i, 0, 0, 0, 0
                                                        ).pack(enc)
            good = gcs_signer(key)
            signed = [set_mode(good, 12 if i % 2 else 5, i) for i in range(n)]
            figures = {"signed_sent": n, "signed_accepted": sum(obeyed([f]) for f in signed)}
            bad = {"unsigned": [set_mode(gcs_signer(None), 11, i) for i in range(n)],
                   "wrong_key": [set_mode(gcs_signer(hashlib.sha256(b"guess%d" % i).digest()), 11, i)
                                 for i in range(n)],
                   "replayed": [signed[i % len(signed)] for i in range(n)],
                   "old_timestamp": [set_mode(gcs_signer(key, link_id=100 + i % 100, age_s=120), 11, i)
                                     for i in range(n)]}
            for kind, frames in bad.items():
                figures[f"{kind}_sent"] = len(frames)
                figures[f"{kind}_accepted"] = obeyed(frames)
        finally:
            listener.close()
            proc.terminate()
            out, _ = proc.communicate(timeout=30)
    figures["crashes"] = crash_count(out)
    figures["key_in_output"] = passphrase in out or key.hex() in out
    return figures
