"""planner.routing: expectations computed by hand, plus the paper's
behaviour (allocation.allocate) kept exactly when tasks <= aircraft."""

from __future__ import annotations

import math
import random

import pytest

from planner.allocation import Candidate, Job, allocate
from planner.mission.model import AircraftType
from planner.routing import (
    Objective, Vehicle, Work, evaluate, plan_fleet, route_timing,
)

FW = frozenset({"fixedwing"})
MR = frozenset({"multirotor"})


def pt(name: str, x: float, y: float = 0.0, **kw) -> Work:
    """A point task (entry = exit)."""
    return Work(name, (x, y), (x, y), **kw)


def test_route_timing_by_hand():
    v = Vehicle("a", (0.0, 0.0), 10.0, FW, home=(0.0, 0.0))
    lane = Work("lane", (100.0, 0.0), (100.0, 300.0), length=300.0, duration=5.0)
    photo = pt("photo", 100.0, 700.0, duration=20.0)
    done, t, back = route_timing(v, [lane, photo])
    # 10 s to the entry, 30 s flying the lane + 5 s, 40 s to the photo + 20 s hover
    assert done == pytest.approx([45.0, 105.0])
    assert t == pytest.approx(105.0)
    assert back == pytest.approx(math.hypot(100, 700) / 10)


def test_insertion_goes_where_it_costs_least():
    # one aircraft at 0, tasks at 100 and 300 already; 200 belongs between them
    v = Vehicle("a", (0.0, 0.0), 10.0, FW)
    plan = plan_fleet([v], [pt("p100", 100.0), pt("p300", 300.0), pt("p200", 200.0)])
    assert plan.routes["a"] == ("p100", "p200", "p300")
    assert plan.finish["a"] == pytest.approx(30.0)
    assert plan.unassigned == ()


def test_regret_serves_the_task_that_would_lose_most():
    # Two aircraft, three tasks. "x" is near a (10 s) and near b (12 s): small
    # regret. "y" is near a (11 s) but far from b (33 s): big regret. A
    # cheapest-first rule would give "x" to a first; regret gives "y" to a
    # first, and "x" then goes to b.
    a = Vehicle("a", (0.0, 0.0), 1.0, FW)
    b = Vehicle("b", (22.0, 0.0), 1.0, FW)
    x = pt("x", 10.0, 0.0)        # a: 10, b: 12
    y = pt("y", -11.0, 0.0)       # a: 11, b: 33 (regret 22 > x's 2)
    z = pt("z", 22.0, 50.0)       # a: 54.9, b: 50
    plan = plan_fleet([a, b], [x, y, z])
    # hand optimum: a: y (11 s), b: x then z (12 + hypot(12, 50) s) = 74.42;
    # a: y, x (32) + b: z (50) = 82 and a: x, y (31) + b: z (50) = 81 are worse
    assert plan.routes == {"a": ("y",), "b": ("x", "z")}
    assert plan.cost == pytest.approx(11 + 12 + math.hypot(12, 50), rel=1e-9)


def test_capability_never_violated():
    rng = random.Random(7)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 1000), rng.uniform(0, 1000)), 15.0,
                  MR if i % 2 else FW) for i in range(4)]
    ws = [pt(f"w{j}", rng.uniform(0, 1000), rng.uniform(0, 1000),
             needs=MR if j % 3 == 0 else (FW if j % 3 == 1 else frozenset()))
          for j in range(20)]
    for obj in Objective:
        plan = plan_fleet(vs, ws, obj)
        caps = {v.name: v.capabilities for v in vs}
        needs = {w.name: w.needs for w in ws}
        for name, route in plan.routes.items():
            assert all(needs[t] <= caps[name] for t in route)
        assert plan.unassigned == ()


def test_task_nobody_can_do_is_unassigned():
    v = Vehicle("plane", (0.0, 0.0), 20.0, FW)
    plan = plan_fleet([v], [pt("a", 10.0), pt("b", 20.0), pt("hover", 5.0, needs=MR)])
    assert plan.unassigned == ("hover",)
    assert plan.routes["plane"] == ("a", "b")


