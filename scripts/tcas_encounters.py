"""Fly seeded TCAS encounters with the built-in SITL over MAVLink, TCAS off
and on, and print per encounter class the closest approach, the losses of
separation, the risk ratio, unnecessary advisories and sense reversals.

Each batch of encounters is one mission file (planner.encounters: no tasks,
one standby point per aircraft placed so that the paths from the parking
spots meet) flown by two separate processes talking MAVLink 2 over UDP on
loopback: `python -m sitl` (the vehicles parked with --place) and
`python -m planner run` (the ordinary run path: standby missions, launches,
TCAS). The same batch is flown twice, with --no-tcas and without. What
happened is read from the planner's .tlog (the vehicles' own
GLOBAL_POSITION_INT) and its run summary (the advisories).

Separation is lost when two aircraft are within DMOD horizontally and ALIM
vertically at the same time (tracks interpolated at 20 Hz). An advisory is
unnecessary when the same encounter without TCAS kept separation; an
advisory brought two aircraft closer when, with TCAS, their closest 3-D
approach was nearer than without. Aims (issue 5): risk ratio
P(loss with TCAS) / P(loss without) < 0.05, no loss in any two-aircraft
encounter, no advisory that brings two aircraft closer.

The encounters are placed from flight profiles measured here on the SITL's
own vehicle code, in-process, with the mission the planner would upload (a
script may use both packages; the planner and the SITL never import each
other).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from planner.encounters import CLASSES, Encounter, generate, mission_xml, sitl_arguments  # noqa: E402
from planner.geo import GeoOrigin  # noqa: E402
from planner.mission.model import TcasSettings  # noqa: E402

HOME = (43.46223, 1.27289, 185.0)
LEG = 600.0                 # m from the parking spot to the standby point
LAUNCH_INTERVAL = 4.0       # s between launches (the mission file's launch_interval)
LATENCY = 0.3               # s the planner's upload and commands add to each launch (measured)
SAMPLE = 0.05               # s between interpolated samples of the tracks


# ------------------------------------------------------------------ flight profiles
class SitlProfiles:
    """Where a built-in SITL vehicle is t s after the planner launches it,
    measured by flying the planner's own standby mission on the SITL's
    vehicle code in-process (no sockets: this only places the encounters)."""

    leg = LEG

    def __init__(self, launch_interval: float = LAUNCH_INTERVAL, latency: float = LATENCY) -> None:
        self.launch_interval = launch_interval
        self.latency = latency

    @staticmethod
    @lru_cache(maxsize=None)
    def _flight(kind: str, alt: float) -> tuple[np.ndarray, float]:
        from pymavlink.dialects.v20 import ardupilotmega as mav

        from planner.mission.xmlio import parse_mission
        from planner.profiles import ARDUCOPTER, ARDUPLANE
        from planner.runtime.missions import TAKEOFF_ALTITUDE, MissionBuilder
        from sitl.fleet import Fleet
        from sitl.geo import Geo
        from sitl.testing import FakeGCS

        xml = (f'<mission name="cal"><home lat="{HOME[0]}" lon="{HOME[1]}" alt="{HOME[2]}"/>'
               '<settings cruise_altitude="60" loiter_radius="60"/><waypoints>'
               f'<waypoint name="HOME" x="0" y="0" alt="0"/><waypoint name="SB" x="0" y="{LEG}" alt="{alt}"/>'
               f'</waypoints><fleet><aircraft name="a" sysid="1" type="{kind}" standby="SB" '
               'cruise_speed="15"/></fleet></mission>')
        mission = parse_mission(xml.encode(), "calibration.xml")
        profile = ARDUPLANE if kind == "fixedwing" else ARDUCOPTER
        plan = MissionBuilder(mission, GeoOrigin(*HOME)).standby(mission.aircraft[0], profile, takeoff=True)
        fleet = Fleet(Geo(*HOME), [kind], places=[(0.0, 0.0, 0.0)])
        v, gcs = fleet.vehicles[0], FakeGCS()

        def send(msg):
            return v.handle(gcs.wire(msg), fleet.t)

        send(mav.MAVLink_mission_count_message(1, 1, len(plan.items), 0))
        for seq, item in enumerate(plan.items):
            send(item.to_message(1, 1, seq))
        for txn in profile.launch(1, TAKEOFF_ALTITUDE):
            for msg in txn.start(fleet.t):
                send(msg)
        t0, rows, started, climb = fleet.t, [], not profile.climbs_before_mission, 0.0
        while fleet.t - t0 < 90.0:
            fleet.advance_to(fleet.t + 0.1)
            k = v.ap.kin
            rows.append((fleet.t - t0, k.y, k.x, k.z))      # heading north: along = y, right = x
            if not started and k.z >= 0.8 * TAKEOFF_ALTITUDE:   # the controller's climb-then-start
                for txn in profile.start_mission(1, plan.first_seq):
                    for msg in txn.start(fleet.t):
                        send(msg)
                started, climb = True, fleet.t - t0 + 0.1   # + half the controller's 0.2 s poll
        return np.array(rows), climb

    def position(self, kind: str, alt: float, t: float) -> tuple[float, float, float]:
        r, _ = self._flight(kind, alt)
        return tuple(float(np.interp(t, r[:, 0], r[:, c])) for c in (1, 2, 3))   # type: ignore[return-value]

    def level_time(self, kind: str, alt: float) -> float:
        r, _ = self._flight(kind, alt)
        off = np.flatnonzero(np.abs(r[:, 3] - alt) >= 1.0)
        return float(r[off[-1] + 1, 0]) if len(off) else 0.0

    def time_at_altitude(self, kind: str, alt: float, z: float) -> float:
        r, _ = self._flight(kind, alt)
        side = np.sign(r[:, 3] - z)
        flips = np.flatnonzero(side[1:] != side[:-1])
        if not len(flips):
            raise ValueError(f"a {kind} flying to {alt} m never passes {z} m")
        k = flips[-1]                       # the last crossing: on its way to alt
        z0, z1 = r[k, 3], r[k + 1, 3]
        return float(r[k, 0] + (z - z0) / (z1 - z0) * (r[k + 1, 0] - r[k, 0]))

    def launch_gap(self, kind: str) -> float:
        climb = self._flight(kind, 60.0)[1] if kind == "multirotor" else 0.0
        return self.launch_interval + self.latency + climb


# ------------------------------------------------------------------ flying a batch
def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Flown:
    tcas: bool
    returncode: int
    tracks: dict[int, np.ndarray]          # sysid -> rows (t, x, y, alt)
    timeline: list[dict]
    summary: dict | None
    heard: dict[int, str] = field(default_factory=dict)   # sysid -> what its SITL vehicle heard
    wall: float = 0.0
    output: str = ""

    @property
    def failures(self) -> list[str]:
        """What kept aircraft from flying their part (a run to fly again)."""
        return [f"{e['subject']}: {e['text']}" for e in self.timeline
                if e["kind"] == "error" and ("launch failed" in e["text"] or "upload failed" in e["text"])]


def fly(encounters: list[Encounter], tcas: bool, speedup: float, out: Path, name: str,
        settings: str = "") -> Flown:
    out.mkdir(parents=True, exist_ok=True)
    mission_file = out / f"{name}.xml"
    mission_file.write_text(mission_xml(name, encounters, HOME, LAUNCH_INTERVAL, settings))
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT))
    t0 = time.monotonic()
    sitl = subprocess.Popen([sys.executable, "-m", "sitl", "--home", ",".join(map(str, HOME)),
                             "--speedup", str(speedup), "--gcs", f"udp:127.0.0.1:{port}",
                             "--api-port-base", "0", *sitl_arguments(encounters)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        planner = subprocess.run([sys.executable, "-m", "planner", "run", str(mission_file),
                                  "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(speedup),
                                  "--out", str(out), "--max-duration", "900", "--quiet",
                                  *([] if tcas else ["--no-tcas"])],
                                 cwd=ROOT, env=env, stdin=subprocess.DEVNULL, capture_output=True,
                                 text=True, timeout=600)
    finally:
        if sitl.poll() is None:
            sitl.send_signal(signal.SIGINT)
        try:
            sitl_out, _ = sitl.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            sitl.kill()
            sitl_out, _ = sitl.communicate()
    (out / f"{name}-sitl.txt").write_text(sitl_out)
    (out / f"{name}-planner.txt").write_text(planner.stdout + planner.stderr)
    heard = {}
    for line in sitl_out.splitlines():
        if " heard " in line and line.startswith("sitl: sysid="):
            sysid = int(line.split("sysid=")[1].split()[0])
            heard[sysid] = line.split(" heard ", 1)[1]
    summary_file = out / f"{name}-run.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    tracks = read_tracks(out / f"{name}.tlog") if (out / f"{name}.tlog").exists() else {}
    return Flown(tcas, planner.returncode, tracks, summary["timeline"] if summary else [], summary, heard,
                 time.monotonic() - t0, planner.stdout + planner.stderr + "\n--- sitl ---\n" + sitl_out)


def read_tracks(tlog: Path) -> dict[int, np.ndarray]:
    """Per sysid (t, x, y, alt) from the GLOBAL_POSITION_INT the vehicles sent."""
    from planner.link.tlog import read_tlog    # record by record: see its docstring
    origin = GeoOrigin(*HOME)
    rows: dict[int, list] = {}
    for stamp, m in read_tlog(tlog):
        if m.get_type() != "GLOBAL_POSITION_INT":
            continue
        x, y = origin.to_local(m.lat / 1e7, m.lon / 1e7)
        rows.setdefault(m.get_srcSystem(), []).append((stamp, x, y, m.relative_alt / 1000.0))
    return {s: np.array(r) for s, r in rows.items()}


# ------------------------------------------------------------------ analysis
@dataclass
class PairResult:
    horizontal: float        # m at the closest 3-D approach
    vertical: float
    distance: float          # closest 3-D approach, m
    lost: bool               # within DMOD horizontally and ALIM vertically at once
    min_vertical_inside: float   # least vertical separation while within DMOD (inf if never)


def pair_result(a: np.ndarray, b: np.ndarray, s: TcasSettings) -> PairResult | None:
    """Both airborne (above 10 m) on a common 20 Hz grid."""
    t0, t1 = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if t1 <= t0:
        return None
    t = np.arange(t0, t1, SAMPLE)
    pa = np.column_stack([np.interp(t, a[:, 0], a[:, c]) for c in (1, 2, 3)])
    pb = np.column_stack([np.interp(t, b[:, 0], b[:, c]) for c in (1, 2, 3)])
    air = (pa[:, 2] > 10.0) & (pb[:, 2] > 10.0)
    if not air.any():
        return None
    d = (pb - pa)[air]
    horiz = np.hypot(d[:, 0], d[:, 1])
    vert = np.abs(d[:, 2])
    dist = np.sqrt(horiz ** 2 + vert ** 2)
    k = int(np.argmin(dist))
    inside = horiz < s.dmod
    return PairResult(float(horiz[k]), float(vert[k]), float(dist[k]),
                      bool((inside & (vert < s.alim)).any()),
                      float(vert[inside].min()) if inside.any() else math.inf)


def advisories_by_pair(timeline: list[dict]) -> tuple[dict[tuple[int, int], int], dict[tuple[int, int], int]]:
    """(resolution advisories, sense reversals) per sysid pair, from the timeline."""
    ras: dict[tuple[int, int], int] = {}
    revs: dict[tuple[int, int], int] = {}
    for e in timeline:
        if e["kind"] != "tcas" or "/" not in e["subject"]:
            continue
        a, b = (int(n.removeprefix("ac")) for n in e["subject"].split("/"))
        key = (min(a, b), max(a, b))
        if e["text"].startswith("resolution advisory"):
            ras[key] = ras.get(key, 0) + 1
        elif e["text"].startswith("sense reversal"):
            revs[key] = revs.get(key, 0) + 1
    return ras, revs


@dataclass
class EncounterResult:
    encounter: Encounter
    off: dict[tuple[int, int], PairResult]
    on: dict[tuple[int, int], PairResult]
    ras: int
    unnecessary: int
    reversals: int
    closer: int

    @property
    def lost_off(self) -> bool:
        return any(p.lost for p in self.off.values())

    @property
    def lost_on(self) -> bool:
        return any(p.lost for p in self.on.values())


def analyse(encounters: list[Encounter], off: Flown, on: Flown, s: TcasSettings) -> list[EncounterResult]:
    ras, revs = advisories_by_pair(on.timeline)
    out = []
    for enc in encounters:
        r_off, r_on = {}, {}
        for key in enc.pairs:
            for flown, res in ((off, r_off), (on, r_on)):
                if key[0] in flown.tracks and key[1] in flown.tracks:
                    pr = pair_result(flown.tracks[key[0]], flown.tracks[key[1]], s)
                    if pr is not None:
                        res[key] = pr
        n_ra = sum(ras.get(k, 0) for k in enc.pairs)
        unnecessary = sum(ras.get(k, 0) for k in enc.pairs if k in r_off and not r_off[k].lost)
        closer = sum(1 for k in enc.pairs if ras.get(k) and k in r_off and k in r_on
                     and r_on[k].distance < r_off[k].distance - 1.0)
        out.append(EncounterResult(enc, r_off, r_on, n_ra, unnecessary, sum(revs.get(k, 0) for k in enc.pairs),
                                   closer))
    return out


def table(results: list[EncounterResult]) -> tuple[str, dict]:
    lines = [f"{'class':<21} {'n':>3} {'closest off':>12} {'closest on':>11} {'lost off':>9} {'lost on':>8} "
             f"{'risk ratio':>10} {'RAs':>4} {'unneeded':>8} {'reversals':>9} {'closer':>6}"]
    totals = {}
    classes = [c for c in CLASSES if any(r.encounter.cls == c for r in results)]
    for cls in classes + ["all"]:
        rs = [r for r in results if cls == "all" or r.encounter.cls == cls]
        c_off = [min((p.distance for p in r.off.values()), default=math.nan) for r in rs]
        c_on = [min((p.distance for p in r.on.values()), default=math.nan) for r in rs]
        lo, ln = sum(r.lost_off for r in rs), sum(r.lost_on for r in rs)
        ratio = (ln / lo) if lo else math.nan
        row = {"n": len(rs), "closest_off_min": float(np.nanmin(c_off)), "closest_on_min": float(np.nanmin(c_on)),
               "closest_off_median": float(np.nanmedian(c_off)), "closest_on_median": float(np.nanmedian(c_on)),
               "lost_off": lo, "lost_on": ln, "risk_ratio": ratio, "ras": sum(r.ras for r in rs),
               "unnecessary": sum(r.unnecessary for r in rs), "reversals": sum(r.reversals for r in rs),
               "closer": sum(r.closer for r in rs)}
        totals[cls] = row
        if cls == "all":
            lines.append("-" * len(lines[0]))
        lines.append(f"{cls:<21} {row['n']:>3} {row['closest_off_min']:>5.1f}/{row['closest_off_median']:<6.1f}"
                     f" {row['closest_on_min']:>5.1f}/{row['closest_on_median']:<5.1f} {lo:>9} {ln:>8} "
                     f"{ratio:>10.3f} {row['ras']:>4} {row['unnecessary']:>8} {row['reversals']:>9} "
                     f"{row['closer']:>6}")
    return "\n".join(lines), totals


def batches(encounters: list[Encounter], max_aircraft: int) -> list[list[Encounter]]:
    out: list[list[Encounter]] = [[]]
    for e in encounters:
        if out[-1] and sum(len(x.flights) for x in out[-1]) + len(e.flights) > max_aircraft:
            out.append([])
        out[-1].append(e)
    return out


def renumber(batch: list[Encounter]) -> list[Encounter]:
    """Sysids from 1 within a batch (each batch is its own SITL and mission)."""
    from dataclasses import replace
    first = batch[0].flights[0].sysid - 1
    return [replace(e, flights=tuple(replace(f, sysid=f.sysid - first) for f in e.flights)) for e in batch]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--per-class", type=int, default=3, help="encounters of each class (default 3)")
    ap.add_argument("--classes", default=",".join(CLASSES), help="comma separated, from: " + ", ".join(CLASSES))
    ap.add_argument("--speedup", type=float, default=10.0,
                    help="SITL and planner speedup (default 10: launch timing, and so the geometry, holds under load)")
    ap.add_argument("--batch", type=int, default=12, help="aircraft per SITL/planner run (default 12)")
    ap.add_argument("--attempts", type=int, default=3,
                    help="fly a batch again when an aircraft could not be launched (default 3)")
    ap.add_argument("--out", default=str(ROOT / "out" / "tcas_encounters"))
    ns = ap.parse_args(argv)
    from bench_sitl import machine
    mach = machine()
    print(f"tcas_encounters: {mach['cpu']}, {mach['cores']} cores, Python {mach['python']}, "
          f"load {[round(x, 2) for x in mach['loadavg_at_start']]}; seed {ns.seed}, speedup {ns.speedup:g}",
          flush=True)
    classes = [c.strip() for c in ns.classes.split(",") if c.strip()]
    profiles = SitlProfiles()
    encounters = generate(ns.seed, classes, ns.per_class, profiles)
    settings = TcasSettings()
    out = Path(ns.out)
    results: list[EncounterResult] = []
    t_start = time.monotonic()
    for k, batch in enumerate(batches(encounters, ns.batch)):
        batch = renumber(batch)
        flown = {}
        for tcas in (False, True):
            for attempt in range(1, ns.attempts + 1):
                flown[tcas] = f = fly(batch, tcas, ns.speedup, out, f"batch{k:02d}-{'on' if tcas else 'off'}")
                if f.returncode == 0 and f.tracks and not f.failures:
                    break
                # not an encounter result: an aircraft never got its mission (a starved machine)
                print(f"batch {k} TCAS {'on' if tcas else 'off'} attempt {attempt}: planner exit "
                      f"{f.returncode}; {'; '.join(f.failures[:3]) or f.output[-500:]}", file=sys.stderr)
            else:
                print(f"batch {k}: not flown after {ns.attempts} attempts", file=sys.stderr)
                return 1
        results += analyse(batch, flown[False], flown[True], settings)
        print(f"batch {k}: {len(batch)} encounters, {sum(len(e.flights) for e in batch)} aircraft, "
              f"{flown[False].wall:.0f} s + {flown[True].wall:.0f} s wall", flush=True)
    text, totals = table(results)
    print(text)
    all_ = totals["all"]
    two = [r for r in results if len(r.encounter.flights) == 2]
    print(f"aims: risk ratio {all_['risk_ratio']:.3f} (< 0.05); two-aircraft losses with TCAS "
          f"{sum(r.lost_on for r in two)} (0); advisories that brought aircraft closer {all_['closer']} (0); "
          f"{time.monotonic() - t_start:.0f} s wall")
    (out / "results.json").write_text(json.dumps({
        "machine": mach, "seed": ns.seed, "speedup": ns.speedup, "totals": totals,
        "encounters": [{"index": r.encounter.index, "class": r.encounter.cls, "miss": r.encounter.miss,
                        "dz": r.encounter.dz, "lost_off": r.lost_off, "lost_on": r.lost_on, "ras": r.ras,
                        "off": {f"{a}-{b}": vars(p) for (a, b), p in r.off.items()},
                        "on": {f"{a}-{b}": vars(p) for (a, b), p in r.on.items()}} for r in results]},
        indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
