"""planner.link.fastpath decodes a mission transfer's hot frames into the
very objects pymavlink's parser builds, and leaves every other datagram
(other types, signed, MAVLink 1, two frames, a bad CRC) to that parser."""
from __future__ import annotations

import math
import random

from planner.clock import MissionClock
from planner.link.fastpath import decode_single, peek_transfer
from planner.link.hub import Hub
from planner.link.wire import MAV, MissionItem

from .support import RecordingTransport


def _hot(rng: random.Random) -> list:
    """MISSION_REQUEST_INT, MISSION_ITEM_INT and MISSION_REQUEST with fields of every range,
    zeros at the end (truncated on the wire) and extensions included."""
    lat, lon = rng.randrange(-900000000, 900000000), rng.randrange(-1800000000, 1800000000)
    item = MissionItem(rng.choice([16, 17, 19, 21, 22, 189, 0]), frame=rng.choice([0, 3, 6]),
                       param1=rng.choice([0.0, 15.0, -rng.random(), math.inf]), param2=rng.random(),
                       param3=rng.choice([0.0, 60.0]), param4=rng.choice([0.0, math.nan]),
                       x=rng.choice([0, lat]), y=rng.choice([0, lon]), z=rng.choice([0.0, 80.0, rng.random() * 300]),
                       autocontinue=rng.choice([0, 1]))
    return [item.to_message(rng.randrange(0, 256), rng.randrange(0, 256), rng.randrange(65536), rng.choice([0, 1, 2])),
            MAV.MAVLink_mission_request_int_message(rng.randrange(0, 256), rng.randrange(0, 256),
                                                    rng.randrange(65536), rng.choice([0, 1, 2, 255])),
            MAV.MAVLink_mission_request_message(rng.randrange(0, 256), rng.randrange(0, 256),
                                                rng.randrange(65536), rng.choice([0, 1, 2]))]


def _same(a, b) -> None:
    assert type(a) is type(b)
    for name in a.get_fieldnames():
        va, vb = getattr(a, name), getattr(b, name)
        assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), name
    for attr in ("_signed", "_msgbuf", "_payload", "_crc"):
        assert getattr(a, attr) == getattr(b, attr), attr
    assert vars(a._header) == vars(b._header)
    assert (a.get_srcSystem(), a.get_srcComponent(), a.get_seq()) == (b.get_srcSystem(), b.get_srcComponent(),
                                                                       b.get_seq())


def test_hot_frames_decode_as_pymavlink_decodes_them():
    rng = random.Random(11)
    seen = set()
    for seq in range(400):
        enc = MAV.MAVLink(None, srcSystem=rng.randrange(1, 256), srcComponent=rng.randrange(256))
        enc.seq = seq % 256
        for msg in _hot(rng):
            frame = msg.pack(enc)
            ours = decode_single(frame)
            assert ours is not None, msg.get_type()
            _same(ours, MAV.MAVLink(None).parse_char(frame))
            seen.add((msg.get_type(), len(frame)))
    kinds = {t for t, _ in seen}
    assert len(kinds) == 3 and all(sum(t == k for t, _ in seen) >= 2 for k in kinds)   # truncated ones too


def test_everything_else_goes_to_the_parser():
    enc = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    item = MissionItem(16, x=435645000, y=14790000, z=80.0).to_message(255, 190, 3)
    good = item.pack(enc)
    assert decode_single(good) is not None
    bad_crc = good[:-1] + bytes([good[-1] ^ 1])
    other = MAV.MAVLink_mission_count_message(255, 190, 3, 0).pack(enc)
    v1 = MAV.MAVLink(None, srcSystem=1, srcComponent=1, use_native=False)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    signer = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key = bytes(32)
    signer.signing.sign_outgoing = True
    signed = item.pack(signer)
    assert signed[2] & 1
    for data in (bad_crc, other, good + good, good[:-1], signed, b"", b"\xfd"):
        assert decode_single(data) is None, data[:12]


def test_the_hub_counts_a_hot_frame_with_a_bad_crc_as_bad_and_hears_a_good_one():
    hub = Hub(MissionClock(1.0))
    heard = []
    hub.subscribe(heard.append)
    link = RecordingTransport()
    enc = MAV.MAVLink(None, srcSystem=4, srcComponent=1)
    good = MAV.MAVLink_mission_request_int_message(255, 190, 7, 0).pack(enc)
    hub._on_datagram(link, good[:-1] + bytes([good[-1] ^ 0x55]), ("127.0.0.1", 5))
    assert heard == [] and hub.bad_packets == 1
    hub._on_datagram(link, good, ("127.0.0.1", 5))
    assert [m.get_type() for m in heard] == ["MISSION_REQUEST_INT"] and heard[0].seq == 7
    assert hub.routes[4].address == ("127.0.0.1", 5)


def test_peek_reads_the_fields_the_hub_checks_before_answering_early():
    rng = random.Random(5)
    for seq in range(300):
        enc = MAV.MAVLink(None, srcSystem=rng.randrange(1, 256), srcComponent=rng.randrange(256))
        enc.seq = seq % 256
        for msg in _hot(rng):
            frame = msg.pack(enc)
            peeked = peek_transfer(frame)
            if msg.get_type() == "MISSION_REQUEST":
                assert peeked is None     # not answered early: the usual path
                continue
            m = decode_single(frame)
            assert peeked == (m.get_msgId(), m.get_srcSystem(), m.get_srcComponent(), m.seq, m.target_system,
                              m.target_component, m.mission_type)
            bad = frame[:-1] + bytes([frame[-1] ^ 1])
            assert peek_transfer(bad) is None and peek_transfer(frame + frame) is None
