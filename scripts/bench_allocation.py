"""Benchmark planner.routing against exact and strong baselines on seeded
random instances: compute time and cost gap, several seeds per size (mean
and worst gap), both objectives. Prints a table, the aims met or not and
the machine; writes out/bench_allocation.json. Options: --help.

Rows:
- one task per aircraft (tasks <= aircraft): the paper's greedy (the
  planner's default) and ``one_per_vehicle="optimal"``, both against the
  exact assignment (scipy linear_sum_assignment). Gap on seconds flown, only
  over seeds where both serve the same number of tasks (the greedy can
  serve fewer: a multirotor may take the one task a fixed wing could do);
  the served counts are printed.
- several tasks per aircraft, small: against the exact optimum (enumeration).
- several tasks per aircraft, large: against OR-Tools given 100x our wall
  time on the same instance in the same run (so machine load hits both).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import sys
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from planner.baselines import exact_plan, optimal_pairs, paper_total, strong_plan  # noqa: E402
from planner.routing import Objective, Vehicle, Work, paper_greedy, plan_fleet  # noqa: E402

W = 60.0   # priority_weight, the mission default
SIZES = [(3, 2, "paper"), (5, 5, "paper"), (10, 10, "paper"), (30, 25, "paper"),
         (2, 6, "exact"), (3, 7, "exact"),
         (10, 30, "strong"), (30, 100, "strong"), (100, 300, "strong"), (100, 1000, "strong")]
AIM_GAP_PCT = 5.0
AIM_BIG_S = 1.0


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
    """(result, wall ms, CPU ms of this process)."""
    c, t = time.process_time(), time.perf_counter()
    out = fn(*a, **k)
    return out, (time.perf_counter() - t) * 1000.0, (time.process_time() - c) * 1000.0


def flight(plan, works) -> float:
    """The time part of the cost (the −weight·Σp of served tasks removed),
    so gaps are relative to seconds flown, not to an arbitrary offset."""
    served = {n for r in plan.routes.values() for n in r}
    return plan.cost + W * sum(w.priority for w in works if w.name in served)


def machine() -> dict:
    """CPU, cores, versions, load, and a reference loop's time (10 µs on an
    idle recent x86 core): figures from a loaded machine scale with it."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info = {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "loadavg": [round(x, 2) for x in os.getloadavg()],
            "ref_loop_us": round(min(timeit.repeat("sum(range(1000))", number=200, repeat=5))
                                 / 200 * 1e6, 1)}
    for mod in ("numpy", "scipy", "ortools"):
        try:
            info[mod] = __import__(mod).__version__
        except ImportError:
            info[mod] = None
    return info


def one_per_vehicle_row(vs, ws, seed) -> dict:
    """The paper's greedy and the optimal option against the exact assignment."""
    pairs, ours_ms, ours_cpu = timed(paper_greedy, vs, ws, W)
    best, base_ms, _ = timed(optimal_pairs, vs, ws, W)
    opt_plan = plan_fleet(vs, ws, Objective.MINISUM, W, one_per_vehicle="optimal")
    index = {v.name: i for i, v in enumerate(vs)}
    wdex = {w.name: j for j, w in enumerate(ws)}
    opt = [(index[v], wdex[r[0]]) for v, r in opt_plan.routes.items() if r]

    def seconds(ps):     # Σ paper cost with the priority bonus added back
        return paper_total(vs, ws, ps, W) + W * sum(ws[j].priority for _, j in ps)
    base = seconds(best)
    return dict(ours_ms=ours_ms, ours_cpu_ms=ours_cpu, base_ms=base_ms,
                baseline="linear_sum_assignment",
                ours=seconds(pairs), base=base, optimal_mode=seconds(opt),
                served=(len(pairs), len(best)), optimal_mode_served=len(opt))


