"""Seeded soak of the whole system: random scenarios (mixed fleets, more tasks
than aircraft, kills, revivals, landings, link outages, lossy links through
tests/lossproxy.py), each run as real processes on real UDP at high speedup,
and each checked against invariants:

  * every mission upload either puts exactly the sent mission on the vehicle
    or fails with a reason and leaves a complete mission there (missions are
    read back over a separate lossless link, during the run and at its end,
    and matched by CRC over every field against the uploads the planner
    reports in its run JSON); anything else is counted "wrong";
  * no task held by two aircraft at once (the run's timeline);
  * every task ends DONE while an aircraft able to do it survives;
  * no loss of separation (< 10 m horizontal and < 5 m vertical, both above
    the TCAS floor of 20 m; positions from the planner's tlog);
  * no exception (no traceback in any process's output), no stuck state (the
    planner ends by itself, before its --max-duration), memory flat.

The figures of the other parts of issue 6 (socket fuzzing, bad mission
files, forged commands to a signing vehicle) come from tests/robustness.py.

Usage: scripts/soak [--scenarios 200] [--seed 1] [--jobs 2] [--speedup 15]
Prints the figures and the machine; writes out/soak.json (--json).
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import random
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from bench_sitl import machine, rss_kb  # noqa: E402
from soak_ports import blocks_available, take_port  # noqa: E402
from planner.link.mission_client import mission_crc  # noqa: E402
from planner.link.wire import MissionItem  # noqa: E402
from planner.mission.xmlio import load_mission  # noqa: E402

HOME = (43.46223, 1.27289, 185.0)
LOS_HORIZONTAL = 10.0    # m: closer than this ...
LOS_VERTICAL = 5.0       # m: ... and this is a loss of separation
LOS_FLOOR = 20.0         # m above home: below, aircraft are taking off or landing
PAIR_WINDOW = 0.3        # mission s: two positions this close in time are compared
MEMORY_GROWTH_KB = 40_000
OVERLOADED = 0.8         # SITL sim time / planner time below this: the machine did not keep up
OVERLOAD_RTT = 3.0       # mission s: a vehicle (or the proxy) this late to answer was starved of CPU
CHECK_SYSID = 254        # the read-back GCS (the planner is 255)
SITL_HEAD_START = 30.0   # sim s the vehicles run before the planner's clock starts (about 2 s wall at 15x)
REPORT_WALL = 120.0      # wall s a planner past its --max-duration gets to write its report and exit


# ------------------------------------------------------------ scenario
@dataclass
class Scenario:
    seed: int
    xml: str
    vehicles: list[str]            # python -m sitl --vehicle values, by sysid
    families: list[str]            # ardupilot | px4, by sysid
    events: list[str] = field(default_factory=list)    # planner --event
    faults: list[str] = field(default_factory=list)    # sitl --fault
    loss: float = 0.0              # proxy drop rate each way (0: no proxy)
    max_duration: float = 900.0    # mission s; the scenarios' runs take 100-400

    def describe(self) -> str:
        fleet = ",".join(f"{v.split(':')[0][:5]}{'/px4' if f == 'px4' else ''}"
                         for v, f in zip(self.vehicles, self.families))
        tasks = self.xml.count("<survey ") + self.xml.count("<inspect ")
        return (f"seed {self.seed}: [{fleet}] {tasks} tasks, loss {self.loss:.0%}"
                + (f", events {' '.join(self.events)}" if self.events else "")
                + (f", faults {' '.join(self.faults)}" if self.faults else ""))


def _polar(rng: random.Random, r0: float, r1: float) -> tuple[float, float]:
    a = rng.uniform(0, 2 * math.pi)
    r = rng.uniform(r0, r1)
    return r * math.cos(a), r * math.sin(a)


def generate(seed: int, quick: bool = False) -> Scenario:
    """A random but valid scenario; the same seed gives the same one. `quick`:
    a short one for the test suite (two multirotors, at most three tasks;
    the mixed fleets are the full soak's)."""
    rng = random.Random(seed)
    n = 2 if quick else rng.randint(2, 4)
    kinds = [rng.choice(("fixedwing", "multirotor")) for _ in range(n)]
    if quick:
        kinds = ["multirotor"] * n
    elif len(set(kinds)) == 1 and rng.random() < 0.5:
        kinds[rng.randrange(n)] = "multirotor" if kinds[0] == "fixedwing" else "fixedwing"
    families = ["px4" if k == "multirotor" and rng.random() < 0.25 else "ardupilot" for k in kinds]
    wps = ['<waypoint name="HOME" x="0" y="0" alt="0"/>',
           '<waypoint name="AF" x="-400" y="0" alt="40"/>',
           '<waypoint name="TD" x="-100" y="0" alt="0"/>']
    fleet = []
    planes = [i for i, k in enumerate(kinds) if k == "fixedwing"]
    copters = [i for i, k in enumerate(kinds) if k == "multirotor"]
    turn = rng.uniform(0, 2 * math.pi)
    for group, radius, alt0, step in ((planes, 250.0, 80, 15), (copters, 130.0, 30, 8)):
        for j, i in enumerate(group):
            a = turn + 2 * math.pi * j / max(len(group), 1)
            wps.append(f'<waypoint name="SB{i + 1}" x="{radius * math.cos(a):.0f}" '
                       f'y="{radius * math.sin(a):.0f}" alt="{alt0 + step * j}"/>')
            speed = 15 if kinds[i] == "fixedwing" else 8
            fleet.append(f'<aircraft name="ac{i + 1}" sysid="{i + 1}" type="{kinds[i]}" '
                         f'standby="SB{i + 1}" cruise_speed="{speed}"/>')
    fleet.sort(key=lambda line: int(line.split('sysid="')[1].split('"')[0]))
    tasks = []
    for t in range(rng.randint(1, 3 if quick else n + 2)):   # often more tasks than aircraft
        kind = kinds[rng.randrange(n)]
        name = f"t{t + 1}"
        if kind == "fixedwing":
            cx, cy = _polar(rng, 300, 450)
            w, h = rng.uniform(120, 200), rng.uniform(120, 200)
            wps += [f'<waypoint name="{name}a" x="{cx - w / 2:.0f}" y="{cy - h / 2:.0f}" alt="80"/>',
                    f'<waypoint name="{name}b" x="{cx + w / 2:.0f}" y="{cy + h / 2:.0f}" alt="80"/>']
            tasks.append(f'<survey name="{name}" corner1="{name}a" corner2="{name}b" spacing="80" '
                         f'priority="{rng.randint(1, 3)}" aircraft_type="fixedwing"/>')
        elif rng.random() < 0.5:
            px, py = _polar(rng, 80, 220)
            wps.append(f'<waypoint name="{name}p" x="{px:.0f}" y="{py:.0f}" alt="25"/>')
            tasks.append(f'<inspect name="{name}" point="{name}p" duration="{rng.randint(10, 25)}" '
                         f'priority="{rng.randint(1, 3)}" aircraft_type="multirotor"/>')
        else:
            cx, cy = _polar(rng, 120, 220)
            s = rng.uniform(40, 70)
            wps += [f'<waypoint name="{name}a" x="{cx - s / 2:.0f}" y="{cy - s / 2:.0f}" alt="40"/>',
                    f'<waypoint name="{name}b" x="{cx + s / 2:.0f}" y="{cy + s / 2:.0f}" alt="40"/>']
            tasks.append(f'<survey name="{name}" corner1="{name}a" corner2="{name}b" spacing="25" '
                         f'altitude="40" priority="{rng.randint(1, 3)}" aircraft_type="multirotor"/>')
    xml = "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>', f'<mission name="soak{seed}">',
        f'  <home lat="{HOME[0]}" lon="{HOME[1]}" alt="{HOME[2]}"/>',
        '  <settings cruise_altitude="80" loiter_radius="60" launch_interval="5" heartbeat_timeout="5"/>',
        "  <waypoints>", *("    " + w for w in wps), "  </waypoints>",
        "  <fleet>", *("    " + f for f in fleet), "  </fleet>",
        '  <landing approach="AF" touchdown="TD"/>',
        "  <tasks>", *("    " + t for t in tasks), "  </tasks>", "</mission>", ""])
    sc = Scenario(seed, xml, [f"{k}:px4" if f == "px4" else k for k, f in zip(kinds, families)], families)
    names = [f"ac{i + 1}" for i in range(n)]
    # Faults land while tasks are flown: the launch takes about launch_interval
    # per aircraft plus the climb to standby; SITL times (--fault) also count
    # the planner's start-up, which the vehicles' clock runs through.
    busy = 5.0 * n + 30.0
    if rng.random() < 0.5:
        victim = rng.choice(names)
        t_kill = rng.uniform(busy, busy + 60)
        sc.events.append(f"{t_kill:.0f}:kill:{victim}")
        if rng.random() < 0.5:
            sc.events.append(f"{t_kill + rng.uniform(20, 60):.0f}:revive:{victim}")
    if rng.random() < 0.15:
        sc.events.append(f"{rng.uniform(busy, busy + 80):.0f}:land:{rng.choice(names)}")
    if rng.random() < 0.3:
        sc.faults.append(f"{rng.uniform(busy, busy + 80) + SITL_HEAD_START:.0f}:{rng.randint(1, n)}:"
                         f"link:{rng.uniform(6, 30):.0f}")
    if rng.random() < 0.5:
        sc.loss = round(rng.uniform(0.05, 0.3), 2)
    return sc