def test_endurance_never_violated():
    # 10 m/s, must come home to 0; 100 s of flight left. Tasks at 300 and
    # 400 m: out-and-back to 400 alone is 80 s, both is also 80 s, but a task
    # at 600 m needs 120 s: never given. Second aircraft has 1000 s.
    short = Vehicle("short", (0.0, 0.0), 10.0, FW, endurance=100.0, home=(0.0, 0.0))
    far = pt("far", 600.0)
    plan = plan_fleet([short], [pt("t300", 300.0), pt("t400", 400.0), far])
    assert plan.unassigned == ("far",)
    assert plan.routes["short"] == ("t300", "t400")
    rng = random.Random(3)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 2000), rng.uniform(0, 2000)), 12.0, FW,
                  endurance=rng.uniform(100, 400), home=(1000.0, 1000.0)) for i in range(3)]
    ws = [Work(f"w{j}", (x := rng.uniform(0, 2000), y := rng.uniform(0, 2000)), (x + 100, y),
               length=100.0) for j in range(15)]
    plan = plan_fleet(vs, ws)
    by = {w.name: w for w in ws}
    for v in vs:
        _, t, back = route_timing(v, [by[n] for n in plan.routes[v.name]])
        assert t + back <= v.endurance + 1e-6
    assert plan.unassigned      # the instance is built so some cannot fit


def test_minimax_splits_where_minisum_does_not():
    # e at 0, f at (25, 10): tasks at 10, 20, 30, 40 on the x axis (1 m/s).
    # MiniSum: e flies all, 40 s (any split adds f's detour of >= 10 s minus
    # what e saves). MiniMax: e: a1,a2 (20 s), f: a3,a4 (hypot(5,10)+10 = 21.18 s).
    e = Vehicle("e", (0.0, 0.0), 1.0, FW)
    f = Vehicle("f", (25.0, 10.0), 1.0, FW)
    ws = [pt("a1", 10.0), pt("a2", 20.0), pt("a3", 30.0), pt("a4", 40.0)]
    s = plan_fleet([e, f], ws, Objective.MINISUM)
    m = plan_fleet([e, f], ws, Objective.MINIMAX)
    assert s.routes["e"] == ("a1", "a2", "a3", "a4") and s.cost == pytest.approx(40.0)
    assert m.routes == {"e": ("a1", "a2"), "f": ("a3", "a4")}
    assert m.cost == pytest.approx(math.hypot(5, 10) + 10)
    assert s.routes != m.routes


def test_priority_changes_the_order_with_urgency():
    # one aircraft at 0, routine task at 100 m, urgent one at -150 m (10 m/s).
    # urgency 0: shortest tour, 100 first: 10 + 25 = 35 s.
    # urgency 1, priority 2: urgent first: 15 + 25 = 40 s; cost 40 + 2*15 = 70
    # versus 35 + 2*35 = 105 for routine first.
    v = Vehicle("a", (0.0, 0.0), 10.0, FW)
    ws = [pt("routine", 100.0), pt("urgent", -150.0, priority=2.0)]
    lazy = plan_fleet([v], ws, priority_weight=0.0, urgency=0.0)
    keen = plan_fleet([v], ws, priority_weight=0.0, urgency=1.0)
    assert lazy.routes["a"] == ("routine", "urgent") and lazy.cost == pytest.approx(35.0)
    assert keen.routes["a"] == ("urgent", "routine") and keen.cost == pytest.approx(70.0)


def _random_paper_case(rng: random.Random, nv: int, nw: int):
    types = [AircraftType.FIXED_WING, AircraftType.MULTIROTOR]
    cands, vehicles, jobs, works = [], [], [], []
    for i in range(nv):
        p = (rng.uniform(-500, 500), rng.uniform(-500, 500))
        s, t = rng.choice([10.0, 15.0]), rng.choice(types)
        cands.append(Candidate(f"c{i}", p, s, t))
        vehicles.append(Vehicle(f"c{i}", p, s, frozenset({t.value})))
    for j in range(nw):
        p = (rng.uniform(-500, 500), rng.uniform(-500, 500))
        pr, t = float(rng.choice([0, 1, 2])), rng.choice(types)
        jobs.append(Job(f"j{j}", p, pr, t))
        works.append(Work(f"j{j}", p, p, priority=pr, needs=frozenset({t.value})))
    return cands, vehicles, jobs, works


