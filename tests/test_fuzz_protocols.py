"""Property-based fuzzing (hypothesis) of the pure protocol state machines.

Both sides take messages and time and return messages, so hypothesis can
drive them with any sequence: the vehicle's servers (mission ArduPilot and
PX4 style, commands, parameters, modes) through `Vehicle.handle`, and the
planner's mission and command transactions. Whatever arrives, nothing
raises, everything returned can be put on the wire, nothing stalls (every
transfer ends by timeout once the input stops) and the vehicle keeps flying
finite numbers. A mission the planner's client reports ACCEPTED is, read
back from the real server, exactly the one it sent; one it reports failed
leaves the previous mission in place.
"""
from __future__ import annotations

import functools
import math
import os
import random
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.command_client import CommandResult, CommandTransaction
from planner.link.mission_client import MissionDownload, MissionUpload, TransferResult
from planner.link.wire import MissionItem
from sitl.mavlink import telemetry as T
from sitl.mavlink.mission_server import MissionServer
from sitl.mavlink.px4_mission import Px4MissionServer
from sitl.mission_item import MissionItem as StoredItem

from .robustness import FLOATS, GCS_INPUTS, VEHICLE_INPUTS, pack, random_message
from .sitl_sim import HOME, Sim
from .support import RecordingTransport

EXAMPLES = int(os.environ.get("MAVCOOP_FUZZ_EXAMPLES", "30"))
# Fixed examples by default, so the suite is repeatable; MAVCOOP_FUZZ_RANDOM=1 and a larger
# MAVCOOP_FUZZ_EXAMPLES explore further (a failure prints the example to replay).
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                derandomize=os.environ.get("MAVCOOP_FUZZ_RANDOM") != "1",
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
GCS_PEERS = [(255, 190), (255, 0), (254, 190), (1, 1)]
_PACKER = mav.MAVLink(None, srcSystem=1, srcComponent=1)


def wire(msg, src):
    """msg as it arrives: packed with src's header, parsed back (out-of-range ints fail here)."""
    parser = mav.MAVLink(None)
    return parser.parse_buffer(pack(msg, src))[0]


def sendable(messages) -> list:
    """Every message a state machine returns must pack (the real edge would raise otherwise)."""
    for m in messages:
        m.pack(_PACKER)
    return messages


# ---------------------------------------------------------------- vehicle side
@pytest.mark.parametrize("kind", ["fixedwing", "multirotor", "fixedwing:px4", "multirotor:px4"])
@FUZZ
@given(rng=st.randoms(use_true_random=False), steps=st.integers(1, 60))
def test_vehicle_survives_any_message_sequence(kind, rng, steps):
    sim = Sim([kind], step=0.5)
    v = sim.v()
    for _ in range(steps):
        if rng.random() < 0.75:
            src = rng.choice(GCS_PEERS + [(rng.randrange(256), rng.randrange(256))])
            sendable(v.handle(wire(random_message(rng, VEHICLE_INPUTS, [1]), src), sim.fleet.t))
        else:
            sim.run(rng.uniform(0.0, 1.5))
            sendable(sim.log[1])
            sim.log[1].clear()
    sim.run(12.0)        # input stops: every transfer must give up (ArduPilot 8 s, PX4 5 s), flight goes on
    assert v.missions.upload is None, "a mission upload is still open 12 s after the last message"
    k = v.ap.kin
    assert all(math.isfinite(x) for x in (k.x, k.y, k.z, k.vx, k.vy, k.vz, k.heading, k.airspeed)), k
    beats = [m for m in sendable(sim.log[1]) if m.get_type() == "HEARTBEAT"]
    if v.telemetry.interval.get(T.HEARTBEAT) is not None:     # -1 (off) is a legal request
        assert len(beats) >= 10, "heartbeats stopped"


# ---------------------------------------------------------------- planner side, alone
def _items(rng: random.Random, n: int) -> list[MissionItem]:
    """Mission items with float32-exact values (what the wire can carry), hostile ones included."""
    def f32(x: float) -> float:
        return struct.unpack("<f", struct.pack("<f", x))[0] if math.isfinite(x) and abs(x) < 3e38 else x

    def num() -> float:
        return f32(rng.choice(FLOATS) if rng.random() < 0.2 else rng.uniform(-500, 500))

    out = []
    for _ in range(n):
        hostile = rng.random() < 0.25
        cmd = rng.choice([16, 16, 16, 17, 19, 21, 22, 177, 178, 189] + ([rng.randrange(65536)] if hostile else []))
        lat = rng.randint(-0x80000000, 0x7FFFFFFF) if hostile else int((HOME[0] + rng.uniform(-0.01, 0.01)) * 1e7)
        lon = rng.randint(-0x80000000, 0x7FFFFFFF) if hostile else int((HOME[1] + rng.uniform(-0.01, 0.01)) * 1e7)
        out.append(MissionItem(cmd, rng.choice([6, 6, 3, 0, 5] + ([rng.randrange(256)] if hostile else [])),
                               0.0, num() if hostile else 0.0, 0.0, 0.0, lat, lon,
                               num() if hostile else f32(rng.uniform(20, 120)), 1))
    return out


