"""MAVLink 2 signing, both sides.

The vehicle (`python -m sitl --signing-key`) is driven by a raw socket that
signs with pymavlink's own signer (an implementation independent of ours):
unsigned, wrongly signed and replayed commands get no COMMAND_ACK and change
nothing; correctly signed ones are obeyed. The planner signs a whole mission
and ignores vehicles that do not sign with its key; the passphrase and the
key never appear in anything it prints or writes.
"""
from __future__ import annotations

import hashlib
import json
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.signing import (SigningKeyError, Signing, key_from_passphrase, load_key,
                                  to_ticks)
from planner.mission.xmlio import load_mission
from sitl.mavlink.signing import KeyFileError, Secret, VehicleSigning, read_key_file

from .robustness import Listener, gcs_signer
from .support import ROOT, Processes, free_udp_port, run_planner, start_fleet

PASSPHRASE = "correct-horse-battery-staple-7"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()
SPEEDUP = 20
LOITER, FBWA, RTL = 12, 5, 11      # ArduPlane custom modes


def set_mode(mode: int) -> mav.MAVLink_message:
    return mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, mode, 0, 0, 0, 0, 0)


# ---------------------------------------------------------------- pure parts
@pytest.fixture
def keyfile(tmp_path):
    path = tmp_path / "fleet.key"
    path.write_text(PASSPHRASE + "\n")
    return path


def test_key_file_is_a_passphrase_hashed_as_mavproxy_does(keyfile):
    assert load_key(keyfile).secret == KEY
    assert read_key_file(str(keyfile)).key == KEY
    for shown in (repr(load_key(keyfile)), str(load_key(keyfile)), repr(read_key_file(str(keyfile))),
                  repr(Signing(load_key(keyfile), time.time))):
        assert PASSPHRASE not in shown and KEY.hex() not in shown and str(keyfile) in shown


