"""The planner's benchmark (issue #7): the paper's four phases, mission
transfer against MAVSDK and the loopback round-trip limit, replanning
latency, and cost against fleet size. Real processes over UDP on loopback.

Prints one table (and the machine), writes it as JSON (default
out/bench.json) and a growth plot (out/bench-growth.png).

  * phases: `python -m planner run missions/paper.xml --event 170:kill:red`
    against `python -m sitl`, RUNS times; medians of the planner's own phase
    timers (compute, and wall including the MAVLink exchanges).
  * decision: the paper's starting decision in this process
    (scripts/bench_decision): its instructions, and its CPU back to back
    and after a pause beside a yardstick of the machine's cold penalty.
  * replanning: from the same runs' .tlog (stamped unix_start + mission time,
    so wall = mission time / speedup): red's first message saying it fails
    -> the planner declares it DEAD -> first message to the replacement ->
    its MISSION_ACK ACCEPTED.
  * transfer: one SITL vehicle; the planner's MissionUpload/MissionDownload
    and MAVSDK's MissionRaw upload/download of 10, 100 and 1000 items, in the
    same run; the round trip (PARAM_REQUEST_READ -> PARAM_VALUE) measured
    beside them gives the floor, items x RTT.
  * scale: N aircraft (half fixed wings, half multirotors) with 3N tasks at
    1x for a fixed window: planner CPU per second, SITL CPU per vehicle,
    messages per second, each process's memory, TCAS cycles late, and the
    GLOBAL_POSITION_INT period each vehicle kept at the planner.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import bench_decision  # noqa: E402
from bench_sitl import cpu_seconds, machine, rss_kb  # noqa: E402

PHASE_AIM_COMPUTE_MS, PHASE_AIM_WALL_MS, REPLAN_AIM_MS = 1.0, 50.0, 50.0
GPI_PERIOD = 0.25          # the SITL's GLOBAL_POSITION_INT period (4 Hz)


def free_udp_port() -> int:
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(*args: str, log: Path | None = None) -> subprocess.Popen:
    """`python ARGS`; output to `log` when given: a pipe nobody reads until
    the end fills (64 KB) and then blocks the process on its next print."""
    out = open(log, "w") if log is not None else subprocess.PIPE
    try:
        return subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=out,
                                stderr=subprocess.STDOUT, text=True)
    finally:
        if log is not None:
            out.close()


def stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def sitl_for(mission, port: int, speedup: float, *extra: str, log: Path | None = None) -> subprocess.Popen:
    h = mission.home
    fleet = [x for a in sorted(mission.aircraft, key=lambda a: a.sysid) for x in ("--vehicle", a.type.value)]
    return start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", *fleet, "--speedup", str(speedup),
                 "--gcs", f"udp:127.0.0.1:{port}", "--api-port-base", "0", *extra,
                 log=log if log is not None else Path(os.devnull))


# ---------------------------------------------------------------------- phases + replanning
def tlog_messages(path: Path):
    from planner.link.tlog import read_tlog    # record by record: see its docstring
    for _, m in read_tlog(path):
        yield m


def replan_latency(run_dir: Path, summary: dict, dead: str, sysids: dict[str, int]) -> dict:
    """Wall ms from the dying vehicle's first failing report to the planner's
    DEAD, the replacement's first command and its mission accepted."""
    from planner.link.wire import MAV
    t0, speedup = summary["unix_start"], summary["speedup"]
    died = next(e["time"] for e in summary["timeline"]
                if e["kind"] == "status" and e["subject"] == dead and "-> DEAD" in e["text"])
    taker = next(e["subject"] for e in summary["timeline"] if e["kind"] == "takeover" and e["time"] >= died)
    victim, backup = sysids[dead], sysids[taker]
    failing = first_cmd = accepted = None
    for m in tlog_messages(run_dir / f"{summary['mission']}.tlog"):
        t = m._timestamp - t0
        kind = m.get_type()
        src = m.get_srcSystem()
        if failing is None and src == victim and t > died - 5:
            if (kind == "BATTERY_STATUS" and m.charge_state >= MAV.MAV_BATTERY_CHARGE_STATE_CRITICAL) or (
                    kind == "SYS_STATUS" and m.battery_remaining == 0) or (
                    kind == "HEARTBEAT" and m.system_status >= MAV.MAV_STATE_CRITICAL):
                failing = t
        if failing is not None and first_cmd is None and src == 255 and t >= died \
                and getattr(m, "target_system", None) == backup:
            first_cmd = t
        if first_cmd is not None and src == backup and kind == "MISSION_ACK" and m.type == 0:
            accepted = t
            break
    ms = lambda a, b: (b - a) / speedup * 1e3 if a is not None and b is not None else float("nan")  # noqa: E731
    return {"failing_to_dead_ms": ms(failing, died), "dead_to_first_command_ms": ms(died, first_cmd),
            "dead_to_accepted_ms": ms(died, accepted), "replacement": taker}


