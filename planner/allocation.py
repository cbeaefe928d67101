"""Task allocation, the paper's Algorithm 1: give each unallocated task to
the available aircraft that can reach it at least cost.

Cost of aircraft i for task j (the paper's J = min Σ(t_ij, p_j)):
    cost = t_ij − priority_weight · p_j
where t_ij is the straight-line travel time and p_j the task's priority
(higher = more urgent). ``priority_weight`` is seconds of travel one unit of
priority is worth, so an urgent far task can beat a routine near one.

Sequential greedy: repeatedly commit the cheapest (aircraft, task) pair among
idle able aircraft and unassigned tasks. With fewer tasks than aircraft (the
paper's case) every task is served; extra tasks stay unassigned until an
aircraft is free again. Greedy is not optimal in general; the exact baseline
is an assignment solver. Pure: no clock, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from planner.mission.model import AircraftType


@dataclass(frozen=True)
class Candidate:
    """An aircraft that is ALIVE and idle, where it is now (local metres)."""

    name: str
    position: tuple[float, float]
    speed: float
    type: AircraftType
    capabilities: frozenset[str] = frozenset()   # all it can do, type-implied ones included


@dataclass(frozen=True)
class Job:
    """A task waiting for an aircraft: where it starts, how urgent it is,
    which airframe can do it."""

    name: str
    entry: tuple[float, float]
    priority: float
    aircraft_type: AircraftType
    needs: frozenset[str] = frozenset()          # capabilities the task requires


@dataclass(frozen=True)
class Assignment:
    """A decision, with the sentence that explains it to the operator."""

    aircraft: str
    task: str
    travel_time: float
    cost: float
    reason: str


def travel_time(c: Candidate, j: Job) -> float:
    """Seconds to fly straight from the candidate to the job's entry."""
    if not (math.isfinite(c.speed) and c.speed > 0):
        raise ValueError(f"candidate {c.name!r}: speed must be > 0, got {c.speed!r}")
    return math.dist(c.position, j.entry) / c.speed


def insertion_cost(c: Candidate, j: Job, priority_weight: float) -> float:
    """Cost of giving job ``j`` to candidate ``c``: lower is better."""
    return travel_time(c, j) - priority_weight * j.priority


def allocate(
    candidates: Sequence[Candidate],
    jobs: Sequence[Job],
    priority_weight: float = 60.0,
) -> list[Assignment]:
    """Assign jobs to candidates, cheapest pair first, one job each.

    Ties go to the earlier job, then the earlier candidate, so the same
    input always gives the same plan. A job no idle candidate of its type
    can take is left out of the result.
    """
    for kind, items in (("candidate", candidates), ("job", jobs)):
        names = [item.name for item in items]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate {kind} names: {names}")
    if not math.isfinite(priority_weight):
        raise ValueError(f"priority_weight must be finite, got {priority_weight!r}")

    costs: dict[tuple[int, int], tuple[float, float]] = {}
    for ji, job in enumerate(jobs):
        for ci, cand in enumerate(candidates):
            if cand.type == job.aircraft_type and job.needs <= cand.capabilities:
                t = travel_time(cand, job)
                costs[(ji, ci)] = (t - priority_weight * job.priority, t)

    free_jobs = set(range(len(jobs)))
    free_cands = set(range(len(candidates)))
    result: list[Assignment] = []
    # the cheapest pair left, each time: the first of the sorted pairs whose
    # job and candidate are both still free
    for cost, ji, ci in sorted((cost, ji, ci) for (ji, ci), (cost, _) in costs.items()):
        if ji not in free_jobs or ci not in free_cands:
            continue
        job, cand = jobs[ji], candidates[ci]
        others = sorted((costs[(ji, k)][0], k) for k in free_cands
                        if k != ci and (ji, k) in costs)
        result.append(Assignment(
            aircraft=cand.name,
            task=job.name,
            travel_time=costs[(ji, ci)][1],
            cost=cost,
            reason=_reason(cand, job, cost, costs[(ji, ci)][1],
                           [(candidates[k].name, c) for c, k in others]),
        ))
        free_jobs.discard(ji)
        free_cands.discard(ci)
    return result


def _reason(cand: Candidate, job: Job, cost: float, travel: float,
            others: list[tuple[str, float]]) -> str:
    rest = ", ".join(f"{name} {c:.1f}" for name, c in others) if others else "none"
    return (f"{cand.name} takes {job.name}: cost {cost:.1f} "
            f"(travel {travel:.1f} s, priority {job.priority:g}); others: {rest}")