@pytest.mark.parametrize("content, fragment", [
    (b"", "empty"),
    (b"\n\n", "empty"),
    (b"two words\n", "space"),
    (b"line-one\nline-two\n", "2 lines"),
    (bytes(range(256))[128:160], "not ASCII"),
])
def test_bad_key_files_name_the_file_not_the_contents(tmp_path, content, fragment):
    path = tmp_path / "bad.key"
    path.write_bytes(content)
    with pytest.raises(SigningKeyError) as err:
        load_key(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and fragment in text
    with pytest.raises(KeyFileError) as err2:
        read_key_file(str(path))
    assert str(err2.value).startswith(f"{path}: ")
    for word in content.split():
        assert word.decode("latin-1") not in text and word.decode("latin-1") not in str(err2.value)


def test_missing_key_file(tmp_path):
    with pytest.raises(SigningKeyError, match=r"nothere\.key: cannot read"):
        load_key(tmp_path / "nothere.key")


def _parsed(frame: bytes):
    p = mav.MAVLink(None)
    p.robust_parsing = True
    return p.parse_buffer(frame)[0]


@pytest.mark.parametrize("checker", ["planner", "sitl"])
def test_verdicts_on_frames_signed_by_pymavlink(checker):
    """Both checkers: good accepted; unsigned, wrong key, replayed, over a minute
    old rejected; unsigned RADIO_STATUS accepted (ArduPilot's and MAVProxy's list)."""
    if checker == "planner":
        check = Signing(key_from_passphrase(PASSPHRASE), time.time).accept
    else:
        check = VehicleSigning(Secret(KEY, "k"), time.time).allows
    enc = gcs_signer(KEY)
    good = set_mode(LOITER).pack(enc)
    assert check(_parsed(good))
    assert not check(_parsed(good)), "a replay of an accepted frame must be rejected"
    assert check(_parsed(set_mode(FBWA).pack(enc)))
    assert not check(_parsed(set_mode(RTL).pack(gcs_signer(None))))
    assert not check(_parsed(set_mode(RTL).pack(gcs_signer(b"\x01" * 32))))
    old = gcs_signer(KEY, link_id=9, age_s=120)
    assert not check(_parsed(set_mode(RTL).pack(old))), "a new stream over a minute old"
    recent = gcs_signer(KEY, link_id=10, age_s=30)
    assert check(_parsed(set_mode(RTL).pack(recent))), "a new stream under a minute old"
    radio = mav.MAVLink_radio_status_message(200, 190, 50, 30, 20, 0, 0).pack(gcs_signer(None))
    assert check(_parsed(radio))


@pytest.mark.parametrize("checker", ["planner", "sitl"])
def test_a_forged_future_timestamp_does_not_lock_out_the_real_sender(checker):
    """The signature is checked before the stream's timestamp moves (as the
    MAVLink C library does; pymavlink's check_signature records it first)."""
    if checker == "planner":
        check = Signing(key_from_passphrase(PASSPHRASE), time.time).accept
    else:
        check = VehicleSigning(Secret(KEY, "k"), time.time).allows
    real = gcs_signer(KEY, link_id=1)
    assert check(_parsed(set_mode(LOITER).pack(real)))
    forged = gcs_signer(b"\x02" * 32, link_id=1, age_s=-3600)
    assert not check(_parsed(set_mode(RTL).pack(forged)))
    assert check(_parsed(set_mode(FBWA).pack(real)))


def test_outgoing_timestamps_increase_and_follow_the_wall_clock():
    clock = [1_800_000_000.0]
    s = Signing(key_from_passphrase(PASSPHRASE), lambda: clock[0])
    enc = mav.MAVLink(None, 255, 190)
    stamps = []
    for _ in range(3):
        s.prepare(enc)
        stamps.append(enc.signing.timestamp)
    assert stamps[0] >= to_ticks(clock[0]) and stamps == sorted(set(stamps))
    clock[0] -= 10          # the wall clock steps back: our timestamps do not
    s.prepare(enc)
    assert enc.signing.timestamp > stamps[-1]


# ---------------------------------------------------------------- a signing vehicle on the wire
class RawGcs(Listener):
    """A bare UDP socket speaking MAVLink with pymavlink, as an attacker or a GCS would."""

    def __init__(self) -> None:
        super().__init__()
        self.vehicle: tuple[str, int] | None = None
        self.keyed = mav.MAVLink(None)
        self.keyed.signing.secret_key = KEY     # pymavlink checks what the vehicle signs
        self.keyed.robust_parsing = True

    def send(self, frame: bytes, via: "RawGcs | None" = None) -> None:
        assert self.vehicle is not None
        (via or self).sock.sendto(frame, self.vehicle)

    def messages(self, seconds: float):
        """Everything heard for `seconds` (wall): (parsed without key, accepted by pymavlink with key)."""
        for data, addr in self.datagrams(seconds):
            self.vehicle = self.vehicle or addr
            plain = [m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
            keyed = [m for m in self.keyed.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
            for m in plain:
                yield m, any(k.get_type() == m.get_type() for k in keyed)

    def wait(self, pred, seconds: float = 20.0):
        for m, _ in self.messages(seconds):
            if pred(m):
                return m
        return None

    def heartbeats_after(self, frame_sender, n: int = 8, seconds: float = 30.0):
        """Send, then collect what the vehicle says over its next `n` heartbeats
        (at 1 Hz sim, a few wall tenths at this speedup: a clock that slows with the machine)."""
        frame_sender()
        seen = []
        for m, _ in self.messages(seconds):
            seen.append(m)
            if sum(1 for x in seen if x.get_type() == "HEARTBEAT") >= n:
                break
        return seen


def mode_of(seen) -> int:
    return [m.custom_mode for m in seen if m.get_type() == "HEARTBEAT"][-1]


def acks(seen) -> list[int]:
    return [m.result for m in seen if m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_DO_SET_MODE]


@pytest.fixture(scope="module")
def signing_vehicle(tmp_path_factory):
    keyfile = tmp_path_factory.mktemp("key") / "fleet.key"
    keyfile.write_text(PASSPHRASE + "\n")
    procs = Processes()
    gcs = RawGcs()
    try:
        proc = procs.start("-m", "sitl", "--fixedwing", "1", "--gcs", f"udp:127.0.0.1:{gcs.port}",
                           "--api-port-base", "0", "--speedup", "10", "--signing-key", str(keyfile))
        line = proc.stdout.readline()
        assert "signing=on" in line and PASSPHRASE not in line, line
        assert gcs.wait(lambda m: m.get_type() == "HEARTBEAT") is not None, "the vehicle is silent"
        yield gcs
    finally:
        gcs.close()
        procs.stop_all()


def test_the_vehicle_signs_everything_it_sends(signing_vehicle):
    heard = list(signing_vehicle.messages(1.0))
    assert len(heard) > 5
    assert all(ok for _, ok in heard), [m.get_type() for m, ok in heard if not ok]
    assert all(m.get_msgbuf()[2] & 1 for m, _ in heard)     # the MAVLINK_IFLAG_SIGNED bit


def test_unsigned_and_wrongly_signed_commands_are_ignored(signing_vehicle):
    gcs = signing_vehicle
    before = mode_of(gcs.heartbeats_after(lambda: None, 2))
    target = RTL if before != RTL else FBWA
    for enc in (gcs_signer(None), gcs_signer(b"\x55" * 32), gcs_signer(hashlib.sha256(b"guess").digest())):
        seen = gcs.heartbeats_after(lambda enc=enc: gcs.send(set_mode(target).pack(enc)))
        assert acks(seen) == [], "a command not signed with the key was answered"
        assert mode_of(seen) == before, "a command not signed with the key took effect"


def test_signed_commands_are_obeyed_and_replays_are_not(signing_vehicle):
    gcs = signing_vehicle
    enc = gcs_signer(KEY, link_id=3)
    loiter = set_mode(LOITER).pack(enc)
    seen = gcs.heartbeats_after(lambda: gcs.send(loiter), 4)
    assert acks(seen) == [mav.MAV_RESULT_ACCEPTED] and mode_of(seen) == LOITER
    seen = gcs.heartbeats_after(lambda: gcs.send(set_mode(FBWA).pack(enc)), 4)
    assert acks(seen) == [mav.MAV_RESULT_ACCEPTED] and mode_of(seen) == FBWA

    other = RawGcs()   # the same bytes again, from the same socket and from another one
    try:
        for via in (None, other):
            seen = gcs.heartbeats_after(lambda via=via: gcs.send(loiter, via))
            assert acks(seen) == [] and mode_of(seen) == FBWA, "a replayed command was obeyed"
    finally:
        other.close()
    stale = gcs_signer(KEY, link_id=42, age_s=120)   # correctly signed, 2 minutes old
    seen = gcs.heartbeats_after(lambda: gcs.send(set_mode(RTL).pack(stale)))
    assert acks(seen) == [] and mode_of(seen) == FBWA, "an old-timestamp command was obeyed"
    forged = gcs_signer(b"\x07" * 32, link_id=3, age_s=-3600)
    gcs.send(set_mode(RTL).pack(forged))
    seen = gcs.heartbeats_after(lambda: gcs.send(set_mode(LOITER).pack(enc)), 4)
    assert acks(seen) == [mav.MAV_RESULT_ACCEPTED] and mode_of(seen) == LOITER, \
        "a forged frame locked the real GCS out"


# ---------------------------------------------------------------- the planner, signed
def test_a_signed_planner_run_completes_and_never_shows_the_key(processes, tmp_path, keyfile):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP, "--signing-key", str(keyfile))
    out_dir = tmp_path / "out"
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", port, SPEEDUP, out_dir,
                                   "--signing-key", str(keyfile))
    assert rc == 0, out[-3000:]
    assert summary["tasks"]["zone"]["status"] == "DONE"
    secrets = [PASSPHRASE.encode(), KEY, KEY.hex().encode(), KEY.hex().upper().encode()]
    written = {p.name: p.read_bytes() for p in out_dir.iterdir()}
    assert written and out
    for name, data in [("stdout+stderr", out.encode()), *written.items()]:
        for s in secrets:
            assert s not in data, f"the signing key shows in {name}"
    # the tlog holds signed frames both ways, all valid under the key
    tlog = written["two-planes.tlog"]
    keyed = mav.MAVLink(None)
    keyed.signing.secret_key = KEY
    keyed.robust_parsing = True
    plain = mav.MAVLink(None)
    plain.robust_parsing = True
    by_src, i = {}, 0
    while i < len(tlog):
        length = tlog[i + 9] + 12 + (13 if tlog[i + 10] & 1 else 0)
        frame = tlog[i + 8:i + 8 + length]
        i += 8 + length
        m = plain.parse_buffer(frame)[0]
        ok = [x for x in keyed.parse_buffer(frame) or [] if x.get_type() != "BAD_DATA"]
        by_src.setdefault(m.get_srcSystem(), []).append(bool(frame[2] & 1) and bool(ok))
    assert set(by_src) >= {1, 2, 255} and all(all(v) for v in by_src.values())


def test_the_planner_ignores_vehicles_not_signing_with_its_key(processes, tmp_path, keyfile):
    """Aircraft 'near' (sysid 1) does not sign, 'far' (sysid 2) signs with another
    fleet's key: the planner hears neither."""
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    port = free_udp_port()
    other = tmp_path / "other.key"
    other.write_text("other-fleet-passphrase\n")
    h = mission.home
    for sysid, extra in ((1, ()), (2, ("--signing-key", str(other)))):
        processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--fixedwing", "1",
                        "--sysid-base", str(sysid), "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0",
                        "--speedup", str(SPEEDUP), *extra)
    rc, out, summary = run_planner(processes, "missions/two-planes.xml", port, SPEEDUP, tmp_path / "out",
                                   "--signing-key", str(keyfile), "--fleet-timeout", "30")
    assert rc == 1 and summary is None, out[-2000:]
    [line] = [ln for ln in out.splitlines() if "no heartbeat and position from" in ln]
    assert "near" in line and "far" in line, line
    assert PASSPHRASE not in out and "other-fleet-passphrase" not in out


def test_planner_bad_key_file_is_a_one_line_error(processes, tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_bytes(b"\xff\xfe hunter2-secret")
    proc = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--signing-key", str(bad),
                           "--connect", f"udpin:127.0.0.1:{free_udp_port()}")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and out.startswith(f"error: {bad}: ") and len(out.splitlines()) == 1, out
    assert "Traceback" not in out and "hunter2" not in out
    proc = processes.start("-m", "sitl", "--fixedwing", "1", "--signing-key", str(bad))
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and out.startswith(f"sitl: error: {bad}: ") and len(out.splitlines()) == 1, out
    assert "Traceback" not in out and "hunter2" not in out
