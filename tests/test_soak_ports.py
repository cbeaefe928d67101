"""The soak's ports cannot be taken by anyone between the moment the driver
picks one and the moment the process it is for binds it, and two drivers
(two --jobs) never pick the same one.

Before: the driver bound port 0, closed the socket and passed the number
on; the planner bound it seconds later, and in between the kernel was free
to hand the number to the other scenario's vehicle, read-back or proxy
sockets (all port-0 binds): the suspected cross-talk of soak seed 100055."""
from __future__ import annotations

import multiprocessing
import os
import socket
import sys

from .support import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import soak_ports  # noqa: E402


def _ports(n: int, out) -> None:
    out.put([soak_ports.take_port() for _ in range(n)])


def test_ports_are_outside_the_range_port_0_binds_draw_from():
    low, high = soak_ports.ephemeral_range()
    ports = [soak_ports.take_port() for _ in range(20)]
    assert len(set(ports)) == 20
    assert all(not low <= p <= high for p in ports), (ports, low, high)
    # and so a crowd of port-0 sockets (another scenario's vehicles) cannot land on one
    crowd = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(300)]
    try:
        for s in crowd:
            s.bind(("127.0.0.1", 0))
        assert not {s.getsockname()[1] for s in crowd} & set(ports)
    finally:
        for s in crowd:
            s.close()


def test_two_drivers_never_hand_out_the_same_port():
    ctx = multiprocessing.get_context("fork")     # as the soak's process pool
    soak_ports.take_port()                        # the parent holds a block of its own
    out = ctx.Queue()
    workers = [ctx.Process(target=_ports, args=(soak_ports.BLOCK, out)) for _ in range(2)]
    for w in workers:
        w.start()
    a, b = out.get(timeout=60), out.get(timeout=60)
    for w in workers:
        w.join(timeout=60)
    assert not set(a) & set(b), sorted(set(a) & set(b))[:5]
    parent = soak_ports._mine[os.getpid()].first
    assert all(not parent <= p < parent + soak_ports.BLOCK for p in a + b)


def test_a_port_something_else_holds_is_skipped():
    block = soak_ports.PortBlock()
    first = block.take()
    squatter = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        squatter.bind(("127.0.0.1", first + 1))     # the next in turn
        second = block.take()
        assert second not in (first, first + 1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", second))           # really free
    finally:
        squatter.close()
