"""Ports the soak hands to the processes it starts, which no other socket
can take in the meantime.

A port found by binding port 0 and closing it is free only until someone
else binds port 0: the kernel may give the very same number to another
scenario's vehicle, read-back or proxy socket before the planner (started
seconds later) binds it, and two scenarios then share a port. So the soak
takes its ports from below the kernel's ephemeral range (which port-0 binds
never leave), in blocks of BLOCK, one block per driver process: a driver
claims the first block whose first port it can bind, and holds that socket
for as long as it lives, so two drivers (two --jobs, or two soaks on one
machine) never hand out the same port either."""
from __future__ import annotations

import os
import socket
from pathlib import Path

BASE = 20000     # above the PX4 and ArduPilot conventions (14540.., 14550, 5760)
BLOCK = 400      # ports per driver process: one lock, the rest handed out in turn
EPHEMERAL_FILE = Path("/proc/sys/net/ipv4/ip_local_port_range")


def ephemeral_range() -> tuple[int, int]:
    """The kernel's range for port-0 binds (Linux's default when unreadable)."""
    try:
        low, high = EPHEMERAL_FILE.read_text().split()
        return int(low), int(high)
    except (OSError, ValueError):
        return 32768, 60999


def blocks_available() -> int:
    """How many driver blocks fit between BASE and the ephemeral range."""
    return max(0, (ephemeral_range()[0] - BASE) // BLOCK)


class PortBlock:
    """This process's block of ports; handed out in turn, each checked free."""

    def __init__(self) -> None:
        self.first = 0
        self._lock: socket.socket | None = None
        self._next = 0

    def _claim(self) -> None:
        for slot in range(blocks_available()):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind(("127.0.0.1", BASE + slot * BLOCK))
            except OSError:
                s.close()
                continue
            self._lock, self.first, self._next = s, BASE + slot * BLOCK, 1
            return
        raise RuntimeError(f"no free block of {BLOCK} UDP ports between {BASE} and "
                           f"{ephemeral_range()[0]} (the kernel's ephemeral range)")

    def take(self) -> int:
        """A port of this block that nothing is bound to now, and that
        nothing but the process it is given to will bind."""
        if self._lock is None:
            self._claim()
        for _ in range(BLOCK - 1):
            port = self.first + self._next
            self._next = self._next % (BLOCK - 1) + 1
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    continue          # something outside the soak holds it
            return port
        raise RuntimeError(f"every port of the block at {self.first} is in use")


_mine: dict[int, PortBlock] = {}


def take_port() -> int:
    """A port for a child process of this driver. Per process id: a forked
    worker claims its own block, never its parent's."""
    return _mine.setdefault(os.getpid(), PortBlock()).take()