def routing_row(vs, ws, obj, kind, strong_cap) -> dict:
    plan, ours_ms, ours_cpu = timed(plan_fleet, vs, ws, obj, W)
    if kind == "exact":
        base, base_ms, _ = timed(exact_plan, vs, ws, obj, W)
        name = "exact (enumeration)"
    else:
        limit = max(0.01, 100 * ours_ms / 1000)
        if strong_cap is not None:
            limit = min(limit, strong_cap)
        base, base_ms, base_cpu = timed(strong_plan, vs, ws, obj, W, time_limit=limit)
        name = "OR-Tools, limit 100x our wall" if strong_cap is None else f"OR-Tools, capped {strong_cap:g} s"
        # what it really had, measured (it runs in this process, so its CPU
        # time is ours to read): wall against wall, CPU against CPU
        extra = dict(base_cpu_ms=base_cpu, had_wall=base_ms / ours_ms, had_cpu=base_cpu / ours_cpu)
    row = dict(ours_ms=ours_ms, ours_cpu_ms=ours_cpu, base_ms=base_ms, baseline=name,
               ours=flight(plan, ws), base=flight(base, ws),
               served=(len(ws) - len(plan.unassigned), len(ws) - len(base.unassigned)))
    if kind != "exact":
        row.update(extra)
    return row


def gap(a: float, b: float) -> float:
    return 100.0 * (a - b) / abs(b) if b else 0.0


def summarise(rows: list[dict]) -> list[dict]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["size"], r["objective"]), []).append(r)
    out = []
    for (size, obj), rs in groups.items():
        same = [r for r in rs if r["served"][0] == r["served"][1]]
        g = [gap(r["ours"], r["base"]) for r in same]
        s = dict(size=size, objective=obj, seeds=len(rs), baseline=rs[0]["baseline"],
                 ours_ms_max=max(r["ours_ms"] for r in rs),
                 ours_cpu_ms_max=max(r["ours_cpu_ms"] for r in rs),
                 base_ms_max=max(r["base_ms"] for r in rs),
                 served=f"{sum(r['served'][0] for r in rs)}/{sum(r['served'][1] for r in rs)}",
                 gap_mean=sum(g) / len(g) if g else None, gap_max=max(g) if g else None)
        if "had_wall" in rs[0]:
            s["had_wall"] = (min(r["had_wall"] for r in rs), max(r["had_wall"] for r in rs))
            s["had_cpu"] = (min(r["had_cpu"] for r in rs), max(r["had_cpu"] for r in rs))
        if "optimal_mode" in rs[0]:
            og = [gap(r["optimal_mode"], r["base"]) for r in rs]
            s["optimal_mode_gap_max"] = max(og)
            s["optimal_mode_served"] = f"{sum(r['optimal_mode_served'] for r in rs)}/" \
                                       f"{sum(r['served'][1] for r in rs)}"
        out.append(s)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5, help="instances per size up to 100 tasks")
    ap.add_argument("--large-seeds", type=int, default=3, help="instances per size above 100 tasks")
    ap.add_argument("--strong-cap", type=float, default=None,
                    help="cap OR-Tools' time (s) below 100x ours, for a quick look; "
                         "the aim is only judged without it")
    ap.add_argument("--max-tasks", type=int, default=1000, help="skip sizes with more tasks")
    ap.add_argument("--min-tasks", type=int, default=0, help="skip sizes with fewer tasks")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench_allocation.json"))
    args = ap.parse_args()
    info = machine()
    started = time.perf_counter()
    rows = []
    for nv, nw, kind in SIZES:
        if not args.min_tasks <= nw <= args.max_tasks:
            continue
        objectives = ["paper"] if kind == "paper" else list(Objective)
        for obj in objectives:
            for seed in range(args.seeds if nw <= 100 else args.large_seeds):
                vs, ws = instance(nv, nw, 1000 * nv + nw + seed)
                if kind == "paper":
                    row = one_per_vehicle_row(vs, ws, seed)
                else:
                    row = routing_row(vs, ws, obj, kind, args.strong_cap)
                row.update(size=f"{nv}x{nw}", objective=obj if kind == "paper" else obj.value,
                           seed=seed)
                rows.append(row)
                print(f"  {row['size']:>9} {row['objective']:7} seed {seed}: ours {row['ours_ms']:8.1f} ms "
                      f"(CPU {row['ours_cpu_ms']:7.1f}) gap {gap(row['ours'], row['base']):+6.2f} % "
                      f"served {row['served']}"
                      + (f" OR-Tools had {row['had_wall']:.0f}x wall, {row['had_cpu']:.0f}x CPU"
                         if "had_wall" in row else ""), file=sys.stderr, flush=True)
    summary = summarise(rows)
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}, scipy {info['scipy']}, ortools {info['ortools']}; "
          f"load average {info['loadavg']}, reference loop {info['ref_loop_us']} µs "
          f"(about 10 µs idle); bench took {time.perf_counter() - started:.0f} s")
    print(f"{'size':>9} {'objective':9} {'seeds':>5} {'ours ms':>9} {'CPU ms':>8} {'baseline':26} "
          f"{'base ms':>9} {'served':>9} {'gap % mean':>10} {'worst':>7}")
    for s in summary:
        gm = "-" if s["gap_mean"] is None else f"{s['gap_mean']:.2f}"
        gx = "-" if s["gap_max"] is None else f"{s['gap_max']:.2f}"
        print(f"{s['size']:>9} {s['objective']:9} {s['seeds']:5} {s['ours_ms_max']:9.1f} "
              f"{s['ours_cpu_ms_max']:8.1f} {s['baseline']:26} {s['base_ms_max']:9.1f} "
              f"{s['served']:>9} {gm:>10} {gx:>7}"
              + (f"   OR-Tools had {s['had_wall'][0]:.0f}-{s['had_wall'][1]:.0f}x our wall time, "
                 f"{s['had_cpu'][0]:.0f}-{s['had_cpu'][1]:.0f}x our CPU time" if "had_wall" in s else "")
              + (f"   optimal option: worst {s['optimal_mode_gap_max']:.2f} %, served "
                 f"{s['optimal_mode_served']}" if "optimal_mode_gap_max" in s else ""))
    aims = aims_met(summary, args.strong_cap)
    print("aims: " + "; ".join(f"{k}: {v}" for k, v in aims.items()))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(machine=info, summary=summary, aims=aims, runs=rows), indent=1))
    print(f"wrote {out}")
    return 0