# ------------------------------------------------------------ read-back link
class Readback:
    """A second GCS (sysid 254) on the SITL's lossless --out link: learns each
    vehicle's address and downloads its mission, to check what it holds."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.port = self.sock.getsockname()[1]
        self.enc = mav.MAVLink(None, srcSystem=CHECK_SYSID, srcComponent=190)
        self.parsers: dict = {}
        self.addr: dict[int, tuple] = {}
        self.rtts: list[float] = []      # wall s from a request to its answer

    def close(self) -> None:
        self.sock.close()

    def _recv(self, until: float):
        while True:
            left = until - time.monotonic()
            if left <= 0 or not select.select([self.sock], [], [], left)[0]:
                return
            data, addr = self.sock.recvfrom(65535)
            p = self.parsers.setdefault(addr, mav.MAVLink(None))
            try:
                msgs = p.parse_buffer(data) or []
            except Exception:
                continue
            for m in msgs:
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.addr[m.get_srcSystem()] = addr
                yield m

    def pump(self, seconds: float) -> None:
        for _ in self._recv(time.monotonic() + seconds):
            pass

    def _ask(self, sysid: int, msg, want, timeout: float = 0.3, tries: int = 8):
        for _ in range(tries):
            if sysid not in self.addr:
                self.pump(timeout)
                continue
            self.sock.sendto(msg.pack(self.enc), self.addr[sysid])
            self.enc.seq = (self.enc.seq + 1) % 256
            sent = time.monotonic()
            for m in self._recv(sent + timeout):
                if m.get_srcSystem() == sysid and getattr(m, "target_system", CHECK_SYSID) == CHECK_SYSID:
                    if m.get_type() == "MISSION_ACK" and m.type != 0:
                        return None          # DENIED: the planner is uploading; try later
                    if want(m):
                        self.rtts.append(time.monotonic() - sent)
                        return m
        return None

    def mission(self, sysid: int) -> list[MissionItem] | None:
        """The vehicle's mission, read twice over: a download is a COUNT then
        one request per item, and a vehicle that serves it while an upload
        commits in between (the SITL's PX4 personality does; real PX4 and
        ArduPilot refuse a download during an upload) hands out the old count
        with the new items. Two equal readings in a row are one mission; None
        when they differ (not a snapshot) or the vehicle does not answer."""
        first = self._download(sysid)
        if first is None:
            return None
        second = self._download(sysid)
        if second is None or mission_crc(second) != mission_crc(first):
            return None
        return first

    def _download(self, sysid: int) -> list[MissionItem] | None:
        count = self._ask(sysid, mav.MAVLink_mission_request_list_message(sysid, 1, 0),
                          lambda m: m.get_type() == "MISSION_COUNT")
        if count is None:
            return None
        items = []
        for seq in range(count.count):
            it = self._ask(sysid, mav.MAVLink_mission_request_int_message(sysid, 1, seq, 0),
                           lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s)
            if it is None:
                return None
            items.append(MissionItem.from_message(it))
        return items


# ------------------------------------------------------------ checks (pure)
def holder_violations(timeline: list[dict]) -> list[str]:
    """A task given to an aircraft while another still holds it."""
    holder: dict[str, str] = {}
    out = []
    for e in timeline:
        if e["kind"] in ("allocate", "takeover"):
            task = e["text"].split(":")[0].split(" ")[0]
            if holder.get(task) not in (None, e["subject"]):
                out.append(f"t={e['time']:.0f} {task} given to {e['subject']} while "
                           f"{holder[task]} holds it")
            holder[task] = e["subject"]
        elif e["kind"] == "task" and " -> " in e["text"]:
            new = e["text"].split(" -> ")[1].split(":")[0]
            if new != "ALLOCATED":
                holder.pop(e["subject"], None)
    return out


def status_at(summary: dict, sysid: int, t: float) -> str:
    """'ac2 DEAD (landed by the operator)': an aircraft's status in the
    planner at mission time t, from the run's timeline (the spans the
    report's status chart draws)."""
    from planner.report.gantt import status_spans
    from planner.runtime.timeline import Event
    name = next((n for n, a in summary["aircraft"].items() if a["sysid"] == sysid), f"sysid {sysid}")
    events = [Event(e["time"], e["kind"], e["subject"], e["text"]) for e in summary["timeline"]]
    for start, end, status, why in status_spans(events, "status", name, "UNSTARTED", math.inf):
        if start <= t < end:
            return f"{name} {status}" + (f" ({why})" if why else "")
    return name


