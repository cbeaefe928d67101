"""Connection strings as pymavlink spells them, and clear errors otherwise."""
from __future__ import annotations

import pytest

from planner.link.transport import ConnectionStringError, Endpoint, parse_connection


@pytest.mark.parametrize("url, expected", [
    ("udpin:127.0.0.1:14550", Endpoint("udpin", "127.0.0.1", 14550)),
    ("udp:0.0.0.0:14550", Endpoint("udpin", "0.0.0.0", 14550)),
    ("udpout:10.0.0.2:14555", Endpoint("udpout", "10.0.0.2", 14555)),
    ("tcp:127.0.0.1:5760", Endpoint("tcp", "127.0.0.1", 5760)),
    ("tcpin:0.0.0.0:5770", Endpoint("tcpin", "0.0.0.0", 5770)),
    ("/dev/ttyUSB0,921600", Endpoint("serial", "/dev/ttyUSB0", 921600)),
    ("/dev/ttyACM0", Endpoint("serial", "/dev/ttyACM0", 57600)),
    ("serial:/dev/ttyS1:115200", Endpoint("serial", "/dev/ttyS1", 115200)),
])
def test_parses_pymavlink_style_strings(url, expected):
    assert parse_connection(url) == expected


@pytest.mark.parametrize("url, fragment", [
    ("udpin:127.0.0.1", "expected udpin:HOST:PORT"),
    ("tcp:host:abc", "port 'abc' is not a number"),
    ("udpout:host:70000", "out of range"),
    ("/dev/ttyUSB0,fast", "baud rate 'fast'"),
    ("http://x", "unsupported"),
])
def test_bad_strings_say_what_is_wrong(url, fragment):
    with pytest.raises(ConnectionStringError) as err:
        parse_connection(url)
    assert fragment in str(err.value) and url in str(err.value)


def test_the_planner_beats_as_a_ground_station_to_every_vehicle_it_has_heard():
    """ArduPilot's and PX4's GCS failsafes start counting once they have
    heard a GCS: the planner must then keep sending its HEARTBEAT (1 Hz of
    mission time) to each vehicle, whether or not it has anything to say."""
    import asyncio
    import socket

    from planner.clock import MissionClock
    from planner.link.hub import Hub
    from planner.link.wire import MAV

    from .support import free_udp_port

    async def scenario() -> list:
        port = free_udp_port()
        hub = Hub(MissionClock(10.0))
        await hub.connect(f"udpin:127.0.0.1:{port}")
        vehicles = []
        for sysid in (7, 8):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1", 0))
            sock.setblocking(False)
            enc = MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)
            sock.sendto(enc.heartbeat_encode(MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                             0, 0, MAV.MAV_STATE_ACTIVE).pack(enc), ("127.0.0.1", port))
            vehicles.append(sock)
        await asyncio.sleep(0.6)           # 6 s of mission time
        await hub.close()
        got = []
        for sock in vehicles:
            parser = MAV.MAVLink(None)
            beats = []
            while True:
                try:
                    data = sock.recv(512)
                except BlockingIOError:
                    break
                beats += [m for m in parser.parse_buffer(data) or [] if m.get_type() == "HEARTBEAT"]
            got.append(beats)
            sock.close()
        return got

    for beats in asyncio.run(scenario()):
        assert 4 <= len(beats) <= 8, len(beats)
        assert all(b.type == MAV.MAV_TYPE_GCS and b.autopilot == MAV.MAV_AUTOPILOT_INVALID
                   and b.get_srcSystem() == 255 for b in beats)
