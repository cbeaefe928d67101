"""Algorithm 1 (greedy insertion): expectations computed by hand."""

from __future__ import annotations

import math

import pytest

from planner.allocation import (
    Assignment, Candidate, Job, allocate, insertion_cost, travel_time,
)
from planner.mission.model import AircraftType

FW = AircraftType.FIXED_WING
MR = AircraftType.MULTIROTOR

# The paper's layout: aircraft at their standby points, jobs at the zone centres.
RED = Candidate("red", (-200.0, 120.0), 15.0, FW)
YELLOW = Candidate("yellow", (200.0, 120.0), 15.0, FW)
BLUE = Candidate("blue", (0.0, -300.0), 15.0, FW)
WEST = Job("S1-S2", (-160.0, 500.0), 1.0, FW)   # centre of S1 (-320,300) - S2 (0,700)
EAST = Job("S2-S3", (160.0, 500.0), 1.0, FW)    # centre of S2 (0,700) - S3 (320,300)


def test_travel_time_and_cost_by_hand():
    # red -> west centre: (40, 380) m -> sqrt(146000) = 382.0995 m at 15 m/s
    assert travel_time(RED, WEST) == pytest.approx(382.0995 / 15, rel=1e-6)
    assert insertion_cost(RED, WEST, 60.0) == pytest.approx(382.0995 / 15 - 60, rel=1e-6)
    assert insertion_cost(RED, WEST, 0.0) == pytest.approx(25.47330, rel=1e-6)


def test_paper_red_and_yellow_get_the_zones_blue_none():
    result = allocate([RED, YELLOW, BLUE], [WEST, EAST])
    assert [(a.aircraft, a.task) for a in result] == [("red", "S1-S2"), ("yellow", "S2-S3")]
    assert "blue" not in {a.aircraft for a in result}
    first = result[0]
    assert first.travel_time == pytest.approx(382.0995 / 15, rel=1e-6)
    assert first.cost == pytest.approx(382.0995 / 15 - 60, rel=1e-6)
    # yellow -> west: (360, 380) -> 523.4501 m; blue -> west: (160, 800) -> 815.8431 m
    assert first.reason.startswith("red takes S1-S2: cost -34.5 (travel 25.5 s, priority 1)")
    assert "others: yellow -25.1, blue -5.6" in first.reason


def test_paper_replan_blue_replaces_dead_red():
    # red is dead, yellow keeps S2-S3: only blue is idle for the failed S1-S2
    [a] = allocate([BLUE], [WEST])
    assert (a.aircraft, a.task) == ("blue", "S1-S2")
    assert a.reason.endswith("others: none")


def test_priority_changes_the_order():
    here = Candidate("a", (0.0, 0.0), 10.0, FW)
    near = Job("near", (100.0, 0.0), 0.0, FW)     # 10 s, routine
    far = Job("far", (1000.0, 0.0), 2.0, FW)      # 100 s, urgent
    # weight 60: near costs 10, far costs 100 - 120 = -20 -> far wins
    [a] = allocate([here], [near, far], priority_weight=60.0)
    assert a.task == "far" and a.cost == pytest.approx(-20.0)
    # no weight: travel time alone -> near wins
    [a] = allocate([here], [near, far], priority_weight=0.0)
    assert a.task == "near" and a.cost == pytest.approx(10.0)


def test_type_matching():
    fw = Candidate("plane", (0.0, 0.0), 20.0, FW)
    mr = Candidate("copter", (5000.0, 0.0), 5.0, MR)
    photo = Job("photo", (10.0, 0.0), 1.0, MR)   # the plane is much nearer, but cannot do it
    result = allocate([fw, mr], [photo])
    assert [(a.aircraft, a.task) for a in result] == [("copter", "photo")]
    assert allocate([fw], [photo]) == []


def test_more_tasks_than_aircraft_leaves_extras_unassigned():
    a = Candidate("a", (0.0, 0.0), 10.0, FW)
    b = Candidate("b", (1000.0, 0.0), 10.0, FW)
    jobs = [Job("j1", (50.0, 0.0), 0.0, FW), Job("j2", (990.0, 0.0), 0.0, FW),
            Job("j3", (500.0, 0.0), 0.0, FW)]
    result = allocate([a, b], jobs)
    # b->j2 1 s, a->j1 5 s are the two cheapest pairs; j3 is left over
    assert [(x.aircraft, x.task) for x in result] == [("b", "j2"), ("a", "j1")]