def executed_events(timeline: list[dict]) -> dict[str, int]:
    """The faults a run really went through (a scripted one after the end
    never happens): kills sent, revivals, landings ordered, link losses."""
    n = {"kills": 0, "revivals": 0, "landings": 0, "link_losses": 0}
    for e in timeline:
        n["kills"] += e["kind"] == "operator" and e["text"].startswith("Kill AC")
        n["revivals"] += e["kind"] == "revive"
        n["landings"] += e["kind"] == "operator" and e["text"].startswith("land:")
        n["link_losses"] += e["kind"] == "status" and "-> DEAD: no heartbeat" in e["text"]
    return n


def unfinished_violations(mission, summary: dict) -> list[str]:
    """A task not DONE although an aircraft able to do it is still alive."""
    out = []
    for task in mission.tasks:
        if summary["tasks"][task.name]["status"] == "DONE":
            continue
        able = [a.name for a in mission.aircraft
                if summary["aircraft"][a.name]["status"] != "DEAD" and mission.can_do(a, task)]
        if able:
            out.append(f"{task.name} ended {summary['tasks'][task.name]['status']} while "
                       f"{', '.join(able)} could do it")
    return out


def separation_violations(tracks: dict[int, list[tuple[float, float, float, float]]],
                          who: Callable[[int, float], str] = lambda sysid, t: f"sysid {sysid}") -> list[str]:
    """tracks: sysid -> [(t, east m, north m, alt m)]; pairs closer than the
    limits at (nearly) the same time, both above the floor (so both in the
    air: an aircraft landed at the field is not traffic, one that is DEAD to
    the planner but still flying is). `who(sysid, t)` names an aircraft and
    what it was doing then, for the report."""
    import numpy as np
    out = []
    ids = sorted(tracks)
    arrays = {s: np.array(sorted(tracks[s])) for s in ids if tracks[s]}
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            if a not in arrays or b not in arrays:
                continue
            A, B = arrays[a], arrays[b]
            j = np.clip(np.searchsorted(B[:, 0], A[:, 0]), 1, len(B) - 1)
            j = np.where(np.abs(B[j - 1, 0] - A[:, 0]) < np.abs(B[j, 0] - A[:, 0]), j - 1, j)
            near = np.abs(B[j, 0] - A[:, 0]) <= PAIR_WINDOW
            dh = np.hypot(A[:, 1] - B[j, 1], A[:, 2] - B[j, 2])
            dv = np.abs(A[:, 3] - B[j, 3])
            up = (A[:, 3] > LOS_FLOOR) & (B[j, 3] > LOS_FLOOR)
            bad = near & up & (dh < LOS_HORIZONTAL) & (dv < LOS_VERTICAL)
            if bad.any():
                k = int(np.argmax(bad))
                out.append(f"sysids {a}/{b} at t={A[k, 0]:.1f}: {dh[k]:.1f} m apart, {dv[k]:.1f} m vertically "
                           f"at {A[k, 3]:.0f} m ({who(a, A[k, 0])}; {who(b, A[k, 0])})")
    return out


