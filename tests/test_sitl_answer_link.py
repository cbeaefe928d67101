"""`python -m sitl` sends an answer on the link its request came in on
first (ArduPilot answers on that channel alone; the SITL also copies it to
its other links), so a client on the API link does not wait behind a send to
the GCS port. Real UDP; the kernel's receive timestamps give the order."""
from __future__ import annotations

import os
import re
import select
import socket
import struct
import subprocess
import sys
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


def _socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    return s


def _mission_count_at(sock: socket.socket, parser: mav.MAVLink, deadline: float) -> int:
    """Kernel receive time (ns) of the next MISSION_COUNT on `sock`."""
    while time.monotonic() < deadline:
        if not select.select([sock], [], [], 0.2)[0]:
            continue
        data, anc, _, _ = sock.recvmsg(2048, 64)
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "MISSION_COUNT":
                level, kind, raw = anc[0]
                assert (level, kind) == (socket.SOL_SOCKET, SO_TIMESTAMPNS)
                sec, nsec = struct.unpack("qq", raw[:16])
                return sec * 10**9 + nsec
    raise AssertionError("no MISSION_COUNT")


def test_the_requesting_link_gets_the_answer_first():
    gcs, api = _socket(), _socket()
    proc = subprocess.Popen([sys.executable, "-m", "sitl", "--vehicle", "fixedwing", "--home", "43.5645,1.4790,150",
                             "--gcs", f"udp:127.0.0.1:{gcs.getsockname()[1]}",
                             "--api-port-base", str(api.getsockname()[1])],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        found = {name: (host, int(port)) for name, host, port in re.findall(r"(gcs|api)=([\d.]+):(\d+)", line)}
        assert set(found) == {"gcs", "api"}, line
        enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        parsers = {"gcs": mav.MAVLink(None), "api": mav.MAVLink(None)}
        socks = {"gcs": gcs, "api": api}
        firsts = []
        for asker in ("api", "gcs") * 5:
            other = "gcs" if asker == "api" else "api"
            socks[asker].sendto(mav.MAVLink_mission_request_list_message(1, 1, 0).pack(enc), found[asker])
            deadline = time.monotonic() + 10
            mine = _mission_count_at(socks[asker], parsers[asker], deadline)
            theirs = _mission_count_at(socks[other], parsers[other], deadline)
            firsts.append((asker, mine < theirs))
        assert firsts == [(a, True) for a in ("api", "gcs") * 5]
    finally:
        proc.terminate()
        proc.wait(10)
        gcs.close()
        api.close()