def _vehicle_says(rng: random.Random, txn):
    src = rng.choice([(1, 1), (1, 1), (1, 1), (2, 1), (1, 0), (rng.randrange(256), rng.randrange(256))])
    return wire(random_message(rng, GCS_INPUTS, [255]), src)


@FUZZ
@given(rng=st.randoms(use_true_random=False), steps=st.integers(0, 80), n=st.integers(0, 6),
       which=st.sampled_from(["upload", "download", "command"]))
def test_planner_transactions_end_and_never_invent_success(rng, steps, n, which):
    items = _items(rng, n)
    if which == "upload":
        txn = MissionUpload(1, 1, items)
    elif which == "download":
        txn = MissionDownload(1, 1)
    else:
        txn = CommandTransaction(1, 1, rng.choice([176, 400, 22, 300, 20]), (1.0, 10.0))
    now = 0.0
    sendable(txn.start(now))
    heard = []
    for _ in range(steps):
        if txn.done:
            break
        if rng.random() < 0.8:
            msg = _vehicle_says(rng, txn)
            heard.append(msg)
            sendable(txn.handle(msg, now))
        else:
            now += rng.uniform(0.0, 2.0)
            sendable(txn.tick(now))
    for _ in range(200):              # the vehicle falls silent: the transaction must end by itself
        if txn.done:
            break
        now += 0.5
        sendable(txn.tick(now))
    assert txn.done, "a transaction never ended after its peer fell silent"
    ok_from_vehicle = [m for m in heard if m.get_srcSystem() == 1]
    if which == "upload" and txn.outcome.ok:
        assert txn.requested == set(range(len(items))) and txn.outcome.items == tuple(items)
        assert any(m.get_type() == "MISSION_ACK" and m.type == 0 for m in ok_from_vehicle)
    if which == "download" and txn.outcome.ok:
        sent = {}
        for m in ok_from_vehicle:
            if m.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and m.mission_type == 0:
                sent.setdefault(m.seq, []).append(MissionItem.from_message(m).command)
        assert all(it.command in sent.get(i, []) for i, it in enumerate(txn.outcome.items))
    if which == "command" and txn.outcome.ok:
        assert any(m.get_type() == "COMMAND_ACK" and m.command == txn.command and m.result == 0
                   for m in ok_from_vehicle)
    if txn.outcome is not None and which == "command" and not txn.outcome.ok:
        assert txn.outcome.result in CommandResult


# ---------------------------------------------------------------- both sides together
def _exchange(server, txn, rng: random.Random, noise: float, now: float = 0.0):
    """Run a planner transaction against a vehicle server in memory, other GCSs
    chattering at the server; returns (time, ACKs the server gave other peers)."""
    to_server = [wire(m, (255, 190)) for m in txn.start(now)]
    others_accepted = 0
    for _ in range(5000):
        if txn.done:
            break
        if rng.random() < noise:
            peer = rng.choice([(254, 190), (255, 0), (200, 1)])
            for r in sendable(server.handle(wire(random_message(rng, VEHICLE_INPUTS[3:13], [1]), peer), now)):
                if r.get_type() == "MISSION_ACK" and r.type == 0 and (r.target_system, r.target_component) == peer:
                    others_accepted += 1
        replies = []
        for m in to_server:
            replies += [wire(r, (1, 1)) for r in sendable(server.handle(m, now))]
        to_server = []
        for r in replies:
            if r.target_system == 255 and r.target_component == 190:
                to_server += [wire(m, (255, 190)) for m in sendable(txn.handle(r, now))]
        now += 0.05
        to_server += [wire(m, (255, 190)) for m in sendable(txn.tick(now))]
        for r in sendable(server.tick(now)):
            if r.target_system == 255 and r.target_component == 190:
                to_server += [wire(m, (255, 190)) for m in sendable(txn.handle(wire(r, (1, 1)), now))]
    assert txn.done
    return now, others_accepted


