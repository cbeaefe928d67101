"""Fleet routing: more tasks than aircraft, each aircraft an ordered plan.

The paper's Algorithm 1 gives one task to each idle aircraft and leaves the
rest waiting (planner/allocation.py). Here every aircraft gets a sequence,
built with the paper's two primitives made real: CostInsertTaskToPlan (cost
of putting a task at the best place of an aircraft's plan) and
InsertTaskToPlan. Which task goes in next is chosen by regret-2 (the task that
would lose most by not getting its best aircraft goes first), then the plans
are improved by local moves (relocate, or-opt, tail exchange) and by ruin and
recreate; that search lives in planner/route_search.py.

Time of a plan: straight-line flight from the aircraft's position to the
first task's entry, the task itself (length / speed + duration), then from
its exit to the next task's entry, and so on. The trip home is not part of
the objective, but it is part of endurance: a plan is only feasible if its
time plus the flight from its last exit to ``home`` fits in ``endurance``.

Cost of a fleet plan (lower is better)::

    cost = T + urgency · Σ p_j · done_j − priority_weight · Σ p_j
           (served tasks only)

with T = Σ plan times (MINISUM) or max plan time (MINIMAX). The last term is
the paper's −priority_weight · p_j, so a one-task-per-aircraft plan costs what
allocation.py says; with everything served it is a constant, so priority only
changes the order of flying through ``urgency`` (seconds of cost per second
an urgent task of priority 1 waits; 0 = priorities decide only who is served
first when not all can be, as in the paper). Serving tasks comes first: a plan
never leaves out a task it can fit.

With no more tasks than aircraft the paper's behaviour is kept exactly
(sequential greedy, one task each, same ties as allocation.allocate); pass
``one_per_vehicle="optimal"`` for the exact assignment instead.

Pure: no clock, no I/O, deterministic (ties go to input order).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

Point = tuple[float, float]



@dataclass(frozen=True)
class Vehicle:
    """An aircraft able to take work, where it is now (local metres).

    ``endurance``: seconds of flight left, reserve already removed. ``home``:
    where it must still be able to fly back to at the end (None: no check).
    """

    name: str
    position: Point
    speed: float
    capabilities: frozenset[str]
    endurance: float = math.inf
    home: Point | None = None


@dataclass(frozen=True)
class Work:
    """A task as the router sees it: flown from ``entry`` to ``exit``,
    ``length`` metres of flight while doing it plus ``duration`` seconds
    (hover, photo); ``needs`` are capabilities the aircraft must all have."""

    name: str
    entry: Point
    exit: Point
    length: float = 0.0
    duration: float = 0.0
    priority: float = 0.0
    needs: frozenset[str] = frozenset()


class Objective(str, Enum):
    """MINISUM: total flight time of the fleet. MINIMAX: time the last task
    is done (the mission's makespan). Chosen in the mission file."""

    MINISUM = "minisum"
    MINIMAX = "minimax"


@dataclass(frozen=True)
class FleetPlan:
    """Each aircraft's ordered task names, when it finishes its last task,
    the plan's cost (module docstring) and the tasks nobody can take."""

    routes: Mapping[str, tuple[str, ...]] = field(hash=False)
    finish: Mapping[str, float] = field(hash=False)
    cost: float
    unassigned: tuple[str, ...]


def can_do(vehicle: Vehicle, work: Work) -> bool:
    """Capability matching: every need of the task is a capability of the
    aircraft (an aircraft type is simply one capability, e.g. 'fixedwing')."""
    return work.needs <= vehicle.capabilities


def route_timing(vehicle: Vehicle, route: Sequence[Work]) -> tuple[list[float], float, float]:
    """(done time of each task, plan time, flight home after the last task)."""
    t = 0.0
    pos = vehicle.position
    done: list[float] = []
    for w in route:
        t += math.dist(pos, w.entry) / vehicle.speed
        t += w.length / vehicle.speed + w.duration
        done.append(t)
        pos = w.exit
    back = 0.0 if vehicle.home is None else math.dist(pos, vehicle.home) / vehicle.speed
    return done, t, back


def evaluate(
    vehicles: Sequence[Vehicle],
    works: Sequence[Work],
    routes: Mapping[str, Sequence[str]],
    objective: Objective = Objective.MINISUM,
    priority_weight: float = 60.0,
    urgency: float = 0.0,
) -> FleetPlan:
    """Check and price a plan from anyone (ours, a baseline, a test): the one
    yardstick every solver is measured with. ValueError if it gives a task
    twice, to an aircraft that cannot do it, or beyond an endurance."""
    _validate(vehicles, works, priority_weight, urgency)
    by_name = {w.name: w for w in works}
    seen: set[str] = set()
    out: dict[str, tuple[str, ...]] = {}
    finish: dict[str, float] = {}
    times: list[float] = []
    urgent = 0.0
    served_priority = 0.0
    for v in vehicles:
        names = tuple(routes.get(v.name, ()))
        seq = []
        for n in names:
            if n not in by_name:
                raise ValueError(f"unknown task {n!r} in route of {v.name!r}")
            if n in seen:
                raise ValueError(f"task {n!r} planned twice")
            seen.add(n)
            w = by_name[n]
            if not can_do(v, w):
                raise ValueError(f"{v.name!r} cannot do {n!r}: needs {sorted(w.needs)}")
            seq.append(w)
        done, t, back = route_timing(v, seq)
        if seq and t + back > v.endurance + 1e-6:
            raise ValueError(f"{v.name!r}: plan needs {t + back:.1f} s, endurance {v.endurance:.1f} s")
        urgent += sum(w.priority * d for w, d in zip(seq, done))
        served_priority += sum(w.priority for w in seq)
        out[v.name] = names
        finish[v.name] = t
        times.append(t)
    extra = set(routes) - {v.name for v in vehicles}
    if extra:
        raise ValueError(f"routes for unknown aircraft: {sorted(extra)}")
    total = _objective_value(objective, times)
    cost = total + urgency * urgent - priority_weight * served_priority
    unassigned = tuple(w.name for w in works if w.name not in seen)
    return FleetPlan(out, finish, cost, unassigned)


def _objective_value(objective: Objective, times: Sequence[float]) -> float:
    if objective is Objective.MINIMAX:
        return max(times, default=0.0)
    return float(sum(times))


def _validate(vehicles: Sequence[Vehicle], works: Sequence[Work],
              priority_weight: float, urgency: float) -> None:
    for kind, items in (("vehicle", vehicles), ("work", works)):
        names = [i.name for i in items]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate {kind} names: {names}")
    for v in vehicles:
        if not (math.isfinite(v.speed) and v.speed > 0):
            raise ValueError(f"vehicle {v.name!r}: speed must be > 0, got {v.speed!r}")
        if math.isnan(v.endurance):
            raise ValueError(f"vehicle {v.name!r}: endurance is NaN")
    for w in works:
        if not (w.length >= 0 and w.duration >= 0 and math.isfinite(w.priority)):
            raise ValueError(f"work {w.name!r}: length/duration must be >= 0, priority finite")
    if not (math.isfinite(priority_weight) and math.isfinite(urgency) and urgency >= 0):
        raise ValueError("priority_weight must be finite and urgency finite >= 0")


def plan_fleet(
    vehicles: Sequence[Vehicle],
    works: Sequence[Work],
    objective: Objective = Objective.MINISUM,
    priority_weight: float = 60.0,
    urgency: float = 0.0,
    one_per_vehicle: Literal["paper", "optimal"] = "paper",
    max_moves: int = 100_000,
    max_sweeps: int = 4,
    search_rounds: int | None = None,
    seed: int = 0,
) -> FleetPlan:
    """Plan the whole fleet.

    ``len(works) <= len(vehicles)``: one task per aircraft; "paper" is
    Algorithm 1 exactly (what allocation.allocate returns), "optimal" the
    exact assignment of the same costs. Otherwise (planner/route_search.py)
    regret-2 insertion, relocate / or-opt local search (at most ``max_moves``
    improving moves and ``max_sweeps`` passes) with tail exchanges between
    plans for small fleets, then ``search_rounds`` rounds
    of ruin and recreate seeded by ``seed`` (None: a number that shrinks
    with the instance, see default_search_rounds). Every bound is a count,
    not a clock: the same input gives the same plan.
    """
    _validate(vehicles, works, priority_weight, urgency)
    if not vehicles:
        # every aircraft DEAD or out of reach while tasks remain (the soak: one
        # killed, the other landed by the operator): nobody, nothing planned
        return evaluate(vehicles, works, {}, objective, priority_weight, urgency)
    if len(works) <= len(vehicles):
        if one_per_vehicle == "optimal":
            from planner.baselines import optimal_assignment
            return optimal_assignment(vehicles, works, objective, priority_weight, urgency)
        pairs = paper_greedy(vehicles, works, priority_weight)
        routes = {v.name: () for v in vehicles}
        for vi, wi in pairs:
            routes[vehicles[vi].name] = (works[wi].name,)
        return evaluate(vehicles, works, routes, objective, priority_weight, urgency)
    from planner.route_search import FleetSearch, default_search_rounds
    search = FleetSearch(vehicles, works, objective, urgency, seed)
    search.insert_all()
    search.local_search(max_moves, max_sweeps)
    rounds = default_search_rounds(len(vehicles), len(works)) if search_rounds is None else search_rounds
    if rounds > 0:
        changed = search.ruin_recreate(rounds)
        search.local_search(max_moves, max_sweeps, plans=changed)
    routes = {v.name: tuple(works[j].name for j in search.routes[r])
              for r, v in enumerate(vehicles)}
    return evaluate(vehicles, works, routes, objective, priority_weight, urgency)


def one_task_feasible(v: Vehicle, w: Work) -> bool:
    """Can ``v`` fly ``w`` alone, capability and endurance (with the trip
    home) both respected?"""
    if not can_do(v, w):
        return False
    _, t, back = route_timing(v, [w])
    return t + back <= v.endurance + 1e-6


def paper_cost(v: Vehicle, w: Work, priority_weight: float) -> float:
    """The paper's cost: travel time to the task's entry − weight · priority."""
    return math.dist(v.position, w.entry) / v.speed - priority_weight * w.priority


def paper_greedy(vehicles: Sequence[Vehicle], works: Sequence[Work],
                 priority_weight: float) -> list[tuple[int, int]]:
    """Algorithm 1 as allocation.allocate runs it: commit the cheapest
    (aircraft, task) pair, one task each; ties to the earlier task, then the
    earlier aircraft. Returns (vehicle index, work index) in commit order."""
    pairs = sorted(
        (paper_cost(v, w, priority_weight), wi, vi)
        for wi, w in enumerate(works) for vi, v in enumerate(vehicles)
        if one_task_feasible(v, w))
    used_v: set[int] = set()
    used_w: set[int] = set()
    out: list[tuple[int, int]] = []
    for _, wi, vi in pairs:   # sorted once: the min among free pairs is the next one
        if wi in used_w or vi in used_v:
            continue
        out.append((vi, wi))
        used_v.add(vi)
        used_w.add(wi)
    return out