def test_fewer_tasks_than_aircraft_is_exactly_the_paper():
    rng = random.Random(11)
    for _ in range(200):
        nv = rng.randint(1, 6)
        nw = rng.randint(0, nv)
        cands, vehicles, jobs, works = _random_paper_case(rng, nv, nw)
        w = rng.choice([0.0, 60.0])
        paper = {(a.aircraft, a.task) for a in allocate(cands, jobs, w)}
        plan = plan_fleet(vehicles, works, priority_weight=w)
        ours = {(v, r[0]) for v, r in plan.routes.items() if r}
        assert ours == paper
        assert all(len(r) <= 1 for r in plan.routes.values())
        # the cost is the paper's Σ(t_ij − w·p_j) (point tasks: no work time)
        expected = sum(a.cost for a in allocate(cands, jobs, w))
        assert plan.cost == pytest.approx(expected, abs=1e-9)


def test_paper_scenario_red_yellow_blue():
    red = Vehicle("red", (-200.0, 120.0), 15.0, FW)
    yellow = Vehicle("yellow", (200.0, 120.0), 15.0, FW)
    blue = Vehicle("blue", (0.0, -300.0), 15.0, FW)
    ws = [pt("S1-S2", -160.0, 500.0, priority=1.0), pt("S2-S3", 160.0, 500.0, priority=1.0)]
    plan = plan_fleet([red, yellow, blue], ws)
    assert plan.routes == {"red": ("S1-S2",), "yellow": ("S2-S3",), "blue": ()}


def test_evaluate_rejects_bad_plans():
    v = Vehicle("a", (0.0, 0.0), 10.0, FW, endurance=5.0)
    ws = [pt("near", 10.0), pt("far", 100.0), pt("hover", 1.0, needs=MR)]
    with pytest.raises(ValueError):
        evaluate([v], ws, {"a": ("near", "near")})
    with pytest.raises(ValueError):
        evaluate([v], ws, {"a": ("far",)})
    with pytest.raises(ValueError):
        evaluate([v], ws, {"a": ("hover",)})
    with pytest.raises(ValueError):
        evaluate([v], ws, {"ghost": ("near",)})
    assert evaluate([v], ws, {"a": ("near",)}).unassigned == ("far", "hover")


def test_deterministic_and_bad_inputs():
    rng = random.Random(5)
    vs = [Vehicle(f"v{i}", (rng.uniform(0, 900), rng.uniform(0, 900)), 12.0, FW) for i in range(3)]
    ws = [pt(f"w{j}", rng.uniform(0, 900), rng.uniform(0, 900)) for j in range(12)]
    runs = [plan_fleet(vs, ws, Objective.MINIMAX) for _ in range(3)]
    assert all(r == runs[0] for r in runs)
    with pytest.raises(ValueError):
        plan_fleet([vs[0], vs[0]], ws)
    with pytest.raises(ValueError):
        plan_fleet([Vehicle("stuck", (0.0, 0.0), 0.0, FW)], ws)
    with pytest.raises(ValueError):
        plan_fleet(vs, ws, urgency=-1.0)


def test_no_aircraft_left_plans_nothing_and_leaves_every_task_unassigned():
    """The soak: one aircraft killed and the other landed by the operator
    while two tasks were open made the planner crash in the route search."""
    ws = [pt("a", 100.0, 0.0), pt("b", 0.0, 200.0)]
    for objective in Objective:
        plan = plan_fleet([], ws, objective)
        assert plan.routes == {} and plan.unassigned == ("a", "b") and plan.cost == 0.0
