"""One TCAS cycle (Tcas.step) for fleets of 100 and 1000 aircraft.

The fleet flies straight at 10-25 m/s in random directions at 40-140 m over
a square sized for a given density (default 10 aircraft per km^2, a crowded
sky for small UAVs), so that some pairs are in traffic or resolution
advisories; between cycles it moves on by the TCAS period, and the same
Tcas object carries its pair states from cycle to cycle, as in a run. The
figure is the median wall time of one step over the repeats.
Aims (issue 5): under 2 ms for 100 aircraft, under 50 ms for 1000.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from bench_sitl import machine  # noqa: E402
from planner.mission.model import TcasSettings  # noqa: E402
from planner.tcas import Tcas, Track  # noqa: E402

AIMS_MS = {100: 2.0, 1000: 50.0}


def fleet(n: int, density_per_km2: float, seed: int):
    rng = np.random.default_rng(seed)
    side = 1000.0 * np.sqrt(n / density_per_km2)
    pos = np.column_stack([rng.uniform(0, side, n), rng.uniform(0, side, n), rng.uniform(40, 140, n)])
    heading = rng.uniform(0, 2 * np.pi, n)
    speed = rng.uniform(10, 25, n)
    vel = np.column_stack([speed * np.sin(heading), speed * np.cos(heading), rng.normal(0, 0.5, n)])
    return pos, vel


def tracks(pos: np.ndarray, vel: np.ndarray) -> list[Track]:
    return [Track(i + 1, (float(p[0]), float(p[1]), float(p[2])), (float(v[0]), float(v[1]), float(v[2])),
                  0.2, 80.0) for i, (p, v) in enumerate(zip(pos, vel))]


def bench(n: int, repeats: int, density: float, seed: int) -> dict:
    s = TcasSettings()
    pos, vel = fleet(n, density, seed)
    tcas = Tcas(s)
    times, ras, tas = [], [], 0
    for k in range(repeats + 3):
        tr = tracks(pos, vel)
        t0 = time.perf_counter()
        d = tcas.step(k * s.period, tr)
        dt = time.perf_counter() - t0
        if k >= 3:                       # the first cycles warm caches and the pair table
            times.append(dt)
            ras.append(len(d.advisories))
            tas += len(d.new_ta)
        pos = pos + vel * s.period
    med = statistics.median(times) * 1000
    return {"aircraft": n, "density_per_km2": density, "repeats": repeats,
            "median_ms": round(med, 3), "p90_ms": round(float(np.percentile(times, 90)) * 1000, 3),
            "aircraft_in_resolution_mean": round(statistics.mean(ras), 1), "new_traffic_advisories": tas,
            "aim_ms": AIMS_MS.get(n), "met": med < AIMS_MS[n] if n in AIMS_MS else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="100,1000", help="fleet sizes, comma separated")
    ap.add_argument("--repeats", type=int, default=41)
    ap.add_argument("--density", type=float, default=10.0, help="aircraft per km^2")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", default=str(ROOT / "out" / "bench_tcas.json"))
    ns = ap.parse_args(argv)
    mach = machine()
    print(f"bench_tcas: {mach['cpu']}, {mach['cores']} cores ({mach['cores_usable']} usable), "
          f"Python {mach['python']}, numpy {mach['numpy']}, load {mach['loadavg_at_start']}")
    rows = []
    print(f"{'aircraft':>8} {'median_ms':>10} {'p90_ms':>8} {'in_RA':>6} {'aim_ms':>7} met")
    for n in (int(x) for x in ns.sizes.split(",")):
        r = bench(n, ns.repeats, ns.density, ns.seed)
        rows.append(r)
        print(f"{r['aircraft']:>8} {r['median_ms']:>10.3f} {r['p90_ms']:>8.3f} "
              f"{r['aircraft_in_resolution_mean']:>6} {r['aim_ms'] or '-':>7} {r['met']}")
    out = Path(ns.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": mach, "runs": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
