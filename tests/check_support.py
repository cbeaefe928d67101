"""Helpers for the end-to-end tests of `python -m planner check`: the SITL and
the checker as separate processes over real UDP, and the planner's own
mission clients to set up and inspect the vehicle from the test."""
from __future__ import annotations

import asyncio
import json
import subprocess
from pathlib import Path

from planner.clock import MissionClock
from planner.link.hub import Hub

from .support import Processes, free_udp_port


def start_sitl(processes: Processes, speedup: float, *args: str) -> tuple[subprocess.Popen, int]:
    """`python -m sitl ARGS` sending to a fresh port; returns once it is up."""
    port = free_udp_port()
    proc = processes.start("-m", "sitl", "--speedup", str(speedup), "--gcs", f"udp:127.0.0.1:{port}",
                           "--api-port-base", "0", *args, stderr=subprocess.DEVNULL)
    line = proc.stdout.readline()
    assert line.startswith("sitl: sysid="), line
    return proc, port


def start_check(processes: Processes, port: int, speedup: float, json_file: Path, *args: str):
    return processes.start("-m", "planner", "check", f"udpin:127.0.0.1:{port}", "--speedup", str(speedup),
                           "--json", str(json_file), *args, stderr=subprocess.PIPE)


def finish(proc: subprocess.Popen, json_file: Path, timeout: float = 180) -> tuple[int, str, str, dict]:
    out, err = proc.communicate(timeout=timeout)
    report = json.loads(json_file.read_text()) if json_file.exists() else {}
    return proc.returncode, out, err, report


def statuses(report: dict) -> dict[str, str]:
    return {c["name"]: c["status"] for c in report["checks"]}


def transfer(port: int, speedup: float, txn, sysid: int = 1, timeout: float = 20.0):
    """Run one planner protocol transaction against the vehicle, from the test."""
    async def go():
        hub = Hub(MissionClock(speedup))
        await hub.connect(f"udpin:127.0.0.1:{port}")
        try:
            loop = asyncio.get_running_loop()
            deadline = loop.time() + timeout
            while sysid not in hub.routes:
                assert loop.time() < deadline, "no vehicle heard"
                await asyncio.sleep(0.02)
            return await asyncio.wait_for(hub.run(txn), timeout)
        finally:
            await hub.close()
    return asyncio.run(go())


def wp(lat: float, lon: float, alt: float, command: int = 16):
    from planner.link.wire import MissionItem
    return MissionItem(command=command, x=round(lat * 1e7), y=round(lon * 1e7), z=alt)

