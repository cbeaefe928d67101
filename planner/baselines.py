"""Baselines for planner.routing, so its quality is measured, not claimed.

- ``optimal_assignment``: the exact optimum of the paper's problem (one task
  per aircraft, cost = travel to entry − weight · priority), by
  scipy.optimize.linear_sum_assignment. The paper's greedy is not exact; this
  says by how much.
- ``exact_plan``: every assignment and every order, for tiny instances
  (a lower bound for the routing heuristic: nothing can beat it).
- ``strong_plan``: OR-Tools routing (parallel cheapest insertion, then
  guided local search) under a time limit, for large instances (optional
  dependency, extra ``bench``).

Every result is priced with routing.evaluate, the same yardstick as ours.
Pure: no I/O; strong_plan's time limit is the only clock, and it is the
solver's.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from planner.routing import (
    FleetPlan, Objective, Vehicle, Work, can_do, evaluate, one_task_feasible,
    paper_cost, route_timing,
)

# Larger than any sum of real costs, so serving one more task always wins.
_BIG = 1e12


def paper_total(vehicles: Sequence[Vehicle], works: Sequence[Work],
                pairs: Sequence[tuple[int, int]], priority_weight: float) -> float:
    """Σ of the paper's cost over (vehicle index, work index) pairs."""
    return float(sum(paper_cost(vehicles[v], works[w], priority_weight) for v, w in pairs))


def optimal_pairs(vehicles: Sequence[Vehicle], works: Sequence[Work],
                  priority_weight: float = 60.0) -> list[tuple[int, int]]:
    """One task per aircraft minimising Σ paper cost, most tasks served first
    (an impossible pair costs _BIG). (vehicle index, work index) pairs."""
    if not vehicles or not works:
        return []
    c = np.full((len(works), len(vehicles)), _BIG)
    for wi, w in enumerate(works):
        for vi, v in enumerate(vehicles):
            if one_task_feasible(v, w):
                c[wi, vi] = paper_cost(v, w, priority_weight)
    rows, cols = linear_sum_assignment(c)
    return sorted((int(v), int(w)) for w, v in zip(rows, cols) if c[w, v] < _BIG / 2)


def optimal_assignment(vehicles: Sequence[Vehicle], works: Sequence[Work],
                       objective: Objective = Objective.MINISUM,
                       priority_weight: float = 60.0, urgency: float = 0.0) -> FleetPlan:
    """optimal_pairs as a FleetPlan (priced by routing.evaluate)."""
    routes = {v.name: () for v in vehicles}
    for vi, wi in optimal_pairs(vehicles, works, priority_weight):
        routes[vehicles[vi].name] = (works[wi].name,)
    return evaluate(vehicles, works, routes, objective, priority_weight, urgency)


def exact_plan(vehicles: Sequence[Vehicle], works: Sequence[Work],
               objective: Objective = Objective.MINISUM,
               priority_weight: float = 60.0, urgency: float = 0.0,
               max_tasks: int = 8) -> FleetPlan:
    """The optimum by enumeration: for each aircraft every feasible ordered
    subset, kept as a Pareto front of (plan time, Σ p·done), then every way
    to split the tasks between aircraft. Most tasks served first, then
    lowest cost. Exponential: refuses more than ``max_tasks`` tasks."""
    n = len(works)
    if n > max_tasks:
        raise ValueError(f"exact_plan: {n} tasks > max_tasks={max_tasks}")
    options: list[dict[int, list[tuple[float, float, tuple[int, ...]]]]] = []
    for v in vehicles:
        able = [j for j in range(n) if can_do(v, works[j])]
        opts: dict[int, list[tuple[float, float, tuple[int, ...]]]] = {0: [(0.0, 0.0, ())]}
        for k in range(1, len(able) + 1):
            for perm in itertools.permutations(able, k):
                done, t, back = route_timing(v, [works[j] for j in perm])
                if t + back > v.endurance + 1e-6:
                    continue
                u = sum(works[j].priority * d for j, d in zip(perm, done))
                mask = sum(1 << j for j in perm)
                opts.setdefault(mask, []).append((t, u, perm))
        options.append({m: _pareto(f) for m, f in opts.items()})
    minimax = objective is Objective.MINIMAX
    states: dict[int, list[tuple[float, float, tuple[tuple[int, ...], ...]]]] = {0: [(0.0, 0.0, ())]}
    for opts in options:
        nxt: dict[int, list[tuple[float, float, tuple[tuple[int, ...], ...]]]] = {}
        for mask, front in states.items():
            for m2, f2 in opts.items():
                if mask & m2:
                    continue
                for (t1, u1, r1) in front:
                    for (t2, u2, p2) in f2:
                        t = max(t1, t2) if minimax else t1 + t2
                        nxt.setdefault(mask | m2, []).append((t, u1 + u2, r1 + (p2,)))
        states = {m: _pareto(f) for m, f in nxt.items()}
    best: tuple[int, float, tuple[tuple[int, ...], ...]] | None = None
    for mask, front in states.items():
        served = bin(mask).count("1")
        bonus = priority_weight * sum(works[j].priority for j in range(n) if mask >> j & 1)
        for t, u, rs in front:
            key = (-served, t + urgency * u - bonus)
            if best is None or key < (best[0], best[1]):
                best = (key[0], key[1], rs)
    assert best is not None
    routes = {v.name: tuple(works[j].name for j in r) for v, r in zip(vehicles, best[2])}
    return evaluate(vehicles, works, routes, objective, priority_weight, urgency)