def test_cheapest_pair_first_not_job_order():
    a = Candidate("a", (0.0, 0.0), 10.0, FW)
    b = Candidate("b", (1000.0, 0.0), 10.0, FW)
    j1 = Job("j1", (100.0, 0.0), 0.0, FW)
    j2 = Job("j2", (50.0, 0.0), 0.0, FW)
    # a->j2 (5 s) is the cheapest pair, so b gets j1 (90 s), although j1 is listed first
    result = allocate([a, b], [j1, j2])
    assert [(x.aircraft, x.task) for x in result] == [("a", "j2"), ("b", "j1")]


def test_ties_break_by_job_then_candidate_order():
    twin1 = Candidate("twin1", (0.0, 0.0), 10.0, FW)
    twin2 = Candidate("twin2", (0.0, 0.0), 10.0, FW)
    north = Job("north", (0.0, 100.0), 0.0, FW)
    south = Job("south", (0.0, -100.0), 0.0, FW)
    assert [(x.aircraft, x.task) for x in allocate([twin1, twin2], [north, south])] == [
        ("twin1", "north"), ("twin2", "south")]
    assert [(x.aircraft, x.task) for x in allocate([twin2, twin1], [south, north])] == [
        ("twin2", "south"), ("twin1", "north")]


def test_deterministic():
    runs = [allocate([RED, YELLOW, BLUE], [WEST, EAST]) for _ in range(5)]
    assert all(r == runs[0] for r in runs)
    assert all(isinstance(a, Assignment) for a in runs[0])


def test_empty_inputs():
    assert allocate([], [WEST]) == []
    assert allocate([RED], []) == []


def test_bad_inputs():
    with pytest.raises(ValueError):
        allocate([RED, RED], [WEST])
    with pytest.raises(ValueError):
        allocate([RED], [WEST, WEST])
    with pytest.raises(ValueError):
        allocate([Candidate("stuck", (0.0, 0.0), 0.0, FW)], [WEST])
    with pytest.raises(ValueError):
        allocate([RED], [WEST], priority_weight=math.nan)


def _greedy_by_hand(cands, jobs, w):
    """The paper's greedy as written: again and again, the cheapest
    (cost, job, candidate) among the pairs still free."""
    free_j, free_c, out = set(range(len(jobs))), set(range(len(cands))), []
    while True:
        pairs = [(travel_time(c, j) - w * j.priority, ji, ci)
                 for ji, j in enumerate(jobs) for ci, c in enumerate(cands)
                 if ji in free_j and ci in free_c and c.type == j.aircraft_type and j.needs <= c.capabilities]
        if not pairs:
            return out
        _, ji, ci = min(pairs)
        out.append((cands[ci].name, jobs[ji].name))
        free_j.discard(ji)
        free_c.discard(ci)


def test_allocate_is_the_greedy_as_written_on_random_fleets():
    import random
    rnd = random.Random(5)
    types = list(AircraftType)
    for _ in range(300):
        cands = [Candidate(f"a{i}", (rnd.randint(-5, 5) * 100.0, rnd.randint(-5, 5) * 100.0),
                           rnd.choice([10.0, 15.0]), rnd.choice(types),
                           frozenset(rnd.sample(["camera", "lidar"], rnd.randint(0, 2))))
                 for i in range(rnd.randint(0, 6))]
        jobs = [Job(f"t{i}", (rnd.randint(-5, 5) * 100.0, rnd.randint(-5, 5) * 100.0), rnd.randint(0, 3),
                    rnd.choice(types), frozenset(rnd.sample(["camera", "lidar"], rnd.randint(0, 1))))
                for i in range(rnd.randint(0, 6))]
        w = rnd.choice([0.0, 60.0])
        got = [(a.aircraft, a.task) for a in allocate(cands, jobs, w)]
        assert got == _greedy_by_hand(cands, jobs, w)
