"""Baselines: the exact references must be exact, and ours must never beat
them (they are lower bounds), nor be far from them on tiny instances."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from planner.baselines import exact_plan, optimal_assignment, optimal_pairs, paper_total
from planner.routing import Objective, Vehicle, Work, paper_greedy, plan_fleet

FW = frozenset({"fixedwing"})
MR = frozenset({"multirotor"})


def tiny(seed: int, nv: int, nw: int):
    rng = random.Random(seed)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 2000), rng.uniform(0, 2000)),
                  rng.choice([10.0, 15.0]), MR if i == 0 else FW | MR) for i in range(nv)]
    ws = []
    for j in range(nw):
        e = (rng.uniform(0, 2000), rng.uniform(0, 2000))
        ws.append(Work(f"w{j}", e, (e[0] + rng.uniform(-200, 200), e[1]),
                       length=rng.uniform(0, 400), priority=float(rng.choice([0, 1])),
                       needs=FW if j % 3 == 0 else frozenset()))
    return vs, ws


def test_optimal_pairs_is_the_brute_force_optimum():
    for seed in range(30):
        vs, ws = tiny(seed, 4, 3)
        best = min(
            (paper_total(vs, ws, list(zip(perm, range(len(ws)))), 60.0)
             for perm in itertools.permutations(range(len(vs)), len(ws))
             if all(ws[w].needs <= vs[v].capabilities for v, w in zip(perm, range(len(ws))))),
            default=math.inf)
        got = paper_total(vs, ws, optimal_pairs(vs, ws, 60.0), 60.0)
        assert got == pytest.approx(best)


def test_paper_greedy_is_not_exact_but_never_better():
    # Greedy (the paper) against the exact assignment: never cheaper, and on
    # this hand instance strictly worse: a at 0, b at 30; tasks at 10 and -25
    # (1 m/s). Greedy: a->10 (10 s), then b->-25 (55 s) = 65. Exact:
    # a->-25 (25), b->10 (20) = 45.
    a = Vehicle("a", (0.0, 0.0), 1.0, FW)
    b = Vehicle("b", (30.0, 0.0), 1.0, FW)
    ws = [Work("p", (10.0, 0.0), (10.0, 0.0)), Work("q", (-25.0, 0.0), (-25.0, 0.0))]
    assert paper_total([a, b], ws, paper_greedy([a, b], ws, 0.0), 0.0) == pytest.approx(65.0)
    assert paper_total([a, b], ws, optimal_pairs([a, b], ws, 0.0), 0.0) == pytest.approx(45.0)
    for seed in range(30):
        vs, ws = tiny(seed, 5, 4)
        g = paper_total(vs, ws, paper_greedy(vs, ws, 60.0), 60.0)
        o = paper_total(vs, ws, optimal_pairs(vs, ws, 60.0), 60.0)
        assert o <= g + 1e-9


def test_optimal_mode_has_zero_gap():
    for seed in range(20):
        vs, ws = tiny(seed, 5, 5)
        plan = plan_fleet(vs, ws, one_per_vehicle="optimal")
        assert plan == optimal_assignment(vs, ws)


def test_exact_plan_by_hand():
    # one aircraft, three collinear points: best order is the sweep, 30 s
    v = Vehicle("a", (0.0, 0.0), 1.0, FW)
    ws = [Work(n, (x, 0.0), (x, 0.0)) for n, x in (("c", 30.0), ("a", 10.0), ("b", 20.0))]
    e = exact_plan([v], ws, priority_weight=0.0)
    assert e.routes == {"a": ("a", "b", "c")} and e.cost == pytest.approx(30.0)


@pytest.mark.parametrize("objective", list(Objective))
def test_ours_never_beats_exact_and_stays_close(objective):
    gaps = []
    for seed in range(12):
        vs, ws = tiny(seed, 3, 6)
        ours = plan_fleet(vs, ws, objective)
        ex = exact_plan(vs, ws, objective)
        assert len(ours.unassigned) >= len(ex.unassigned)
        if len(ours.unassigned) == len(ex.unassigned):
            assert ours.cost >= ex.cost - 1e-6
            served = {n for r in ex.routes.values() for n in r}
            flight = ex.cost + 60.0 * sum(w.priority for w in ws if w.name in served)
            gaps.append((ours.cost - ex.cost) / flight)
    assert len(gaps) == 12
    # measured on these seeds (MiniSum: mean 0.3 %, worst 3.8 %; MiniMax:
    # mean 3.8 %, worst 14.7 %), bounds set just above so a regression fails
    mean_bound, max_bound = (0.01, 0.05) if objective is Objective.MINISUM else (0.05, 0.16)
    assert sum(gaps) / len(gaps) < mean_bound
    assert max(gaps) < max_bound
