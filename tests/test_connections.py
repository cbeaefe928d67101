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
