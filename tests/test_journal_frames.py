"""The journal's hand-packed TUNNEL frames are the ones pymavlink packs."""
from __future__ import annotations

import random

from planner.link.wire import GCS_COMPID, GCS_SYSID, MAV
from planner.report.journal import PAYLOAD_TYPE, JournalReader, JournalWriter, tunnel_frame


def test_tunnel_frames_are_byte_for_byte_pymavlinks():
    rng = random.Random(7)
    enc = MAV.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
    payloads = [b"", b"\0", b"\0\0\0", bytes(128), b"x" * 128, b"ab\0\0"]
    payloads += [bytes(rng.randrange(256) if rng.random() < 0.7 else 0 for _ in range(rng.randrange(129)))
                 for _ in range(300)]
    for seq, payload in enumerate(payloads):
        enc.seq = seq % 256
        msg = MAV.MAVLink_tunnel_message(GCS_SYSID, GCS_COMPID, PAYLOAD_TYPE, len(payload),
                                         list(payload.ljust(128, b"\0")))
        assert tunnel_frame(seq % 256, payload) == msg.pack(enc), payload


def test_journal_documents_read_back_through_pymavlink():
    frames: list[bytes] = []
    writer = JournalWriter(frames.append)
    docs = [{"kind": "event", "t": 1.5, "text": "x" * n} for n in (0, 10, 300, 3000)]
    for d in docs:
        writer.record(d.pop("kind"), **d)
    parser, reader = MAV.MAVLink(None), JournalReader()
    got = [doc for m in parser.parse_buffer(b"".join(frames)) if (doc := reader.feed(m)) is not None]
    assert got == [{"kind": "event", **d} for d in docs]


def test_short_documents_go_raw_and_compressed_ones_still_read():
    """A timeline event is written as plain JSON (compressing it cost more
    than the rest of its record); a long document is compressed; and a log
    written when every document was compressed still reads."""
    import json
    import zlib

    from planner.report.journal import CHUNK, RAW_UP_TO

    frames: list[bytes] = []
    writer = JournalWriter(frames.append)
    writer.record("event", t=2.0, text="short")
    writer.record("start", mission_xml="<mission/>" * 200)
    payloads = [bytes(m.payload[6:m.payload_length]) for m in MAV.MAVLink(None).parse_buffer(b"".join(frames))]
    assert payloads[0].startswith(b'{"kind": "event"')
    assert len(b"".join(payloads[1:])) < RAW_UP_TO and not payloads[1].startswith(b"{")
    old = zlib.compress(json.dumps({"kind": "event", "t": 1.0}).encode())   # before: always compressed
    reader = JournalReader()
    msg = MAV.MAVLink(None).parse_buffer(tunnel_frame(0, b"\x09\x00\x00\x00\x01\x00" + old))[0]
    assert len(old) <= CHUNK and reader.feed(msg) == {"kind": "event", "t": 1.0}
