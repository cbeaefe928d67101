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


def listening_gcs(port: int = 0, **kw):
    """A pymavlink `udpin` link on 127.0.0.1:`port` with a 4 MB receive buffer.

    A fleet at 20x sends thousands of datagrams a second; with the default
    208 KB buffer a test process that loses the CPU for a few hundred ms on a
    loaded machine has the kernel drop what arrives meanwhile (a
    MISSION_ITEM_REACHED, an ACK), and the test fails for the machine's sake."""
    from pymavlink import mavutil
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", **kw)
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    return conn


def free_udp_ports(count: int) -> int:
    """First of `count` consecutive free UDP ports (for BASE+i port schemes)."""
    while True:
        base = free_udp_port()
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(count)]
        try:
            for i, s in enumerate(socks):
                s.bind(("127.0.0.1", base + i))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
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

    def start(self, *args: str, wrap: tuple[str, ...] = (), **kw) -> subprocess.Popen:
        """`python ARGS`, after `wrap` (e.g. `ip netns exec NS`, which execs
        python in place, so signals still reach it)."""
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen([*wrap, sys.executable, *args], cwd=ROOT, env=env,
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




def start_fleet(processes: Processes, mission, port: int | None, speedup: float, *extra: str,
                sysids: range | None = None, gcs_host: str = "127.0.0.1", wrap: tuple[str, ...] = ()):
    """`python -m sitl` with one vehicle per aircraft of `mission` (by sysid),
    at the mission's home, sending its GCS link to `gcs_host`:`port` (None: no
    GCS link). `sysids` (consecutive) picks the part of the fleet this process
    holds, for a fleet split over several SITL processes."""
    h = mission.home
    aircraft = sorted((a for a in mission.aircraft if sysids is None or a.sysid in sysids),
                      key=lambda a: a.sysid)
    first = aircraft[0].sysid
    assert [a.sysid for a in aircraft] == list(range(first, first + len(aircraft))), "sysids must be consecutive"
    fleet = [x for a in aircraft for x in ("--vehicle", a.type.value)]
    gcs = f"udp:{gcs_host}:{port}" if port is not None else "none"
    return processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", *fleet,
                           "--sysid-base", str(first), "--speedup", str(speedup), "--gcs", gcs,
                           "--api-port-base", "0", *extra, wrap=wrap)


def run_planner(processes: Processes, mission_file: str, port: int, speedup: float, out_dir,
                *extra: str, timeout: float = 240, host: str = "127.0.0.1", wrap: tuple[str, ...] = ()):
    """`python -m planner run` to completion, listening on `host`:`port` (more
    links can come in `extra` as --connect): (exit status, output, summary)."""
    import json
    planner = processes.start("-m", "planner", "run", mission_file, "--connect",
                              f"udpin:{host}:{port}", "--speedup", str(speedup),
                              "--out", str(out_dir), "--max-duration", "1500", *extra, wrap=wrap)
    out, _ = planner.communicate(timeout=timeout)
    name = Path(mission_file).stem
    summary_file = Path(out_dir) / f"{name}-run.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    return planner.returncode, out, summary


def unavailable(reason: str) -> None:
    """A tool or client a test module needs is missing: outside scripts/test
    the module skips, saying why; under scripts/test (MAVCOOP_STRICT=1, which
    installs everything) it is an error, so no test can quietly vanish from CI."""
    import pytest
    if os.environ.get("MAVCOOP_STRICT") == "1":
        pytest.fail(f"{reason} (scripts/test should have installed it)", pytrace=False)
    pytest.skip(f"{reason} (scripts/test installs it)", allow_module_level=True)


def need(module: str, version_prefix: str = ""):
    """Import a third-party client the interoperability tests drive (see
    unavailable); `version_prefix`, e.g. "4.", the major version they speak."""
    import importlib
    try:
        mod = importlib.import_module(module)
    except ImportError:
        unavailable(f"{module} is not installed")
    version = getattr(mod, "__version__", "")
    if not version.startswith(version_prefix):
        unavailable(f"needs {module} {version_prefix}x, found {version}")
    return mod


def need_program(name: str) -> str:
    """The path of a program a test drives, the venv's first (see unavailable)."""
    import shutil
    import sys
    path = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    if path is None:
        unavailable(f"{name} is not installed")
    return path


def tolerant_copy(mission_file: Path, folder: Path) -> Path:
    """The mission with a 30 s heartbeat timeout instead of its 5 s: at 20x a
    loaded machine can stall a process for the 0.25 s wall that 5 s are. For
    tests about something else than telling link loss (that is
    tests/test_link_loss_and_console.py's), so they do not fail under load."""
    text = mission_file.read_text()
    assert text.count('heartbeat_timeout="5"') == 1
    copy = folder / mission_file.name
    copy.write_text(text.replace('heartbeat_timeout="5"', 'heartbeat_timeout="30"'))
    return copy


def soak_module():
    """scripts/soak.py as a module, loaded once per process (its checks are
    used by the end-to-end tests; dataclasses look their module up in
    sys.modules, so it is registered there first)."""
    import importlib.util
    if "soak" not in sys.modules:
        spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts" / "soak.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["soak"] = module
        spec.loader.exec_module(module)
    return sys.modules["soak"]


async def read_back_mission(hub, sysid: int = 1, limit: float = 30.0) -> tuple:
    """The vehicle's mission over a read-back link; a vehicle still
    receiving a cut upload answers DENIED until its own timeout (ArduPilot
    8 s, PX4 5 s of sim time): ask again until it answers, `limit` wall s."""
    import asyncio

    from planner.link.mission_client import MissionDownload
    loop = asyncio.get_running_loop()
    end = loop.time() + limit
    while True:
        down = await hub.run(MissionDownload(sysid, 1))
        if down.ok:
            return down.items
        assert loop.time() < end, f"no read-back: {down.detail}"


async def wait_until(condition, what: str, wall: float = 30.0) -> None:
    """Poll `condition` on the running loop until it holds, `wall` s at most."""
    import asyncio
    loop = asyncio.get_running_loop()
    end = loop.time() + wall
    while not condition():
        if loop.time() > end:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.01)


async def planner_and_readback(clock, port: int, check_port: int):
    """A planner-side hub on `port` and a read-back ground station (sysid
    254) on the vehicle's lossless --out link at `check_port`, both once
    vehicle 1 is heard on each; the caller closes them."""
    from planner.link.hub import Hub
    hub, check = Hub(clock), Hub(clock, sysid=254)
    try:
        await hub.connect(f"udpin:127.0.0.1:{port}")
        await check.connect(f"udpin:127.0.0.1:{check_port}")
        await wait_until(lambda: 1 in hub.routes and 1 in check.routes, "the vehicle's heartbeat")
    except BaseException:
        await hub.close()
        await check.close()
        raise
    return hub, check