def bench_phases(runs: int, speedup: float) -> dict:
    from planner.mission.xmlio import load_mission
    mission = load_mission(ROOT / "missions" / "paper.xml")
    sysids = {a.name: a.sysid for a in mission.aircraft}
    per_phase: dict[str, dict[str, list[float]]] = {}
    replans = []
    for i in range(runs):
        port = free_udp_port()
        sitl = sitl_for(mission, port, speedup)
        with tempfile.TemporaryDirectory() as out:
            planner = start("-m", "planner", "run", "missions/paper.xml", "--connect",
                            f"udpin:127.0.0.1:{port}", "--speedup", str(speedup), "--out", out,
                            "--event", "170:kill:red", "--max-duration", "1500")
            try:
                planner.communicate(timeout=600)
            finally:
                stop(planner, sitl)
            summary = json.loads((Path(out) / "paper-run.json").read_text())
            for name, s in summary["phases"].items():
                d = per_phase.setdefault(name, {"compute_ms": [], "wall_ms": [], "record_ms": [],
                                                "paper_ms": s["paper_ms"]})
                if s["count"]:
                    d["compute_ms"].append(s["compute_ms"])
                    d["wall_ms"].append(s["wall_ms"])
                    d["record_ms"].append(s.get("record_ms", float("nan")))
            replans.append(replan_latency(Path(out), summary, "red", sysids))
        print(f"  phases: run {i + 1}/{runs} done", file=sys.stderr, flush=True)
    phases = {name: {"compute_ms": statistics.median(d["compute_ms"]), "wall_ms": statistics.median(d["wall_ms"]),
                     "record_ms": statistics.median(d["record_ms"]),
                     "paper_ms": d["paper_ms"], "runs": len(d["compute_ms"])}
              for name, d in per_phase.items() if d["compute_ms"]}
    keys = ("failing_to_dead_ms", "dead_to_first_command_ms", "dead_to_accepted_ms")
    replan = {k: statistics.median(r[k] for r in replans) for k in keys}
    replan["runs"] = len(replans)
    return {"phases": phases, "replanning": replan, "speedup": speedup}


# ---------------------------------------------------------------------- mission transfer
def waypoints(n: int, home_e7: tuple[int, int]) -> list:
    from planner.link.wire import MAV, MissionItem
    lat, lon = home_e7
    home = MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL, x=lat, y=lon, z=150.0)
    return [home] + [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=lat + 100 * (i % 50), y=lon + 100 * (i // 50),
                                 z=50.0 + i % 7) for i in range(n - 1)]


TURNS = 4   # turns of each transfer client (bench_transfer)


async def _heard(hub) -> None:
    heard = asyncio.get_running_loop().create_future()
    hub.subscribe(lambda m: m.get_type() == "HEARTBEAT" and not heard.done() and heard.set_result(True))
    await asyncio.wait_for(heard, 30)