def upload_verdicts(uploads: list[dict], first: dict[int, int], initial: dict[int, int],
                    snapshots: dict[int, list[int]], final: dict[int, int | None]) -> dict:
    """Classify the planner's uploads against what the vehicles were seen to hold.

    first: sysid -> index of the first item compared (1 where the vehicle
    sets item 0 itself). snapshots: crcs read back during the run; final: the
    crc read back at the end (None: could not be read). A snapshot that is no
    complete mission ever sent (nor the initial one) is a mixed mission:
    wrong. At the end a vehicle must hold its last successful upload, or a
    later one whose failure said it could not be read back."""
    by_sysid: dict[int, list[dict]] = {}
    for u in uploads:
        by_sysid.setdefault(u["sysid"], []).append(u)
    verdict = {"attempted": len(uploads), "succeeded": 0, "failed_cleanly": 0, "wrong": 0,
               "unverified": 0, "why_wrong": []}
    for sysid, ups in by_sysid.items():
        allowed = {initial.get(sysid)} | {u["crc"] for u in ups}
        for crc in sorted(set(snapshots.get(sysid, [])) - allowed):
            verdict["wrong"] += 1
            verdict["why_wrong"].append(f"sysid {sysid} held a mission never sent (crc {crc:08x})")
        good = [i for i, u in enumerate(ups) if u["result"] == "success"]
        expect = {ups[good[-1]]["crc"]} if good else {initial.get(sysid)}
        later = ups[good[-1] + 1:] if good else ups
        expect |= {u["crc"] for u in later if "could not be read back" in u["detail"]}
        held = final.get(sysid)
        if held is None:
            verdict["unverified"] += len(ups)
            continue
        if held not in expect:
            verdict["wrong"] += 1
            last = ups[-1]
            verdict["why_wrong"].append(
                f"sysid {sysid} holds crc {held:08x}, but the planner's last upload "
                f"ended {last['result']} ({last['detail']})")
            continue
        for u in ups:
            if u["result"] == "success":
                verdict["succeeded"] += 1
            elif u["detail"]:
                verdict["failed_cleanly"] += 1
            else:
                verdict["wrong"] += 1
                verdict["why_wrong"].append(f"sysid {sysid}: a failure with no reason")
    return verdict


