"""The hub's own MAVLink 2 framing is pymavlink's, byte for byte, for every
message the planner sends (and fields of every kind: floats, ints, arrays,
strings, extensions, trailing zeros)."""
from __future__ import annotations

import random

from planner.link.hub import frame_v2
from planner.link.wire import MAV, MissionItem


def _messages(rng: random.Random) -> list:
    lat, lon = rng.randrange(-900000000, 900000000), rng.randrange(-1800000000, 1800000000)
    return [
        MissionItem(rng.choice([16, 17, 19, 21, 22, 189]), param1=rng.choice([0.0, 15.0, rng.random()]),
                    param3=rng.choice([0.0, 60.0]), x=lat, y=lon, z=rng.choice([0.0, 80.0, rng.random() * 300])
                    ).to_message(rng.randrange(1, 255), 1, rng.randrange(1000), rng.choice([0, 1, 2])),
        MAV.MAVLink_mission_count_message(rng.randrange(1, 255), 1, rng.randrange(2000), rng.choice([0, 2])),
        MAV.MAVLink_mission_request_list_message(rng.randrange(1, 255), 1, 0),
        MAV.MAVLink_mission_ack_message(rng.randrange(1, 255), 1, rng.choice([0, 13, 15]), 0),
        MAV.MAVLink_mission_request_int_message(rng.randrange(1, 255), 1, rng.randrange(1000), 0),
        MAV.MAVLink_command_long_message(rng.randrange(1, 255), 1, rng.choice([176, 300, 400, 511, 512]),
                                         rng.randrange(5), *(rng.choice([0.0, 1.0, rng.random()]) for _ in range(7))),
        MAV.MAVLink_command_int_message(rng.randrange(1, 255), 1, 6, 192, 0, 0, -1.0, 1.0, 60.0, 0.0,
                                        lat, lon, 80.0),
        MAV.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
        MAV.MAVLink_param_request_read_message(rng.randrange(1, 255), 1, b"BATT_CAPACITY", -1),
        MAV.MAVLink_adsb_vehicle_message(rng.randrange(1 << 24), lat, lon, 1, rng.randrange(1 << 20),
                                         rng.randrange(36000), rng.randrange(3000), rng.randrange(-500, 500),
                                         f"MAVC{rng.randrange(1000):03d}".encode(), 14, rng.randrange(3), 0x1FF, 0),
        MAV.MAVLink_collision_message(1, rng.randrange(255), 2, 2, rng.random() * 10, 5.0, 12.0),
        MAV.MAVLink_statustext_message(4, b"quit: left loitering", 0, 0),
    ]


def test_frames_are_byte_for_byte_pymavlinks():
    rng = random.Random(3)
    enc = MAV.MAVLink(None, srcSystem=255, srcComponent=190)
    for seq in range(600):
        for msg in _messages(rng):
            enc.seq = seq % 256
            ours = frame_v2(msg, seq % 256, 255, 190)
            assert ours == msg.pack(enc), msg.get_type()
            again = MAV.MAVLink(None).parse_buffer(ours)[0]
            assert again.get_type() == msg.get_type() and again.get_seq() == seq % 256


def test_a_prepared_payload_frames_as_a_fresh_pack():
    """prepare() packs a payload ahead (a mission client's next item); the
    frame is the same, whatever the sequence number it is framed with."""
    from planner.link.wire import prepare
    rng = random.Random(5)
    for seq in range(200):
        for msg in _messages(rng):
            fresh = frame_v2(msg, seq % 256, 255, 190)
            assert frame_v2(prepare(msg), seq % 256, 255, 190) == fresh
            assert frame_v2(msg, (seq + 7) % 256, 255, 190)[10:-2] == fresh[10:-2]   # the same body


def test_every_plain_message_of_the_dialect_frames_as_pymavlink_packs_it():
    """payload_v2 hands a message without arrays or strings straight to its
    struct, in wire order: the same bytes as its generated pack() for every
    such class of the dialect, fields at random within their types."""
    rng = random.Random(8)
    ranges = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767), "uint16_t": (0, 65535),
              "int32_t": (-(1 << 31), (1 << 31) - 1), "uint32_t": (0, (1 << 32) - 1),
              "int64_t": (-(1 << 63), (1 << 63) - 1), "uint64_t": (0, (1 << 64) - 1)}
    enc = MAV.MAVLink(None, srcSystem=255, srcComponent=190)
    plain = 0
    for kind in MAV.mavlink_map.values():
        if any(n != 1 for n in kind.lengths) or any(t.startswith("char") for t in kind.fieldtypes):
            continue
        plain += 1
        for _ in range(3):
            values = [rng.choice([0, rng.randint(*ranges[t])]) if t in ranges else rng.choice([0.0, rng.random()])
                      for t in kind.fieldtypes]
            msg = kind(*values)
            enc.seq = 9
            assert frame_v2(msg, 9, 255, 190) == msg.pack(enc), kind.msgname
    assert plain > 100