async def _ours(port: int, sizes: list[int], repeats: int) -> dict:
    """The planner's own clients: loopback round trip, then transfers."""
    from planner.clock import MissionClock
    from planner.link.hub import Hub
    from planner.link.mission_client import MissionDownload, MissionUpload
    from planner.link.wire import MAV

    hub = Hub(MissionClock(1.0))
    await hub.connect(f"udpin:127.0.0.1:{port}")
    await _heard(hub)
    answered: list[asyncio.Future] = []
    hub.subscribe(lambda m: m.get_type() == "PARAM_VALUE" and answered and not answered[0].done()
                  and answered[0].set_result(time.perf_counter()))
    rtts = []
    for _ in range(200):
        answered[:] = [asyncio.get_running_loop().create_future()]
        t0 = time.perf_counter()
        hub.send(1, MAV.MAVLink_param_request_read_message(1, 1, b"BATT_CAPACITY", -1))
        try:
            rtts.append(await asyncio.wait_for(answered[0], 1.0) - t0)
        except asyncio.TimeoutError:
            pass
    rows = {}
    for n in sizes:
        items = waypoints(n, (435645000, 14790000))
        up, down = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            done = await hub.run(MissionUpload(1, 1, items))
            up.append(time.perf_counter() - t0)
            assert done.ok, done
            t0 = time.perf_counter()
            got = await hub.run(MissionDownload(1, 1))
            down.append(time.perf_counter() - t0)
            assert got.ok and list(got.items) == items, got
        rows[n] = {"upload": up, "download": down}
    await hub.close()
    return {"rtt": rtts, "sizes": rows}


async def _mavsdk(port: int, sizes: list[int], repeats: int) -> dict:
    """MAVSDK's MissionRaw against the same vehicle (its API link)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw import MissionItem as SdkItem
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    raw = MissionRawAsync(await sdk.first_autopilot(timeout_s=20.0))
    rows = {}
    for n in sizes:
        items = [SdkItem(seq=i, frame=it.frame, command=it.command, current=int(i == 0), autocontinue=1,
                         param1=0.0, param2=0.0, param3=0.0, param4=0.0, x=it.x, y=it.y, z=it.z,
                         mission_type=0) for i, it in enumerate(waypoints(n, (435645000, 14790000)))]
        up, down = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            await raw.upload_mission(items)
            up.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            got = await raw.download_mission()
            down.append(time.perf_counter() - t0)
            assert len(got) == n, (len(got), n)
        rows[n] = {"upload": up, "download": down}
    return {"sizes": rows}


def worker(kind: str, port: int, sizes: list[int], repeats: int) -> None:
    """One client in a process of its own (MAVSDK's threads would otherwise
    share our interpreter's GIL and slow the planner's client down)."""
    from planner.runtime import event_loop
    # ours on the loop the planner runs on; MAVSDK's asyncio wrapper on asyncio's
    run = event_loop.run if kind == "ours" else asyncio.run
    result = run((_ours if kind == "ours" else _mavsdk)(port, sizes, repeats))
    print("RESULT " + json.dumps(result), flush=True)


def run_worker(kind: str, port: int, sizes: list[int], repeats: int) -> dict:
    proc = start(str(ROOT / "scripts" / "bench.py"), "--worker", kind, "--port", str(port),
                 "--sizes", ",".join(map(str, sizes)), "--repeats", str(repeats))
    out, _ = proc.communicate(timeout=600)
    line = next((x for x in out.splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        raise SystemExit(f"bench: the {kind} transfer worker failed:\n{out[-2000:]}")
    return json.loads(line[7:])


def bench_transfer(sizes: list[int], repeats: int) -> dict:
    """Both clients against one SITL vehicle in the same run, taking turns
    (ours, MAVSDK, ours, ...), TURNS turns each of `repeats` transfers: at
    1000 items both run at the loopback round-trip floor and one run's
    ratio moved by up to 18 % with two turns; more turns average the
    machine's drift out of it."""
    gcs, api = free_udp_port(), free_udp_port()
    sitl = start("-m", "sitl", "--vehicle", "fixedwing", "--home", "43.5645,1.4790,150",
                 "--gcs", f"udp:127.0.0.1:{gcs}", "--api-port-base", str(api), log=Path(os.devnull))
    runs: dict[str, list[dict]] = {"ours": [], "mavsdk": []}
    try:
        for _ in range(TURNS):
            runs["ours"].append(run_worker("ours", gcs, sizes, repeats))
            runs["mavsdk"].append(run_worker("mavsdk", api, sizes, repeats))
    finally:
        stop(sitl)
    med = statistics.median
    rtt = med(x for r in runs["ours"] for x in r["rtt"])
    rows = {}
    for n in sizes:
        pool = lambda who, what: [x for r in runs[who] for x in r["sizes"][str(n)][what]]  # noqa: E731
        rows[n] = {"ours_upload_ms": med(pool("ours", "upload")) * 1e3,
                   "ours_download_ms": med(pool("ours", "download")) * 1e3,
                   "mavsdk_upload_ms": med(pool("mavsdk", "upload")) * 1e3,
                   "mavsdk_download_ms": med(pool("mavsdk", "download")) * 1e3,
                   "floor_ms": n * rtt * 1e3}
    return {"rtt_ms": rtt * 1e3, "sizes": rows}