def tlog_tracks(tlog: Path, origin) -> tuple[dict[int, list[tuple[float, float, float, float]]],
                                             dict[int, list[tuple[float, float]]]]:
    """Positions per sysid (planner time, east, north, alt) and the vehicles'
    own clocks (planner time, time_boot_ms / 1000) from the planner's tlog."""
    from planner.link.tlog import read_tlog    # record by record: see its docstring
    tracks: dict[int, list] = {}
    clocks: dict[int, list] = {}
    for stamp, m in read_tlog(tlog):
        if m.get_type() != "GLOBAL_POSITION_INT" or m.get_srcComponent() != 1:
            continue
        x, y = origin.to_local(m.lat / 1e7, m.lon / 1e7)
        tracks.setdefault(m.get_srcSystem(), []).append((stamp, x, y, m.relative_alt / 1000.0))
        clocks.setdefault(m.get_srcSystem(), []).append((stamp, m.time_boot_ms / 1000.0))
    return tracks, clocks


def clock_ratio(clocks: dict[int, list[tuple[float, float]]]) -> float:
    """How fast the vehicles' sim time ran against the planner's mission time
    (1.0: the SITL held the speedup; 0.5: the machine could only give it half)."""
    ratios = []
    for pts in clocks.values():
        if len(pts) > 10 and pts[-1][0] - pts[0][0] > 10:
            ratios.append((pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0]))
    return min(ratios) if ratios else 1.0