def aims_met(summary: list[dict], strong_cap: float | None) -> dict[str, str]:
    """The issue's three aims, judged on this run's worst cases."""
    paper = [s for s in summary if s["objective"] == "paper"]
    routing = [s for s in summary if s["objective"] != "paper" and s["gap_max"] is not None]
    big = [s for s in summary if s["size"] == "100x1000"]
    aims = {}
    if paper:
        worst = max(abs(s["optimal_mode_gap_max"]) for s in paper)
        greedy = max((s["gap_max"] for s in paper if s["gap_max"] is not None), default=0.0)
        aims["0 % where one task per aircraft is exact"] = (
            f"{'yes' if worst < 1e-9 else 'NO'} with one_per_vehicle='optimal' "
            f"(paper's greedy, the default: worst {greedy:.1f} %)")
    if routing:
        worst = max(routing, key=lambda s: s["gap_max"])
        ok = worst["gap_max"] < AIM_GAP_PCT
        aims[f"< {AIM_GAP_PCT:g} % against exact / OR-Tools at 100x our time"] = (
            f"{'yes' if ok else 'NO'} (worst {worst['gap_max']:.2f} % at {worst['size']} "
            f"{worst['objective']}"
            + (f"; OR-Tools capped at {strong_cap:g} s: see the baseline column for the "
               f"time ratio it really had" if strong_cap else "") + ")")
    if big:
        cpu = max(s["ours_cpu_ms_max"] for s in big) / 1000
        wall = max(s["ours_ms_max"] for s in big) / 1000
        aims[f"100 x 1000 under {AIM_BIG_S:g} s"] = (
            f"{'yes' if cpu < AIM_BIG_S else 'NO'} (CPU {cpu:.2f} s, wall {wall:.2f} s)")
    return aims


if __name__ == "__main__":
    raise SystemExit(main())
