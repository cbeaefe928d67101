"""Both programs bind to loopback unless told otherwise: every UDP socket the
running process holds (read from /proc, so none can hide) is on 127.0.0.1."""
from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest

from .support import free_udp_port

DEFAULT_PLANNER_PORT = 14550


def _udp_table() -> dict[int, tuple[str, int]]:
    """inode -> (local address, port) of every UDP socket on the machine."""
    table = {}
    for name in ("udp", "udp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            addr, port = fields[1].split(":")
            raw = bytes.fromhex(addr)
            if len(raw) == 4:
                host = socket.inet_ntop(socket.AF_INET, raw[::-1])
            else:   # four little-endian 32-bit words
                host = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
            table[int(fields[9])] = (host, int(port, 16))
    return table


def udp_sockets(pid: int) -> list[tuple[str, int]]:
    inodes = []
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.append(int(target[8:-1]))
    table = _udp_table()
    return sorted(table[i] for i in inodes if i in table)


def wait_for_sockets(pid: int, n: int, timeout: float = 60.0) -> list[tuple[str, int]]:
    end = time.monotonic() + timeout
    found: list = []
    while time.monotonic() < end:
        found = udp_sockets(pid)
        if len(found) >= n:
            return found
        time.sleep(0.05)
    return found


pytestmark = pytest.mark.skipif(not Path("/proc/net/udp").exists(), reason="needs Linux /proc/net/udp")


def test_sitl_binds_every_vehicle_socket_to_loopback_by_default(processes):
    proc = processes.start("-m", "sitl", "--fixedwing", "1", "--multirotor", "1",
                           "--gcs", f"udp:127.0.0.1:{free_udp_port()}", "--speedup", "5")
    lines = [proc.stdout.readline() for _ in range(2)]
    assert all(ln.startswith("sitl: sysid=") for ln in lines), lines
    socks = wait_for_sockets(proc.pid, 4)    # per vehicle: GCS link + API link (default base 14540)
    assert len(socks) == 4, socks
    assert {host for host, _ in socks} == {"127.0.0.1"}, socks
    for ln in lines:   # and it says so: gcs=127.0.0.1:P->... api=127.0.0.1:P->127.0.0.1:1454x
        assert "gcs=127.0.0.1:" in ln and "api=127.0.0.1:" in ln and "->127.0.0.1:1454" in ln, ln


def test_sitl_binds_elsewhere_only_when_told(processes):
    proc = processes.start("-m", "sitl", "--fixedwing", "1", "--gcs", f"udp:127.0.0.1:{free_udp_port()}",
                           "--api-port-base", "0", "--bind", "0.0.0.0", "--speedup", "5")
    proc.stdout.readline()
    socks = wait_for_sockets(proc.pid, 1)
    assert [h for h, _ in socks] == ["0.0.0.0"], socks


def test_planner_listens_on_loopback_by_default(processes, tmp_path):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("127.0.0.1", DEFAULT_PLANNER_PORT))
    except OSError:
        pytest.skip(f"UDP {DEFAULT_PLANNER_PORT} is held by another program on this machine: "
                    "the planner's default cannot be started here")
    finally:
        probe.close()
    proc = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--out", str(tmp_path),
                           "--fleet-timeout", "60", "--quiet")
    socks = wait_for_sockets(proc.pid, 1)
    assert socks == [("127.0.0.1", DEFAULT_PLANNER_PORT)], socks


def test_planner_binds_elsewhere_only_when_told(processes, tmp_path):
    port = free_udp_port()
    proc = processes.start("-m", "planner", "run", "missions/two-planes.xml", "--out", str(tmp_path),
                           "--connect", f"udpin:0.0.0.0:{port}", "--fleet-timeout", "60", "--quiet")
    socks = wait_for_sockets(proc.pid, 1)
    assert socks == [("0.0.0.0", port)], socks
