"""planner.route_search: every stage keeps plans feasible and its own books
right, never makes the plan worse, and lands close to the exact optimum on
small seeded instances (bounds fixed in advance, not read off our output)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from planner import route_search
from planner.baselines import exact_plan
from planner.route_search import FleetSearch, default_search_rounds
from planner.routing import Objective, Vehicle, Work, can_do, plan_fleet, route_timing

FW = frozenset({"fixedwing"})
MR = frozenset({"multirotor"})


def fleet(seed: int, nv: int, nw: int, endurance: bool = True):
    """Mixed fleet, lane tasks, some multirotor-only; with ``endurance``,
    tight limits and a home far from some tasks, so removals can strand."""
    rng = random.Random(seed)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 3000), rng.uniform(0, 3000)), rng.choice([10.0, 15.0]),
                  MR if i % 3 == 0 else FW,
                  endurance=rng.uniform(250, 600) if endurance else math.inf,
                  home=(0.0, 0.0) if endurance else None)
          for i in range(nv)]
    ws = []
    for j in range(nw):
        e = (rng.uniform(0, 3000), rng.uniform(0, 3000))
        ws.append(Work(f"w{j}", e, (e[0] + rng.uniform(-200, 200), e[1] + rng.uniform(-200, 200)),
                       length=rng.uniform(50, 400), duration=rng.choice([0.0, 10.0]),
                       priority=float(rng.choice([0, 1, 2])), needs=MR if j % 4 == 0 else frozenset()))
    return vs, ws


def check_books(search: FleetSearch, vs, ws) -> None:
    """The search's running totals and place table agree with a fresh
    computation from its routes, and every plan is feasible."""
    seen = [j for r in search.routes for j in r]
    assert len(seen) == len(set(seen))
    for r, (v, seq) in enumerate(zip(vs, search.routes)):
        done, t, back = route_timing(v, [ws[j] for j in seq])
        assert search.T[r] == pytest.approx(t, abs=1e-6)
        assert search.ret[r] == pytest.approx(back, abs=1e-6)
        assert search.U[r] == pytest.approx(sum(ws[j].priority * d for j, d in zip(seq, done)), abs=1e-6)
        assert all(can_do(v, ws[j]) for j in seq)
        if seq:
            assert t + back <= v.endurance + 1e-6
        o, n = search.off_l[r], len(seq) + 1
        _, _, _, places = search._stats(r, seq)
        assert search.Fi[0, o:o + n].tolist() == list(places[0])
        assert search.Fi[1, o:o + n].tolist() == list(places[1])
        assert search.Ff[0, o:o + n] == pytest.approx(places[2])
        assert search.Fvalid[o:o + n].all() and not search.Fvalid[o + n:o + int(search.cap[r])].any()
        assert [int(search.slot_of[j]) for j in seq] == list(range(o, o + n - 1))


def test_tail_exchange_by_hand():
    # 1 m/s, points on a line. a at 0 flies p10, p100 (10 + 90 s); b at 110
    # flies q90, q0 (20 + 90 s): 210 s. Cutting both after their first task
    # and swapping tails gives a: p10, q0 (10 + 10) and b: q90, p100
    # (20 + 10): 50 s, the best of the 3 x 3 cuts (by hand: the next best,
    # a: q0 / b: q90, p10, p100, is 190 s).
    a = Vehicle("a", (0.0, 0.0), 1.0, FW)
    b = Vehicle("b", (110.0, 0.0), 1.0, FW)
    ws = [Work(n, (x, 0.0), (x, 0.0)) for n, x in (("p10", 10.0), ("p100", 100.0),
                                                    ("q90", 90.0), ("q0", 0.0))]
    s = FleetSearch([a, b], ws, Objective.MINISUM, 0.0)
    s.routes = [[0, 1], [2, 3]]
    for r in range(2):
        s._refresh(r)
    assert s.cost() == pytest.approx(10 + 90 + 20 + 90)
    assert s.exchange_tails(1) == {0, 1}
    check_books(s, [a, b], ws)
    assert s.cost() == pytest.approx(50.0)
    assert s.routes == [[0, 3], [2, 1]]


@pytest.mark.parametrize("objective", list(Objective))
@pytest.mark.parametrize("urgency", [0.0, 0.5])
def test_every_stage_feasible_consistent_and_never_worse(objective, urgency):
    for seed in range(2):
        vs, ws = fleet(seed, 4, 30)
        s = FleetSearch(vs, ws, objective, urgency, seed)
        s.insert_all()
        check_books(s, vs, ws)
        served = sum(len(r) for r in s.routes)
        assert 0 < served < len(ws)         # endurance binds: some tasks fit nowhere
        c0 = s.cost()
        s.relocate(10_000, 4)
        check_books(s, vs, ws)
        c1 = s.cost()
        assert c1 <= c0 + 1e-9
        s.exchange_tails(3)                 # 2-opt* between plans (no-op with urgency)
        check_books(s, vs, ws)
        assert s.cost() <= c1 + 1e-9
        c1 = s.cost()
        s.ruin_recreate(100)
        check_books(s, vs, ws)
        # the search keeps its best: never fewer tasks served, never dearer
        assert sum(len(r) for r in s.routes) >= served
        if sum(len(r) for r in s.routes) == served:
            assert s.cost() <= c1 + 1e-9


def test_granular_neighbourhood_feasible_and_close_to_full(monkeypatch):
    # above GRANULAR_FROM tasks moves are priced at nearby places only;
    # the result must stay feasible and within 3 % of pricing every place
    vs, ws = fleet(5, 12, 260, endurance=False)
    kw = dict(search_rounds=5)
    granular = plan_fleet(vs, ws, **kw)
    monkeypatch.setattr(route_search, "GRANULAR_FROM", 10_000)
    full = plan_fleet(vs, ws, **kw)
    assert granular.unassigned == () and full.unassigned == ()
    bonus = 60.0 * sum(w.priority for w in ws)
    assert granular.cost + bonus <= 1.03 * (full.cost + bonus)


def test_same_seed_same_plan():
    vs, ws = fleet(2, 3, 15)
    a = plan_fleet(vs, ws, Objective.MINIMAX, seed=4)
    b = plan_fleet(vs, ws, Objective.MINIMAX, seed=4)
    assert a == b
    assert default_search_rounds(100, 1000) < default_search_rounds(10, 30)


@pytest.mark.parametrize("objective", list(Objective))
def test_close_to_exact_on_small_instances(objective):
    # a priori targets: every instance within 2 % of the optimum's seconds
    # flown, and the mean within 0.5 %
    gaps = []
    for seed in range(6):
        vs, ws = fleet(100 + seed, 3, 7, endurance=False)
        ours = plan_fleet(vs, ws, objective)
        ex = exact_plan(vs, ws, objective)
        assert ours.unassigned == ex.unassigned == ()
        bonus = 60.0 * sum(w.priority for w in ws)
        assert ours.cost >= ex.cost - 1e-6          # the optimum is a lower bound
        gaps.append((ours.cost - ex.cost) / (ex.cost + bonus))
    assert max(gaps) <= 0.02
    assert sum(gaps) / len(gaps) <= 0.005


@pytest.mark.parametrize("objective", list(Objective))
@pytest.mark.parametrize("endurance", [False, True])
@pytest.mark.parametrize("nw", [60, 210])        # every place, then the granular places
def test_screen_only_rules_out_runs_that_cannot_move(objective, endurance, nw):
    # relocate skips the runs _screen says False for: each run is tried for
    # real (and a move it makes undone), and none the screen ruled out may
    # find an improving move; the screen must rule some out (else it saves
    # nothing) and pass every run that does move
    ruled_out = moved = 0
    for seed in (11, 12):
        vs, ws = fleet(seed, 8, nw, endurance=endurance)
        s = FleetSearch(vs, ws, objective, 0.0)
        s.insert_all()
        assert (nw > route_search.GRANULAR_FROM) == (s.near_in is not None)
        for k in (1, 2, 3):
            for a in range(s.nv):
                n = len(s.routes[a])
                if n < k:
                    continue
                maybe = s._screen(a, np.arange(n - k + 1), k)
                for i in range(n - k + 1):
                    before, cost = [list(r) for r in s.routes], s.cost()
                    if s._try_move(a, i, k) is not None:
                        moved += 1
                        assert maybe[i], (seed, a, i, k)
                        assert s.cost() < cost
                        for r, seq in enumerate(before):
                            if s.routes[r] != seq:
                                s.routes[r] = seq
                                s._refresh(r)
                        assert s.cost() == pytest.approx(cost)
                    ruled_out += not maybe[i]
    assert moved > 0 and ruled_out > 0


def test_screened_relocate_makes_the_same_moves_as_trying_every_run(monkeypatch):
    vs, ws = fleet(12, 10, 210, endurance=False)
    plans = {}
    for screen in (True, False):
        if not screen:      # a screen that rules nothing out
            monkeypatch.setattr(FleetSearch, "_screen",
                                lambda self, a, starts, k: np.ones(len(starts), bool))
        for objective in Objective:
            s = FleetSearch(vs, ws, objective, 0.0)
            s.insert_all()
            moves = s.relocate(100_000, 4)
            plans[screen, objective] = (moves, s.routes)
    for objective in Objective:
        assert plans[True, objective] == plans[False, objective]
        assert plans[True, objective][0] > 0


def test_long_plans_priced_with_arrays_exactly_as_the_loop(monkeypatch):
    vs, ws = fleet(13, 2, 80, endurance=True)
    s = FleetSearch(vs, ws, Objective.MINISUM, 0.5)
    seq = list(range(1, 80, 2))                 # 40 tasks: above STATS_ARRAYS_FROM
    assert len(seq) > route_search.STATS_ARRAYS_FROM
    arrays = s._stats(1, seq)
    monkeypatch.setattr(route_search, "STATS_ARRAYS_FROM", 10 ** 6)
    loop = s._stats(1, seq)
    assert arrays[:3] == loop[:3]               # bit for bit, not approx
    assert [list(x) for x in arrays[3]] == [list(x) for x in loop[3]]
    done, t, back = route_timing(vs[1], [ws[j] for j in seq])
    assert arrays[0] == pytest.approx(t) and arrays[2] == pytest.approx(back)


@pytest.mark.parametrize("objective", list(Objective))
def test_100_aircraft_1000_tasks_every_task_once_capabilities_kept(objective):
    # the size the speed aim is set for (timed in scripts/bench_allocation,
    # not here): a mixed fleet, a quarter of the tasks multirotor-only
    rng = random.Random(77)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 5000), rng.uniform(0, 5000)),
                  rng.choice([12.0, 15.0, 20.0]), MR if i % 3 == 0 else FW)
          for i in range(100)]
    ws = []
    for j in range(1000):
        e = (rng.uniform(0, 5000), rng.uniform(0, 5000))
        ws.append(Work(f"w{j}", e, (e[0] + rng.uniform(-300, 300), e[1] + rng.uniform(-300, 300)),
                       length=rng.uniform(200, 1500), priority=float(rng.choice([0, 1, 2])),
                       needs=MR if j % 4 == 0 else frozenset()))
    plan = plan_fleet(vs, ws, objective)
    flown = [n for r in plan.routes.values() for n in r]
    assert sorted(flown) == sorted(w.name for w in ws)      # each exactly once
    assert plan.unassigned == ()
    by_name = {w.name: w for w in ws}
    for v in vs:
        assert all(can_do(v, by_name[n]) for n in plan.routes[v.name])
    multirotors = {v.name for v in vs if v.capabilities == MR}
    assert all(owner in multirotors for owner, r in plan.routes.items()
               for n in r if by_name[n].needs == MR)
