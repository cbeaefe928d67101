"""Benchmark planner.routing against exact and strong baselines on seeded
random instances: compute time and cost gap. Prints a table and the machine,
writes out/bench_allocation.json. Options: --help."""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from planner.baselines import (  # noqa: E402
    exact_plan, optimal_pairs, paper_total, strong_plan,
)
from planner.routing import Objective, Vehicle, Work, paper_greedy, plan_fleet  # noqa: E402

W = 60.0   # priority_weight, the mission default


def instance(nv: int, nw: int, seed: int, area: float = 5000.0) -> tuple[list[Vehicle], list[Work]]:
    """Mixed fleet (1 in 3 a multirotor), survey-like tasks (entry != exit,
    200-1500 m of lanes), 1 in 4 tasks multirotor-only, priorities 0-2."""
    rng = random.Random(seed)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, area), rng.uniform(0, area)),
                  rng.choice([12.0, 15.0, 20.0]),
                  frozenset({"multirotor"} if i % 3 == 0 else {"fixedwing"}))
          for i in range(nv)]
    ws = []
    for j in range(nw):
        e = (rng.uniform(0, area), rng.uniform(0, area))
        x = (e[0] + rng.uniform(-300, 300), e[1] + rng.uniform(-300, 300))
        ws.append(Work(f"w{j}", e, x, length=rng.uniform(200, 1500),
                       priority=float(rng.choice([0, 1, 2])),
                       needs=frozenset({"multirotor"}) if j % 4 == 0 else frozenset()))
    return vs, ws


def timed(fn, *a, **k):
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, (time.perf_counter() - t) * 1000.0


def flight(plan, works) -> float:
    """The time part of the cost (the −weight·Σp of served tasks removed),
    so gaps are relative to seconds flown, not to an arbitrary offset."""
    served = {n for r in plan.routes.values() for n in r}
    return plan.cost + W * sum(w.priority for w in works if w.name in served)


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info = {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}
    for mod in ("numpy", "scipy", "ortools"):
        try:
            info[mod] = __import__(mod).__version__
        except ImportError:
            info[mod] = None
    return info


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=3, help="instances per size")
    ap.add_argument("--strong-cap", type=float, default=20.0,
                    help="max seconds for OR-Tools per instance (else 100x ours)")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench_allocation.json"))
    args = ap.parse_args()
    rows = []
    sizes = [(3, 2, "lsa"), (5, 5, "lsa"), (10, 10, "lsa"), (3, 7, "exact"),
             (10, 30, "strong"), (30, 100, "strong"), (100, 300, "strong"), (100, 1000, "strong")]
    for nv, nw, kind in sizes:
        objectives = [Objective.MINISUM] if nw <= nv or nw >= 300 else list(Objective)
        for obj in objectives:
            for seed in range(args.seeds):
                vs, ws = instance(nv, nw, 1000 * nv + nw + seed)
                if kind == "lsa":
                    # the paper's problem: our answer is its greedy; base = exact LSA
                    pairs, ours_ms = timed(paper_greedy, vs, ws, W)
                    best, base_ms = timed(optimal_pairs, vs, ws, W)
                    ours_c, base_c = paper_total(vs, ws, pairs, W), paper_total(vs, ws, best, W)
                    opt_plan = plan_fleet(vs, ws, obj, W, one_per_vehicle="optimal")
                    opt_c = paper_total(vs, ws, [(int(v[1:]), int(r[0][1:]))
                                                 for v, r in opt_plan.routes.items() if r], W)
                    # gap on seconds flown (the priority bonus removed), same
                    # number of tasks served or the gap is not comparable
                    bonus = lambda ps: W * sum(ws[w].priority for _, w in ps)  # noqa: E731
                    ours_c, opt_c = ours_c + bonus(pairs), opt_c + bonus(best)
                    base_c = base_c + bonus(best)
                    denom = abs(base_c) or 1.0
                    rows.append(dict(size=f"{nv}x{nw}", objective="paper", seed=seed,
                                     ours_ms=ours_ms, baseline="linear_sum_assignment",
                                     base_ms=base_ms, ours=ours_c, base=base_c,
                                     gap_pct=100 * (ours_c - base_c) / denom,
                                     optimal_mode_gap_pct=100 * (opt_c - base_c) / denom,
                                     served=(len(pairs), len(best))))
                    continue
                plan, ours_ms = timed(plan_fleet, vs, ws, obj, W)
                if kind == "exact":
                    base, base_ms = timed(exact_plan, vs, ws, obj, W)
                    name = "exact (enumeration)"
                else:
                    limit = min(args.strong_cap, max(1.0, 100 * ours_ms / 1000))
                    base, base_ms = timed(strong_plan, vs, ws, obj, W, time_limit=limit)
                    name = f"OR-Tools GLS {limit:.0f}s"
                o, b = flight(plan, ws), flight(base, ws)
                rows.append(dict(size=f"{nv}x{nw}", objective=obj.value, seed=seed,
                                 ours_ms=ours_ms, baseline=name, base_ms=base_ms,
                                 ours=o, base=b, gap_pct=100 * (o - b) / abs(b),
                                 served=(len(ws) - len(plan.unassigned),
                                         len(ws) - len(base.unassigned))))
                print(f"  {rows[-1]['size']:>9} {obj.value:7} seed {seed}: ours {ours_ms:8.1f} ms "
                      f"gap {rows[-1]['gap_pct']:+6.2f} %", file=sys.stderr, flush=True)
    info = machine()
    print(f"machine: {info}")
    print(f"{'size':>9} {'objective':9} {'ours ms':>9} {'baseline':24} {'base ms':>9} "
          f"{'gap % mean':>10} {'gap % max':>9}")
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["size"], r["objective"]), []).append(r)
    summary = []
    for (size, obj), rs in groups.items():
        g = [r["gap_pct"] for r in rs]
        s = dict(size=size, objective=obj, ours_ms=max(r["ours_ms"] for r in rs),
                 baseline=rs[0]["baseline"], base_ms=max(r["base_ms"] for r in rs),
                 gap_mean=sum(g) / len(g), gap_max=max(g))
        if "optimal_mode_gap_pct" in rs[0]:
            s["optimal_mode_gap_max"] = max(r["optimal_mode_gap_pct"] for r in rs)
        summary.append(s)
        print(f"{size:>9} {obj:9} {s['ours_ms']:9.1f} {s['baseline']:24} {s['base_ms']:9.1f} "
              f"{s['gap_mean']:10.2f} {s['gap_max']:9.2f}"
              + (f"   (one_per_vehicle='optimal': {s['optimal_mode_gap_max']:.2f} %)"
                 if "optimal_mode_gap_max" in s else ""))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(machine=info, summary=summary, runs=rows), indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