def _pareto(front: list[tuple]) -> list[tuple]:
    """Keep the (time, urgency) pairs no other pair beats on both."""
    out: list[tuple] = []
    best_u = math.inf
    for item in sorted(front, key=lambda x: (x[0], x[1])):
        if item[1] < best_u - 1e-12:
            out.append(item)
            best_u = item[1]
    return out


def strong_plan(vehicles: Sequence[Vehicle], works: Sequence[Work],
                objective: Objective = Objective.MINISUM,
                priority_weight: float = 60.0, urgency: float = 0.0,
                time_limit: float = 10.0) -> FleetPlan:
    """OR-Tools routing (parallel cheapest insertion start, guided local
    search) stopped at ``time_limit`` seconds. Times are integer
    milliseconds; capabilities
    become allowed vehicles per node, endurance a time dimension whose last
    arc is the flight home; MINIMAX is a global span cost. The urgency term
    is not modelled (evaluate still prices it)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    nw, nv = len(works), len(vehicles)
    if nv == 0 or nw == 0:
        return evaluate(vehicles, works, {v.name: () for v in vehicles},
                        objective, priority_weight, urgency)
    scale = 1000.0
    entry = np.array([w.entry for w in works], float)
    exit_ = np.array([w.exit for w in works], float)
    vpos = np.array([v.position for v in vehicles], float)
    src = np.vstack([exit_, vpos])                       # nodes 0..W-1, then starts
    metres = np.hypot(src[:, None, 0] - entry[None, :, 0], src[:, None, 1] - entry[None, :, 1])
    n = nw + 2 * nv                                      # tasks, starts, ends
    starts = [nw + r for r in range(nv)]
    ends = [nw + nv + r for r in range(nv)]
    manager = pywrapcp.RoutingIndexManager(n, nv, starts, ends)
    model = pywrapcp.RoutingModel(manager)
    length = np.array([w.length for w in works], float)
    dur = np.array([w.duration for w in works], float)

    cost_cb: dict[float, int] = {}
    time_cbs: list[int] = []
    for r, v in enumerate(vehicles):
        arc = np.zeros((n, n))
        arc[:nw + nv, :nw] = metres / v.speed + (length / v.speed + dur)[None, :]
        c_int = np.rint(arc * scale).astype(np.int64)
        if v.speed not in cost_cb:
            cost_cb[v.speed] = model.RegisterTransitMatrix(c_int.tolist())
        model.SetArcCostEvaluatorOfVehicle(cost_cb[v.speed], r)
        if math.isfinite(v.endurance) or v.home is not None:
            t = arc.copy()
            if v.home is not None:
                t[:nw + nv, ends[r]] = np.hypot(*(src - np.array(v.home)).T) / v.speed
            time_cbs.append(model.RegisterTransitMatrix(np.rint(t * scale).astype(np.int64).tolist()))
        else:
            time_cbs.append(cost_cb[v.speed])
    horizon = 10 ** 12
    caps = [int(min(horizon, math.floor(v.endurance * scale))) if math.isfinite(v.endurance)
            else horizon for v in vehicles]
    model.AddDimensionWithVehicleTransitAndCapacity(time_cbs, 0, caps, True, "time")
    if objective is Objective.MINIMAX:
        model.AddDimensionWithVehicleTransits([cost_cb[v.speed] for v in vehicles], 0,
                                              horizon, True, "span")
        model.GetDimensionOrDie("span").SetGlobalSpanCostCoefficient(100)
    penalty = 10 ** 10
    for j, w in enumerate(works):
        idx = manager.NodeToIndex(j)
        allowed = [r for r, v in enumerate(vehicles) if can_do(v, w)]
        model.VehicleVar(idx).SetValues([-1] + allowed)
        model.AddDisjunction([idx], penalty)
    params = pywrapcp.DefaultRoutingSearchParameters()
    # Parallel cheapest insertion, not the usual path-cheapest-arc: with a
    # span cost the latter starts with every task on one aircraft and guided
    # local search does not recover in its time at 100 aircraft (100 x 300,
    # 10 s: makespan 29 438 s against 1 638 s; MiniSum 20 333 s against
    # 15 840 s), which would flatter any solver compared with it.
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    sol = model.SolveWithParameters(params)
    routes: dict[str, tuple[str, ...]] = {v.name: () for v in vehicles}
    if sol is not None:
        for r, v in enumerate(vehicles):
            seq = []
            idx = model.Start(r)
            while not model.IsEnd(idx):
                node = manager.IndexToNode(idx)
                if node < nw:
                    seq.append(works[node].name)
                idx = sol.Value(model.NextVar(idx))
            routes[v.name] = tuple(seq)
    return evaluate(vehicles, works, routes, objective, priority_weight, urgency)
