"""Test support: free UDP ports and child processes that are always cleaned up."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class RecordingTransport:
    """A planner link Transport that keeps what the hub sends, for hub tests without sockets."""

    name = "recording"

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def send(self, data: bytes, address) -> None:
        self.sent.append(data)

    def close(self) -> None:
        pass


class Processes:
    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, *args: str, **kw) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env,
                                stdout=kw.pop("stdout", subprocess.PIPE),
                                stderr=kw.pop("stderr", subprocess.STDOUT), text=True, **kw)
        self.procs.append(proc)
        return proc

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()




def start_fleet(processes: Processes, mission, port: int, speedup: float, *extra: str):
    """`python -m sitl` with one vehicle per aircraft of `mission` (by sysid),
    at the mission's home, sending its GCS link to 127.0.0.1:`port`."""
    h = mission.home
    fleet = [x for a in sorted(mission.aircraft, key=lambda a: a.sysid)
             for x in ("--vehicle", a.type.value)]
    return processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", *fleet,
                           "--speedup", str(speedup), "--gcs", f"udp:127.0.0.1:{port}",
                           "--api-port-base", "0", *extra)


def run_planner(processes: Processes, mission_file: str, port: int, speedup: float, out_dir,
                *extra: str, timeout: float = 240):
    """`python -m planner run` to completion: (exit status, output, summary)."""
    import json
    planner = processes.start("-m", "planner", "run", mission_file, "--connect",
                              f"udpin:127.0.0.1:{port}", "--speedup", str(speedup),
                              "--out", str(out_dir), "--max-duration", "1500", *extra)
    out, _ = planner.communicate(timeout=timeout)
    name = Path(mission_file).stem
    summary_file = Path(out_dir) / f"{name}-run.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    return planner.returncode, out, summary


def need(module: str):
    """Import a third-party client the interoperability tests drive. Outside
    scripts/test a missing one skips with its name; under scripts/test
    (MAVCOOP_STRICT=1, which installs them all) it is an error, so no
    interop test can quietly vanish from CI."""
    import importlib

    import pytest
    try:
        return importlib.import_module(module)
    except ImportError:
        if os.environ.get("MAVCOOP_STRICT") == "1":
            raise
        pytest.skip(f"{module} is not installed (scripts/test installs it)", allow_module_level=True)