# ---------------------------------------------------------------------- scale
def fleet_mission(n: int, seed: int) -> str:
    """N aircraft (half fixed wings, half multirotors) on a grid of standby
    points 250 m apart at staggered altitudes, 3N tasks spread over the area:
    small surveys for the fixed wings, hover inspections for the multirotors."""
    rng = random.Random(seed)
    cols = math.ceil(math.sqrt(n))
    side = 250.0 * cols
    wps, fleet, tasks = ['<waypoint name="HOME" x="0" y="0" alt="0"/>',
                         '<waypoint name="AF" x="-400" y="0" alt="40"/>',
                         '<waypoint name="TD" x="-100" y="0" alt="0"/>'], [], []
    for i in range(n):
        kind = "fixedwing" if i % 2 == 0 else "multirotor"
        x, y = -side / 2 + 250.0 * (i % cols), 300.0 + 250.0 * (i // cols)
        alt = (60 if kind == "fixedwing" else 30) + 10 * (i % 4)
        wps.append(f'<waypoint name="SB{i}" x="{x:.0f}" y="{y:.0f}" alt="{alt}"/>')
        speed = 15 if kind == "fixedwing" else 8
        fleet.append(f'<aircraft name="a{i}" sysid="{i + 1}" type="{kind}" standby="SB{i}" cruise_speed="{speed}"/>')
    for j in range(3 * n):
        x, y = rng.uniform(-side / 2, side / 2), rng.uniform(300.0, 300.0 + side)
        if j % 2 == 0:
            wps.append(f'<waypoint name="C{j}a" x="{x:.0f}" y="{y:.0f}" alt="70"/>')
            wps.append(f'<waypoint name="C{j}b" x="{x + 200:.0f}" y="{y + 120:.0f}" alt="70"/>')
            tasks.append(f'<survey name="z{j}" corner1="C{j}a" corner2="C{j}b" spacing="60" '
                         f'priority="{1 + j % 3}" aircraft_type="fixedwing"/>')
        else:
            wps.append(f'<waypoint name="P{j}" x="{x:.0f}" y="{y:.0f}" alt="25"/>')
            tasks.append(f'<inspect name="i{j}" point="P{j}" duration="10" priority="{1 + j % 3}"/>')
    nl = "\n    "
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<mission name="scale{n}">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <settings cruise_altitude="70" loiter_radius="60" launch_interval="0.5" heartbeat_timeout="5"/>
  <waypoints>
    {nl.join(wps)}
  </waypoints>
  <fleet>
    {nl.join(fleet)}
  </fleet>
  <landing approach="AF" touchdown="TD"/>
  <tasks>
    {nl.join(tasks)}
  </tasks>
</mission>
"""


def gpi_periods(tlog: Path, t0: float) -> dict:
    """Per vehicle, the 99th percentile of GLOBAL_POSITION_INT inter-arrival
    at the planner (mission s); the fleet's median and worst of those."""
    import numpy as np
    arrivals: dict[int, list[float]] = {}
    data = tlog.read_bytes()
    i = 0
    # A tlog is (8-byte big-endian microseconds, one frame)*; scanning the
    # frames directly is much faster than mavutil for 10^5 messages.
    while i + 8 < len(data):
        stamp = int.from_bytes(data[i:i + 8], "big") / 1e6
        i += 8
        if data[i] == 0xFD:
            length = data[i + 1] + 12 + (13 if data[i + 2] & 1 else 0)
        elif data[i] == 0xFE:
            length = data[i + 1] + 8
        else:
            break
        frame = data[i:i + length]
        i += length
        msgid = frame[7] | frame[8] << 8 | frame[9] << 16 if frame[0] == 0xFD else frame[5]
        if msgid == 33:
            sysid = frame[5] if frame[0] == 0xFD else frame[3]
            arrivals.setdefault(sysid, []).append(stamp - t0)
    p99 = [float(np.percentile(np.diff(ts), 99)) for ts in arrivals.values() if len(ts) > 10]
    return {"vehicles": len(p99), "p99_median_s": statistics.median(p99) if p99 else float("nan"),
            "p99_worst_s": max(p99) if p99 else float("nan")}


def parking(mission) -> list[str]:
    """Each vehicle parked on its own standby circle (its west point, facing
    north: a fixed wing's take-off runs along the clockwise circle), as a
    fleet spread over its area would be: the window then holds launch,
    standby, the first allocation and the task uploads, instead of minutes
    of flight from one field to standby points kilometres away. The standby
    points stay 250 m apart, so no departure waits on a neighbour."""
    out = []
    for a in sorted(mission.aircraft, key=lambda a: a.sysid):
        wp = mission.waypoint(a.standby)
        out.append(f"--place={wp.x - mission.loiter_radius:.0f},{wp.y:.0f},0")   # "=": x may be < 0
    return out


def bench_scale_point(n: int, window: float, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"scale{n}.xml"
        path.write_text(fleet_mission(n, seed))
        from planner.mission.xmlio import load_mission
        mission = load_mission(path)
        port = free_udp_port()
        sitl_log = Path(tmp) / "sitl.out"
        sitl = sitl_for(mission, port, 1.0, *parking(mission), log=sitl_log)
        planner_log = Path(tmp) / "planner.out"
        planner = start("-m", "planner", "run", str(path), "--connect", f"udpin:127.0.0.1:{port}",
                        "--speedup", "1", "--out", tmp, "--max-duration", str(window), log=planner_log)
        c0 = {p.pid: cpu_seconds(p.pid) for p in (sitl, planner)}
        t0 = time.time()
        rss = {sitl.pid: 0, planner.pid: 0}
        samples = [(t0, c0[planner.pid], c0[sitl.pid])]   # (unix time, planner CPU s, SITL CPU s)
        # Sampled until the planner's run ends: it writes its summary, then
        # draws its report (maps, Gantt chart: minutes for 100 aircraft on a
        # loaded machine), which the bench does not wait for.
        run_file = Path(tmp) / f"scale{n}-run.json"
        while planner.poll() is None and time.time() - t0 < window + 300 and not run_file.exists():
            for p in (sitl, planner):
                try:
                    rss[p.pid] = max(rss[p.pid], rss_kb(p.pid))
                except OSError:
                    pass
            try:
                samples.append((time.time(), cpu_seconds(planner.pid), cpu_seconds(sitl.pid)))
            except OSError:
                pass
            time.sleep(0.5)
        summary = None
        for _ in range(100):   # the summary may be mid-write
            try:
                summary = json.loads(run_file.read_text())
                break
            except (OSError, ValueError):
                if planner.poll() is not None and not run_file.exists():
                    break
                time.sleep(0.2)
        stop(planner, sitl)
        if summary is None:
            raise SystemExit(f"bench: the {n}-aircraft planner wrote no report:\n"
                             f"{planner_log.read_text()[-3000:]}\nSITL:\n{sitl_log.read_text()[-2000:]}")
        events = summary["timeline"]
        first = lambda kind: min((e["time"] for e in events if e["kind"] == kind), default=float("nan"))  # noqa: E731
        last = lambda kind: max((e["time"] for e in events if e["kind"] == kind), default=float("nan"))  # noqa: E731
        started = sum(1 for e in events if e["kind"] == "start")
        task_uploads = [u for u in summary["uploads"] if u["time"] >= first("allocate")]
        end = next((e["time"] for e in events if e["kind"] == "end"), float("nan"))
        # the planner's run: from its start to its "end" (1x: mission s are wall s)
        run_end = summary["unix_start"] + end if end == end else samples[-1][0]
        tw, c_planner, c_sitl = max((x for x in samples if x[0] <= run_end), key=lambda x: x[0])
        wall = tw - t0
        c_planner -= c0[planner.pid]
        c_sitl -= c0[sitl.pid]
        periods = gpi_periods(Path(tmp) / f"scale{n}.tlog", summary["unix_start"])
        tcas = tcas_period(summary["tcas"])
        return {"aircraft": n, "tasks": 3 * n, "window_s": wall,
                "planner_cpu_per_s": c_planner / wall, "sitl_cpu_per_vehicle": c_sitl / wall / n,
                "messages_per_s": summary["link"]["received"] / (end if end == end else wall),
                "planner_rss_mb": rss[planner.pid] / 1024, "sitl_rss_mb": rss[sitl.pid] / 1024,
                "tcas_cycles": tcas.get("count", 0), "tcas_missed": tcas.get("missed", 0),
                "tcas_p99_late_ms": tcas.get("p99_late", float("nan")) * 1e3,
                "gpi_p99_median_s": periods["p99_median_s"], "gpi_p99_worst_s": periods["p99_worst_s"],
                "task_events": started,
                "fleet_heard_s": last("connect") if sum(e["kind"] == "connect" for e in events) == n else float("nan"),
                "launched": sum(1 for e in events if e["kind"] == "launch"), "last_launch_s": last("launch"),
                "first_allocation_s": first("allocate"), "allocated": sum(e["kind"] == "allocate" for e in events),
                "task_missions_started": started, "task_uploads": len(task_uploads),
                "task_uploads_ok": sum(u["result"] == "success" for u in task_uploads),
                "task_upload_items": sum(u["items"] for u in task_uploads),
                **first_allocation(events, summary["uploads"]),
                "starting_phase": summary["phases"].get("starting"),
                "planner_end_s": end, "max_duration_s": window,
                "tcas_held": tcas.get("count", 0) > 0 and tcas.get("missed", 0) == 0,
                "telemetry_held": periods["p99_worst_s"] < 2 * GPI_PERIOD}


def first_allocation(events: list[dict], uploads: list[dict]) -> dict:
    """The fleet's first allocation: how many aircraft it gave a task, and
    how long until the last of their task missions was accepted and started
    (mission s), with those uploads' outcomes."""
    t0 = min((e["time"] for e in events if e["kind"] == "allocate"), default=None)
    if t0 is None:
        return {"first_allocated": 0, "first_started": 0, "first_uploads_ok": 0, "first_upload_items": 0,
                "first_allocation_to_started_s": float("nan")}
    given = {e["subject"] for e in events if e["kind"] == "allocate" and e["time"] == t0}
    started: dict[str, float] = {}
    for e in events:
        if e["kind"] == "start" and e["subject"] in given and e["time"] >= t0:
            started.setdefault(e["subject"], e["time"])
    mine = {}
    for u in uploads:
        if u["aircraft"] in given and u["time"] >= t0:
            mine.setdefault(u["aircraft"], u)
    return {"first_allocated": len(given), "first_started": len(started),
            "first_uploads_ok": sum(u["result"] == "success" for u in mine.values()),
            "first_upload_items": sum(u["items"] for u in mine.values()),
            "first_allocation_to_started_s": (max(started.values()) - t0) if started else float("nan")}


def tcas_period(tcas: dict | None) -> dict:
    """From the run report's TCAS cycle times (mission s): cycles run, the
    99th percentile of how late a cycle came after the one before, and how
    many came more than half a period late."""
    import numpy as np
    if not tcas or len(tcas["cycle_times"]) < 2:
        return {"count": 0}
    gaps = np.diff(tcas["cycle_times"])
    late = gaps - tcas["period"]
    return {"count": len(tcas["cycle_times"]), "p99_late": float(np.percentile(late, 99)),
            "missed": int((late > tcas["period"] / 2).sum())}


def fit_exponent(ns: list[int], ys: list[float]) -> float:
    """b of y ~ a N^b (least squares in log-log): 1 linear, 2 quadratic."""
    import numpy as np
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys) if y > 0]
    if len(pts) < 2:
        return float("nan")
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def growth_plot(points: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ns = [p["aircraft"] for p in points]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, key, label in zip(axes, ("planner_cpu_per_s", "messages_per_s", "planner_rss_mb"),
                              ("planner CPU (s per s)", "messages received per s", "planner RSS (MB)")):
        ys = [p[key] for p in points]
        ax.loglog(ns, ys, "o-", label=f"measured (~N^{fit_exponent(ns, ys):.2f})")
        ax.loglog(ns, [ys[0] * n / ns[0] for n in ns], "--", color="grey", label="linear")
        ax.set_xlabel("aircraft (3x as many tasks), 1x")
        ax.set_title(label)
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------- report
def table(result: dict) -> str:
    lines = ["== phases of the paper's scenario (median of runs; speedup "
             f"{result['phases']['speedup']:g}) ==",
             f"{'phase':<16}{'compute ms':>11}{'record ms':>10}{'wall ms':>10}{'paper ms':>10}   aim: compute < "
             f"{PHASE_AIM_COMPUTE_MS:g} ms, wall < {PHASE_AIM_WALL_MS:g} ms (record: the timeline's "
             "terminal line and journal frames)"]
    for name, s in result["phases"]["phases"].items():
        ok = s["compute_ms"] < PHASE_AIM_COMPUTE_MS and s["wall_ms"] < PHASE_AIM_WALL_MS
        lines.append(f"{name:<16}{s['compute_ms']:>11.3f}{s.get('record_ms', float('nan')):>10.3f}"
                     f"{s['wall_ms']:>10.2f}{s['paper_ms']:>10}   {'met' if ok else 'MISSED'}")
    if "decision" in result:
        lines += ["", bench_decision.table(result["decision"])]
    r = result["phases"]["replanning"]
    lines += ["", f"== replanning latency (wall, median of {r['runs']} runs; aim < {REPLAN_AIM_MS:g} ms "
                  "after detection) ==",
              f"first failing report -> DEAD      {r['failing_to_dead_ms']:8.1f} ms"
              " (includes the control loop's 0.2 s mission-time period)",
              f"DEAD -> replacement's 1st command {r['dead_to_first_command_ms']:8.1f} ms",
              f"DEAD -> its mission accepted      {r['dead_to_accepted_ms']:8.1f} ms"]
    t = result["transfer"]
    lines += ["", f"== mission transfer over loopback (median; each client in its own process; "
                  f"RTT {t['rtt_ms']:.3f} ms through our client) ==",
              f"{'items':>6}{'ours up':>10}{'MAVSDK up':>11}{'ratio':>7}{'ours down':>11}{'MAVSDK down':>13}"
              f"{'ratio':>7}{'items x RTT':>13}{'ours up / floor':>17}"]
    for n, s in t["sizes"].items():
        lines.append(f"{n:>6}{s['ours_upload_ms']:>9.1f} {s['mavsdk_upload_ms']:>10.1f} "
                     f"{s['ours_upload_ms'] / s['mavsdk_upload_ms']:>6.2f}{s['ours_download_ms']:>10.1f} "
                     f"{s['mavsdk_download_ms']:>12.1f} {s['ours_download_ms'] / s['mavsdk_download_ms']:>6.2f}"
                     f"{s['floor_ms']:>12.1f} {s['ours_upload_ms'] / s['floor_ms']:>16.2f}")
    lines += ["", "== scale at 1x (N aircraft, 3N tasks, each parked on its standby circle; window 60 + N s) ==",
              f"{'N':>4}{'planner CPU':>12}{'SITL CPU/veh':>13}{'msg/s':>8}{'planner MB':>11}{'SITL MB':>9}"
              f"{'TCAS cycles':>12}{'missed':>7}{'GPI p99 worst s':>16}{'periods held':>13}"]
    for p in result["scale"]["points"]:
        held = "yes" if p["tcas_held"] and p["telemetry_held"] else "NO"
        lines.append(f"{p['aircraft']:>4}{p['planner_cpu_per_s']:>12.3f}{p['sitl_cpu_per_vehicle']:>13.4f}"
                     f"{p['messages_per_s']:>8.0f}{p['planner_rss_mb']:>11.1f}{p['sitl_rss_mb']:>9.1f}"
                     f"{p['tcas_cycles']:>12}{p['tcas_missed']:>7}{p['gpi_p99_worst_s']:>16.3f}{held:>13}")
    lines += ["", f"{'N':>4}{'fleet heard s':>14}{'launched':>9}{'1st alloc s':>12}{'given':>6}"
                  f"{'uploads ok':>11}{'items':>6}{'all started s':>14}{'starting compute/wall ms':>26}"]
    for p in result["scale"]["points"]:
        st = p["starting_phase"] or {}
        lines.append(f"{p['aircraft']:>4}{p['fleet_heard_s']:>14.1f}{p['launched']:>9}"
                     f"{p['first_allocation_s']:>12.1f}{p['first_allocated']:>6}"
                     f"{p['first_uploads_ok']:>7}/{p['first_allocated']:<3}{p['first_upload_items']:>6}"
                     f"{p['first_allocation_to_started_s']:>14.2f}"
                     f"{st.get('compute_ms', float('nan')):>14.1f} / {st.get('wall_ms', float('nan')):<9.1f}")
    g = result["scale"]["growth"]
    lines.append("growth with N (exponent b of ~N^b): " + ", ".join(f"{k} {v:.2f}" for k, v in g.items()))
    m = result["machine"]
    lines += ["", f"machine: {m['cpu']}, {m['cores_usable']} usable cores, Python {m['python']}, "
                  f"numpy {m['numpy']}, pymavlink {m['pymavlink']}, planner loop {m.get('event_loop', '?')}, "
                  f"load at start {m['loadavg_at_start']}, "
                  f"at end {[round(x, 2) for x in m.get('loadavg_at_end', [])]}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="paper-scenario runs for the phase medians")
    ap.add_argument("--speedup", type=float, default=20.0, help="speedup of the paper-scenario runs")
    ap.add_argument("--sizes", default="10,100,1000", help="mission items for the transfer figures")
    ap.add_argument("--repeats", type=int, default=8, help="transfers per size and turn")
    ap.add_argument("--fleets", default="10,30,100", help="fleet sizes for the scale figures")
    ap.add_argument("--window", type=float, default=0,
                    help="seconds per scale point (0: 60 + N: launches 0.5 s apart, then the first "
                         "allocation and its uploads)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", default=str(ROOT / "out" / "bench.json"))
    ap.add_argument("--worker", choices=("ours", "mavsdk"), help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    try:
        sizes = [int(x) for x in ns.sizes.split(",")]
        fleets = [int(x) for x in ns.fleets.split(",")]
    except ValueError:
        ap.error("--sizes and --fleets take comma-separated integers")
    if ns.runs < 1 or ns.repeats < 1 or any(s < 2 for s in sizes) or any(not 1 <= f <= 254 for f in fleets):
        ap.error("--runs/--repeats >= 1, sizes >= 2 items, fleets within 1..254")
    if ns.worker:
        worker(ns.worker, ns.port, sizes, ns.repeats)
        return 0
    from planner.runtime.event_loop import loop_name
    result: dict = {"machine": {**machine(), "event_loop": loop_name()}}
    t0 = time.monotonic()
    result["phases"] = bench_phases(ns.runs, ns.speedup)
    result["decision"] = bench_decision.measure(20)
    result["transfer"] = bench_transfer(sizes, ns.repeats)
    points = []
    for n in fleets:
        window = ns.window or 60 + 1.0 * n
        points.append(bench_scale_point(n, window, ns.seed))
        print(f"  scale: {n} aircraft done", file=sys.stderr, flush=True)
    keys = ("planner_cpu_per_s", "messages_per_s", "planner_rss_mb", "sitl_cpu_per_vehicle")
    result["scale"] = {"points": points,
                       "growth": {k: fit_exponent([p["aircraft"] for p in points], [p[k] for p in points])
                                  for k in keys}}
    result["elapsed_s"] = time.monotonic() - t0
    result["machine"]["loadavg_at_end"] = list(os.getloadavg())
    out = Path(ns.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    plot = out.with_name(out.stem + "-growth.png")
    growth_plot(points, plot)
    print(table(result))
    print(f"\nwritten: {out}, {plot} ({result['elapsed_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