def memory_growth_kb(samples: list[int]) -> int:
    """RSS growth over a run, from the second quarter (imports done) to the
    last (before the report is drawn); 0 when too few samples."""
    s = samples[1:-1]
    if len(s) < 8:
        return 0
    q = len(s) // 4
    mid = sorted(s[q:2 * q])[q // 2]
    end = sorted(s[-q:])[q // 2]
    return end - mid


# ------------------------------------------------------------ one run
def _start(args: list[str], log: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env, stdin=subprocess.DEVNULL,
                            stdout=log.open("w"), stderr=subprocess.STDOUT)


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_scenario(sc: Scenario, speedup: float, workdir: Path) -> dict:
    started = time.monotonic()
    result = _run_scenario(sc, speedup, workdir)
    result["wall_s"] = round(time.monotonic() - started, 1)
    return result


def _run_scenario(sc: Scenario, speedup: float, workdir: Path) -> dict:
    from planner.geo import GeoOrigin
    workdir.mkdir(parents=True, exist_ok=True)
    mission_file = workdir / f"soak{sc.seed}.xml"
    mission_file.write_text(sc.xml)
    mission = load_mission(mission_file)
    violations: list[str] = []
    planner_port = take_port()
    rb = Readback()
    procs: list[subprocess.Popen] = []
    rss: dict[str, list[int]] = {"planner": [], "sitl": []}
    snapshots: dict[int, list[int]] = {}
    final: dict[int, int | None] = {}
    first = {i + 1: (0 if f == "px4" else 1) for i, f in enumerate(sc.families)}
    initial: dict[int, int | None] = {}
    planner: subprocess.Popen | None = None
    try:
        gcs = planner_port
        if sc.loss:
            gcs = take_port()
            procs.append(_start(["-m", "tests.lossproxy", "--listen", f"127.0.0.1:{gcs}",
                                 "--target", f"127.0.0.1:{planner_port}", "--drop", str(sc.loss),
                                 "--dup", f"{sc.loss / 3:.3f}", "--reorder", f"{sc.loss / 3:.3f}",
                                 "--delay", "0.002", "--jitter", "0.003", "--seed", str(sc.seed)],
                                workdir / "proxy.log"))
        sitl_args = ["-m", "sitl", "--home", ",".join(map(str, HOME)), "--speedup", str(speedup),
                     "--gcs", f"udp:127.0.0.1:{gcs}", "--api-port-base", "0", "--spacing", "30",
                     "--out", f"udp:127.0.0.1:{rb.port}", "--seed", str(sc.seed)]
        for v in sc.vehicles:
            sitl_args += ["--vehicle", v]
        for f in sc.faults:
            sitl_args += ["--fault", f]
        sitl = _start(sitl_args, workdir / "sitl.log")
        procs.append(sitl)
        up_by = time.monotonic() + 30
        while len(rb.addr) < len(sc.vehicles) and time.monotonic() < up_by and sitl.poll() is None:
            rb.pump(0.2)
        for sysid in range(1, len(sc.vehicles) + 1):
            items = rb.mission(sysid)
            initial[sysid] = mission_crc(items, first[sysid]) if items is not None else None
        planner_args = ["-m", "planner", "run", str(mission_file), "--connect",
                        f"udpin:127.0.0.1:{planner_port}", "--speedup", str(speedup), "--out",
                        str(workdir), "--max-duration", str(sc.max_duration), "--quiet"]
        for e in sc.events:
            planner_args += ["--event", e]
        planner = _start(planner_args, workdir / "planner.log")
        procs.append(planner)
        # ... and then draws its report, which takes a while on a busy machine
        deadline = time.monotonic() + sc.max_duration / speedup + REPORT_WALL
        next_look = time.monotonic()
        while planner.poll() is None and time.monotonic() < deadline:
            rb.pump(0.2)
            if time.monotonic() >= next_look:      # a look at every vehicle's mission, mid-run
                next_look = time.monotonic() + 2.0
                for name, p in (("planner", planner), ("sitl", sitl)):
                    try:
                        rss[name].append(rss_kb(p.pid))
                    except OSError:
                        pass
                for sysid in range(1, len(sc.vehicles) + 1):
                    items = rb.mission(sysid)
                    if items is not None:
                        snapshots.setdefault(sysid, []).append(mission_crc(items, first[sysid]))
        if planner.poll() is None:
            violations.append(f"stuck: the planner was still running {REPORT_WALL:.0f} s (wall) after its --max-duration")
            _stop(planner)
        for sysid in range(1, len(sc.vehicles) + 1):
            items = rb.mission(sysid)
            final[sysid] = mission_crc(items, first[sysid]) if items is not None else None
    finally:
        for p in reversed(procs):
            _stop(p)
        rb.close()
    rb_rtts = rb.rtts
    logs = {name: (workdir / f"{name}.log").read_text(errors="replace")
            for name in ("planner", "sitl", "proxy") if (workdir / f"{name}.log").exists()}
    for name, text in logs.items():
        if "Traceback" in text:
            violations.append(f"exception in {name}: " + text[text.index("Traceback"):][:300])
    summary_file = workdir / f"soak{sc.seed}-run.json"
    result = {"seed": sc.seed, "scenario": sc.describe(), "violations": violations, "not_judged": [],
              "uploads": {"attempted": 0, "succeeded": 0, "failed_cleanly": 0, "wrong": 0,
                          "unverified": 0, "why_wrong": []}, "rss_kb": rss}
    if not summary_file.exists():
        violations.append(f"no run report (planner exit {planner and planner.returncode}): "
                          + logs.get("planner", "")[-300:])
        return result
    summary = json.loads(summary_file.read_text())
    result["finished"] = summary["finished"]
    result["events"] = executed_events(summary["timeline"])
    if summary["finished"].startswith("gave up"):
        violations.append(f"stuck: {summary['finished']}")
    if planner is None or planner.returncode not in (0, 1):
        violations.append(f"planner exit status {planner and planner.returncode}")
    violations += holder_violations(summary["timeline"])
    violations += ["unfinished: " + v for v in unfinished_violations(mission, summary)]
    origin = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    tlog = workdir / f"{mission.name}.tlog"
    liveness: list[str] = []
    ratio = 1.0
    if tlog.exists():
        tracks, clocks = tlog_tracks(tlog, origin)
        unix0 = summary.get("unix_start", 0.0)
        mission_time = {s: [(t - unix0, *rest) for t, *rest in pts] for s, pts in tracks.items()}
        violations += separation_violations(mission_time, lambda sysid, t: status_at(summary, sysid, t))
        ratio = clock_ratio(clocks)
    result["clock_ratio"] = round(ratio, 3)
    rtts = sorted(rb_rtts) or [0.0]
    result["rtt_mission_s"] = {"p50": round(rtts[len(rtts) // 2] * speedup, 3),
                               "max": round(rtts[-1] * speedup, 3)}
    late = 0.0
    if "worst lateness" in logs.get("proxy", ""):
        late = float(logs["proxy"].rsplit("worst lateness", 1)[1].split("ms")[0]) / 1000 * speedup
    result["proxy_late_mission_s"] = round(late, 3)
    overloaded = (ratio < OVERLOADED or rtts[-1] * speedup > OVERLOAD_RTT or late > OVERLOAD_RTT)
    for name, samples in rss.items():
        growth = memory_growth_kb(samples)
        if growth > MEMORY_GROWTH_KB:
            violations.append(f"memory: {name} grew {growth / 1024:.0f} MB during the run")
    result["overloaded"] = overloaded
    if overloaded:
        # The SITL could not hold the speedup: every planner timeout came too
        # early for it. Safety (no wrong mission, no double holding, no loss
        # of separation, no exception) is judged anyway; whether the run
        # finished is not, and is reported apart.
        liveness = [v for v in violations if v.startswith(("stuck", "unfinished"))]
        violations[:] = [v for v in violations if v not in liveness]
    result["not_judged"] = liveness
    result["uploads"] = upload_verdicts(summary.get("uploads", []), first, initial, snapshots, final)
    return result


# ------------------------------------------------------------ other figures
def other_figures(seed: int) -> list[tuple[str, str]]:
    """The figures of the parts of issue 6 this script does not run itself
    (tests/robustness.py: the socket fuzzer against a running SITL, the
    hostile mission files through the CLI, forged commands to a signing
    vehicle), in the soak's table."""
    from tests import robustness as rb
    fuzz = rb.fuzz_figures(seed, 5000)
    files = rb.bad_file_figures()
    sig = rb.signing_figures(20)
    forged = ("unsigned", "wrong_key", "replayed", "old_timestamp")
    return [
        ("fuzz inputs tried / crashes", f"{fuzz['inputs']} / {fuzz['crashes']}"),
        ("bad files tried / tracebacks", f"{files['files']} / {files['tracebacks']}"
                                         f" (wrong exit status {files['wrong_exit']})"),
        ("unsigned or replayed commands sent / accepted",
         f"{sum(sig[k + '_sent'] for k in forged)} / {sum(sig[k + '_accepted'] for k in forged)}"
         f" (signed: {sig['signed_accepted']} of {sig['signed_sent']} obeyed;"
         f" key in output: {'YES' if sig['key_in_output'] else 'no'})"),
    ]


# ------------------------------------------------------------ main
def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else 0.0


def scenario_seeds(seed: int, count: int, only: str | None) -> list[int]:
    """The scenario seeds a run flies: `count` of them from `seed`, or the
    ones named in `only` (as a run prints them, e.g. "100013,100168"), so a
    scenario that failed can be flown again by itself."""
    if only is None:
        return [seed * 100_000 + i for i in range(count)]
    try:
        seeds = [int(x) for x in only.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"--only {only!r}: scenario seeds are integers, comma-separated") from None
    if not seeds:
        raise ValueError("--only: no scenario seed given")
    return seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/soak", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2, help="scenarios run at once (distinct ports)")
    ap.add_argument("--speedup", type=float, default=15.0,
                    help="as high as the machine holds: runs whose SITL fell below "
                         f"{OVERLOADED:.0%}% of it are reported as overloaded")
    ap.add_argument("--quick", action="store_true", help="short scenarios (the test suite's)")
    ap.add_argument("--keep", type=Path, default=None, help="keep every scenario's files here")
    ap.add_argument("--json", type=Path, default=ROOT / "out" / "soak.json")
    ap.add_argument("--only", default=None, metavar="SEED,...",
                    help="fly only these scenario seeds (as a run prints them) instead of --scenarios")
    ns = ap.parse_args(argv)
    try:
        seeds = scenario_seeds(ns.seed, ns.scenarios, ns.only)
    except ValueError as exc:
        ap.error(str(exc))
    if ns.scenarios < 1 or ns.jobs < 1 or not 1 <= ns.speedup <= 100:
        ap.error("--scenarios and --jobs must be >= 1, --speedup within 1..100")
    if ns.jobs > blocks_available():
        ap.error(f"--jobs {ns.jobs}: ports for only {blocks_available()} below the kernel's ephemeral range")
    host = machine()
    t0 = time.monotonic()
    own_rss = [rss_kb(os.getpid())]
    scenarios = [generate(s, ns.quick) for s in seeds]
    tmp = tempfile.TemporaryDirectory(prefix="soak-") if ns.keep is None else None
    base = Path(tmp.name) if tmp is not None else ns.keep
    results = []

    def report(r: dict) -> None:
        results.append(r)
        own_rss.append(rss_kb(os.getpid()))
        status = "ok" if not r["violations"] and not r["uploads"]["wrong"] else "VIOLATION"
        print(f"[{len(results)}/{len(scenarios)}] {status} {r['scenario']}: "
              f"{r.get('finished', '?')}; uploads {r['uploads']['succeeded']}/"
              f"{r['uploads']['attempted']}; {r['wall_s']:.0f} s", flush=True)
        for v in r["violations"] + r["uploads"]["why_wrong"]:
            print(f"    {v}", flush=True)
        for v in r.get("not_judged", []):
            print(f"    (overloaded: clock {r['clock_ratio']:.2f}, answers up to "
                  f"{r['rtt_mission_s']['max']:.1f} s late; not judged) {v}", flush=True)

    # One process per job, not threads: a scenario's read-back link times the
    # vehicles' answers, and another scenario's tlog parse holding the GIL
    # would pass for a slow vehicle.
    try:
        with ProcessPoolExecutor(max_workers=ns.jobs, mp_context=multiprocessing.get_context("fork")) as pool:
            futures = [pool.submit(run_scenario, sc, ns.speedup, base / f"s{sc.seed}") for sc in scenarios]
            for fut in as_completed(futures):
                report(fut.result())
    finally:
        if tmp is not None:
            tmp.cleanup()
    up = {k: sum(r["uploads"][k] for r in results)
          for k in ("attempted", "succeeded", "failed_cleanly", "wrong", "unverified")}
    violations = sum(len(r["violations"]) for r in results)
    overloaded = [r for r in results if r.get("overloaded")]
    ratios = sorted(r.get("clock_ratio", 1.0) for r in results)
    growth = (own_rss[-1] - own_rss[0]) / 1024
    lines = [
        f"scenarios run: {len(results)} (seed {ns.seed}, speedup {ns.speedup:g}, "
        f"{time.monotonic() - t0:.0f} s wall, {ns.jobs} at once; a scenario median "
        f"{_median([r['wall_s'] for r in results]):.0f} s, longest {max(r['wall_s'] for r in results):.0f} s)",
        f"lossy links: {sum(s.loss > 0 for s in scenarios)}; in the runs (not just scripted): "
        + ", ".join(f"{k.replace('_', ' ')} {sum(r.get('events', {}).get(k, 0) for r in results)}"
                    for k in ("kills", "revivals", "landings", "link_losses")),
        f"uploads attempted: {up['attempted']}, succeeded: {up['succeeded']}, "
        f"failed cleanly: {up['failed_cleanly']}, wrong: {up['wrong']} (must be 0), "
        f"not read back: {up['unverified']}",
    ]
    others = other_figures(ns.seed) if not ns.quick else [
        ("fuzz, bad files, forged commands", "not run with --quick (tests/test_fuzz_sockets.py, "
         "tests/test_mission_xml.py and tests/test_signing.py run them in the suite)")]
    lines += [f"{label}: {value}" for label, value in others]
    lines += [f"invariant violations: {violations} (must be 0)",
              f"SITL clock held: median {ratios[len(ratios) // 2]:.2f} of the speedup, worst "
              f"{ratios[0]:.2f}; vehicle answer time (mission s) median "
              f"{_median([r.get('rtt_mission_s', {}).get('p50', 0) for r in results]):.2f}, worst "
              f"{max(r.get('rtt_mission_s', {}).get('max', 0) for r in results):.2f}",
              f"overloaded runs (clock < {OVERLOADED:.0%} or an answer > {OVERLOAD_RTT:g} s late; "
              f"finishing not judged, safety still judged): {len(overloaded)}, with "
              f"{sum(len(r['not_judged']) for r in overloaded)} unjudged stuck/unfinished",
              f"soak driver memory: {own_rss[0] / 1024:.0f} MB -> {own_rss[-1] / 1024:.0f} MB "
              f"({growth:+.0f} MB)",
              f"machine: {host['cpu']}, {host['cores_usable']} of {host['cores']} cores usable, "
              f"Python {host['python']}, load {host['loadavg_at_start']}"]
    print("\n".join(["", "== soak =="] + lines), flush=True)
    ns.json.parent.mkdir(parents=True, exist_ok=True)
    ns.json.write_text(json.dumps({"summary": lines, "uploads": up, "violations": violations,
                                   "machine": host, "scenarios": results}, indent=1))
    return 0 if violations == 0 and up["wrong"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
