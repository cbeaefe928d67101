"""Two test hosts on one machine: network namespaces joined by a veth pair,
made with iproute2 and always torn down, so a test can put the vehicles and
the planner on different hosts that only meet over a (virtual) Ethernet link."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator

SUBNET = "10.77.0"      # the air host is .1, the ground host .2 (/24), inside the namespaces only
NOT_ALLOWED = ("Operation not permitted", "Permission denied")
# iproute2's `ip`, also where a non-root PATH lacks the sbin folders
IP = shutil.which("ip") or next((p for p in ("/usr/sbin/ip", "/sbin/ip") if os.access(p, os.X_OK)), None)


class NetnsUnavailable(Exception):
    """The machine does not let us make the namespaces; `privilege` says the
    reason is a missing privilege (not root, no CAP_NET_ADMIN/CAP_SYS_ADMIN)."""

    def __init__(self, reason: str, privilege: bool) -> None:
        super().__init__(reason)
        self.privilege = privilege


@dataclass(frozen=True)
class Host:
    netns: str
    device: str    # its end of the veth pair
    address: str

    @property
    def exec(self) -> tuple[str, ...]:
        """Command prefix that runs a program on this host."""
        return (IP or "ip", "netns", "exec", self.netns)

    def counters(self) -> dict[str, int]:
        """Packets through this host's veth end: {'rx': n, 'tx': n}."""
        out = _ip("-j", "-s", "-n", self.netns, "link", "show", self.device)
        stats = json.loads(out)[0]["stats64"]
        return {"rx": stats["rx"]["packets"], "tx": stats["tx"]["packets"]}


def _ip(*args: str) -> str:
    r = subprocess.run([IP or "ip", *args], capture_output=True, text=True, timeout=20)
    if r.returncode != 0:
        reason = f"ip {' '.join(args)}: {r.stderr.strip() or f'exit {r.returncode}'}"
        raise NetnsUnavailable(reason, any(s in r.stderr for s in NOT_ALLOWED))
    return r.stdout


@contextmanager
def air_and_ground() -> Iterator[tuple[Host, Host]]:
    """(air, ground): two fresh namespaces with 10.77.0.1/24 and 10.77.0.2/24
    on the two ends of one veth pair. Names carry our pid, so parallel runs
    do not collide; everything made is removed on the way out."""
    if IP is None:
        raise NetnsUnavailable("`ip` (Debian package iproute2) is not installed", privilege=False)
    if os.geteuid() != 0:
        raise NetnsUnavailable("not root: creating network namespaces needs CAP_SYS_ADMIN", privilege=True)
    tag = f"mvc{os.getpid()}"
    air = Host(f"{tag}-air", f"{tag}a", f"{SUBNET}.1")
    ground = Host(f"{tag}-gnd", f"{tag}g", f"{SUBNET}.2")
    made: list[Host] = []
    try:
        for h in (air, ground):
            _ip("netns", "add", h.netns)
            made.append(h)
        _ip("link", "add", air.device, "type", "veth", "peer", "name", ground.device)
        for h in (air, ground):
            _ip("link", "set", h.device, "netns", h.netns)
            _ip("-n", h.netns, "addr", "add", f"{h.address}/24", "dev", h.device)
            _ip("-n", h.netns, "link", "set", h.device, "up")
            _ip("-n", h.netns, "link", "set", "lo", "up")
        yield air, ground
    finally:
        # deleting a namespace destroys the veth end inside it, and with it the pair
        for h in made:
            subprocess.run([IP, "netns", "del", h.netns], capture_output=True, timeout=20)
        subprocess.run([IP, "link", "del", air.device], capture_output=True, timeout=20)