def _bits(items) -> list[tuple]:
    """Field-by-field, floats by their bits (NaN == NaN)."""
    return [(it.command, it.frame, *(struct.pack("<f", p) for p in (it.param1, it.param2, it.param3, it.param4)),
             it.x, it.y, struct.pack("<f", it.z), it.autocontinue) for it in items]


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
@FUZZ
@given(rng=st.randoms(use_true_random=False), n=st.integers(1, 8), noise=st.sampled_from([0.0, 0.3, 0.7]))
def test_an_accepted_upload_is_exactly_what_was_sent_and_a_failed_one_changes_nothing(personality, rng, n, noise):
    home = StoredItem(0, 0, 16, 0, 1, 0, 0, 0, 0, int(HOME[0] * 1e7), int(HOME[1] * 1e7), HOME[2])
    server = MissionServer(1, lambda: home) if personality == "ardupilot" else Px4MissionServer(1, lambda: home)
    first = 1 if personality == "ardupilot" else 0

    def download(now):
        d = MissionDownload(1, 1)
        _exchange(server, d, rng, 0.0, now)
        assert d.outcome.ok, d.outcome
        return list(d.outcome.items)[first:]

    previous = _items(random.Random(0), 3)
    setup = MissionUpload(1, 1, ([MissionItem(16, 0, x=home.x, y=home.y, z=HOME[2])] if first else []) + previous)
    now, _ = _exchange(server, setup, rng, 0.0)
    assert setup.outcome.ok and _bits(download(now)) == _bits(previous)

    items = _items(rng, n)
    sent = ([MissionItem(16, 0, x=home.x, y=home.y, z=HOME[2])] if first else []) + items
    upload = MissionUpload(1, 1, sent)
    now, others = _exchange(server, upload, rng, noise, now + 1.0)
    now += 60.0
    server.tick(now)            # let any transfer another GCS left open time out
    if upload.outcome.ok:
        assert _bits(download(now)) == _bits(items), "ACCEPTED, yet the vehicle holds another mission"
    elif not others:
        assert upload.outcome.result in (TransferResult.REJECTED, TransferResult.TIMEOUT)
        assert _bits(download(now)) == _bits(previous), f"failed ({upload.outcome.detail}) but the mission changed"


# ---------------------------------------------------------------- the planner's receive path
@functools.lru_cache(maxsize=1)
def _two_planes(root):
    from planner.mission.xmlio import load_mission
    return load_mission(root / "missions" / "two-planes.xml")


@FUZZ
@given(rng=st.randoms(use_true_random=False), n=st.integers(1, 120))
def test_planner_receive_path_survives_any_datagram(rng, n):
    """Hub._on_datagram with the mission controller's telemetry listening and
    transactions in flight: datagrams of every hostile kind, also claiming to
    come from the mission's own vehicles (the wire cannot tell them apart
    without signing), never raise and the transactions still end."""
    import asyncio

    from planner.clock import MissionClock
    from planner.link.hub import Hub
    from planner.runtime.controller import MissionController
    from planner.runtime.timeline import Timeline

    from .robustness import hostile_datagram
    from .support import ROOT

    loop = asyncio.new_event_loop()
    try:
        clock = MissionClock(1.0)
        hub = Hub(clock)
        controller = MissionController(_two_planes(ROOT), hub, clock, Timeline())
        for ac in controller.state.aircraft.values():
            ac.launched = True
        transport = RecordingTransport()
        txns = [MissionUpload(1, 1, _items(rng, 3)), CommandTransaction(2, 1, 176, (1.0, 10.0))]
        for txn in txns:
            hub._track(txn, loop.create_future())
            txn.start(0.0)
        sources = [(1, 1), (2, 1), (1, 0), (255, 190), (rng.randrange(256), rng.randrange(256))]
        for _ in range(n):
            _, data = hostile_datagram(rng, [255], GCS_INPUTS, sources)
            hub._on_datagram(transport, data, ("127.0.0.1", rng.choice([14550, 14551])))
        for t in range(1, 100):
            for txn in txns:
                txn.tick(clock.now() + t)
        assert all(txn.done for txn in txns)
    finally:
        loop.close()


@pytest.mark.parametrize("side", ["sitl", "planner"])
def test_a_forged_length_byte_does_not_swallow_the_commands_that_follow(side):
    """A frame header claiming 255 payload bytes plus a signature makes a stream
    parser wait for 280 bytes: the next real datagrams would fill it and be lost
    (found by the socket fuzzer: a mission upload timed out after the fuzz). A
    datagram that parses on its own wins; a frame split across datagrams still
    parses."""
    from planner.clock import MissionClock
    from planner.link.hub import Hub
    from sitl.mavlink.endpoint import _parse, _parser

    cmd = pack(mav.MAVLink_command_long_message(1, 1, 176, 0, 1, 12, 0, 0, 0, 0, 0))
    forged = bytes([0xFD, 0xFF, 0x01, 0, 0, 255, 190, 76, 0, 0]) + b"\x00" * 20
    if side == "sitl":
        entry = [_parser(), None]
        parse = lambda data: _parse(entry, data)   # noqa: E731
    else:
        hub = Hub(MissionClock(1.0))
        link = RecordingTransport()
        parse = lambda data: hub._parse(link, ("127.0.0.1", 1), data)   # noqa: E731
    assert [m.get_type() for m in parse(forged)] == []
    assert [m.get_type() for m in parse(cmd)] == ["COMMAND_LONG"]
    assert parse(cmd[:7]) == [] and [m.get_type() for m in parse(cmd[7:])] == ["COMMAND_LONG"]
