"""Fleet routing: more tasks than aircraft, each aircraft an ordered plan.

The paper's Algorithm 1 gives one task to each idle aircraft and leaves the
rest waiting (planner/allocation.py). Here every aircraft gets a sequence,
built with the paper's two primitives made real: CostInsertTaskToPlan (cost
of putting a task at the best place of an aircraft's plan) and
InsertTaskToPlan. Which task goes in next is chosen by regret-2 (the task that
would lose most by not getting its best aircraft goes first), then the plans
are improved by relocating tasks (within a plan and across plans) until no
move helps.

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

import numpy as np

Point = tuple[float, float]

_TOL = 1e-9
# MINIMAX breaks ties between equal makespans by total time, so the aircraft
# that are not the last one still fly short plans.
_MINIMAX_TIE = 1e-4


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
) -> FleetPlan:
    """Plan the whole fleet.

    ``len(works) <= len(vehicles)``: one task per aircraft; "paper" is
    Algorithm 1 exactly (what allocation.allocate returns), "optimal" the
    exact assignment of the same costs. Otherwise regret-2 insertion then
    relocate / or-opt local search, at most ``max_moves`` improving moves and
    ``max_sweeps`` passes over all tasks (a deterministic effort bound, not a
    clock).
    """
    _validate(vehicles, works, priority_weight, urgency)
    if len(works) <= len(vehicles):
        if one_per_vehicle == "optimal":
            from planner.baselines import optimal_assignment
            return optimal_assignment(vehicles, works, objective, priority_weight, urgency)
        pairs = paper_greedy(vehicles, works, priority_weight)
        routes = {v.name: () for v in vehicles}
        for vi, wi in pairs:
            routes[vehicles[vi].name] = (works[wi].name,)
        return evaluate(vehicles, works, routes, objective, priority_weight, urgency)
    solver = _Router(vehicles, works, objective, urgency)
    solver.insert_all()
    solver.relocate(max_moves, max_sweeps)
    routes = {v.name: tuple(works[j].name for j in solver.routes[r])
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


class _Router:
    """Mutable working state of one plan_fleet call (never escapes it).

    Distances come from one matrix: rows are "from" nodes (task exits 0..W-1,
    then aircraft positions W..W+V-1), columns task entries; so the inner
    loops are array gathers, not square roots.
    """

    def __init__(self, vehicles: Sequence[Vehicle], works: Sequence[Work],
                 objective: Objective, urgency: float) -> None:
        self.objective = objective
        self.kappa = urgency
        self.nv, self.nw = len(vehicles), len(works)
        vpos = np.array([v.position for v in vehicles], float).reshape(-1, 2)
        self.speed = np.array([v.speed for v in vehicles], float)
        self.endur = np.array([v.endurance for v in vehicles], float)
        self.has_home = np.array([v.home is not None for v in vehicles], bool)
        home = np.array([v.home if v.home is not None else v.position
                         for v in vehicles], float).reshape(-1, 2)
        entry = np.array([w.entry for w in works], float).reshape(-1, 2)
        exit_ = np.array([w.exit for w in works], float).reshape(-1, 2)
        src = np.vstack([exit_, vpos])
        self.dm = np.hypot(src[:, None, 0] - entry[None, :, 0],
                           src[:, None, 1] - entry[None, :, 1])        # (W+V, W)
        self.dmt = np.ascontiguousarray(self.dm[:self.nw].T)               # entry x exit
        # seconds from each task's exit (or the start, for an empty plan) home
        self.home_s = np.where(self.has_home[None, :],
                               np.hypot(src[:, None, 0] - home[None, :, 0],
                                        src[:, None, 1] - home[None, :, 1]), 0.0)
        self.home_s = self.home_s / self.speed[None, :]                 # (W+V, V)
        self.prio = np.array([w.priority for w in works], float)
        length = np.array([w.length for w in works], float)
        dur = np.array([w.duration for w in works], float)
        self.wtime = length[:, None] / self.speed[None, :] + dur[:, None]   # (W, V)
        self.able = np.array([[can_do(v, w) for v in vehicles] for w in works],
                             bool).reshape(self.nw, self.nv)
        self.routes: list[list[int]] = [[] for _ in vehicles]
        self.T = np.zeros(self.nv)          # plan time
        self.U = np.zeros(self.nv)          # Σ p · done (urgency term, unscaled)
        self.ret = np.zeros(self.nv)        # flight home after the last task
        self.arr: list[dict[str, np.ndarray]] = [{} for _ in vehicles]
        for r in range(self.nv):
            self._refresh(r)

    # -- one plan ---------------------------------------------------------
    def _stats(self, r: int, seq: list[int]) -> tuple[float, float, float, dict[str, np.ndarray]]:
        """Time, urgency sum, trip home and insertion arrays of plan ``seq``
        for vehicle ``r``: position k means "before the k-th task"."""
        s = self.speed[r]
        k = len(seq)
        tasks = np.array(seq, int)
        prev = np.concatenate([[self.nw + r], tasks]).astype(int)    # from-node per position
        nxt = np.concatenate([tasks, [0]]).astype(int)               # task after (dummy at end)
        has_next = np.arange(k + 1) < k
        leg = self.dm[prev[:-1], tasks] / s + self.wtime[tasks, r] if k else np.zeros(0)
        done = np.cumsum(leg)
        done_prev = np.concatenate([[0.0], done])
        t = float(done[-1]) if k else 0.0
        u = float(self.prio[tasks] @ done) if k else 0.0
        psuf = np.zeros(k + 1)
        if k:
            psuf[:k] = np.cumsum(self.prio[tasks][::-1])[::-1]
        back = float(self.home_s[prev[-1], r])
        old = np.where(has_next, self.dm[prev, nxt] / s, 0.0)
        return t, u, back, dict(prev=prev, nxt=nxt, has_next=has_next,
                                done_prev=done_prev, psuf=psuf, old=old)

    def _refresh(self, r: int) -> None:
        self.T[r], self.U[r], self.ret[r], self.arr[r] = self._stats(r, self.routes[r])

    def _insert_eval(self, J: np.ndarray, r: int, T: float, ret: float,
                     a: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """For tasks J into plan r at every position: (time added, urgency
        added), shape (len(J), positions); time inf where infeasible."""
        s = self.speed[r]
        d_in = self.dm.take(a["prev"], axis=0).take(J, axis=1).T / s
        hn = a["has_next"][None, :]
        d_out = self.dmt.take(a["nxt"], axis=0).take(J, axis=1).T / s
        wt = self.wtime[J, r][:, None]
        delta = d_in + wt + np.where(hn, d_out - a["old"][None, :], 0.0)
        if self.kappa:
            urg = self.prio[J, None] * (a["done_prev"][None, :] + d_in + wt) \
                + delta * a["psuf"][None, :]
        else:
            urg = np.zeros_like(delta)
        back = np.where(hn, ret, self.home_s[J, r][:, None])
        ok = self.able[J, r][:, None] & (T + delta + back <= self.endur[r] + 1e-6)
        return np.where(ok, delta, np.inf), np.where(ok, urg, 0.0)

    def _best_in_route(self, J: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CostInsertTaskToPlan: best (time added, urgency added, position)."""
        delta, urg = self._insert_eval(J, r, self.T[r], self.ret[r], self.arr[r])
        local = delta + self.kappa * urg
        pos = np.argmin(local, axis=1)
        rows = np.arange(len(J))
        return delta[rows, pos], urg[rows, pos], pos

    def _route_scores(self, delta: np.ndarray, urg: np.ndarray) -> np.ndarray:
        """Cost increase of the whole fleet plan for inserting in each route."""
        if self.objective is Objective.MINIMAX:
            m = self.T.max(initial=0.0)
            return (np.maximum(m, self.T[None, :] + delta) - m
                    + _MINIMAX_TIE * delta + self.kappa * urg)
        return delta + self.kappa * urg

    # -- construction: regret-2 insertion --------------------------------
    def insert_all(self) -> None:
        """Regret-2 insertion: the task whose best plan beats its second best
        by most goes in first (a task only one aircraft can take: infinite
        regret); ties to the cheaper insertion, then input order."""
        D = np.full((self.nw, self.nv), np.inf)
        G = np.zeros((self.nw, self.nv))
        P = np.zeros((self.nw, self.nv), int)
        left = np.arange(self.nw)
        for r in range(self.nv):
            D[:, r], G[:, r], P[:, r] = self._best_in_route(left, r)
        alive = np.ones(self.nw, bool)
        minisum = self.objective is Objective.MINISUM
        sc = self._route_scores(D, G)
        while alive.any():
            if not minisum:        # makespan moved: every score may change
                sc = self._route_scores(D, G)
            rows = np.flatnonzero(alive)
            live = sc[rows]
            if self.nv >= 2:
                two = np.partition(live, 1, axis=1)
                b1, b2 = two[:, 0], two[:, 1]
            else:
                b1 = live[:, 0]
                b2 = np.full_like(b1, np.inf)
            feas = np.isfinite(b1)
            if not feas.any():
                return          # what is left fits nowhere: unassigned
            with np.errstate(invalid="ignore"):
                regret = np.where(np.isfinite(b2), b2 - b1, np.inf)
            regret = np.where(feas, regret, -np.inf)
            top = np.flatnonzero(regret == regret.max())
            if len(top) > 1:
                top = top[b1[top] == b1[top].min()]
            j = int(rows[top[0]])
            r = int(np.argmin(sc[j]))
            self.routes[r].insert(int(P[j, r]), j)
            self._refresh(r)
            alive[j] = False
            left = np.flatnonzero(alive & self.able[:, r])
            if len(left):
                D[left, r], G[left, r], P[left, r] = self._best_in_route(left, r)
                if minisum:
                    sc[left, r] = D[left, r] + self.kappa * G[left, r]

    # -- improvement: relocate --------------------------------------------
    def _internal_cost(self, T: np.ndarray, U: np.ndarray) -> float:
        if self.objective is Objective.MINIMAX:
            return float(T.max(initial=0.0) + _MINIMAX_TIE * T.sum() + self.kappa * U.sum())
        return float(T.sum() + self.kappa * U.sum())

    def _flatten(self) -> None:
        """All plans' insertion positions in one set of arrays, so moving one
        task is priced against every place in the fleet at once."""
        a = self.arr
        sizes = [len(x["prev"]) for x in a]
        self.flat = {k: np.concatenate([x[k] for x in a]) for k in a[0]}
        self.flat["rid"] = np.repeat(np.arange(self.nv), sizes)

    def _eval_seg(self, seg: list[int], F: dict[str, np.ndarray], T: np.ndarray,
                  ret: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segment ``seg`` (flown in order) at each position of F: (time
        added, urgency added). Urgency is only priced for one task (longer
        segments are not tried when urgency > 0)."""
        rid = F["rid"]
        s = self.speed[rid]
        first, last = seg[0], seg[-1]
        inner = float(sum(self.dm[x, y] for x, y in zip(seg, seg[1:])))
        wt = self.wtime[seg][:, rid].sum(axis=0)
        d_in = self.dm[F["prev"], first] / s
        d_out = self.dm[last, F["nxt"]] / s
        hn = F["has_next"]
        delta = d_in + inner / s + wt + np.where(hn, d_out - F["old"], 0.0)
        urg = (self.prio[first] * (F["done_prev"] + d_in + wt) + delta * F["psuf"]
               if self.kappa else np.zeros_like(delta))
        back = np.where(hn, ret[rid], self.home_s[last, rid])
        ok = self.able[seg][:, rid].all(axis=0) & (T[rid] + delta + back <= self.endur[rid] + 1e-6)
        return np.where(ok, delta, np.inf), np.where(ok, urg, 0.0)

    def relocate(self, max_moves: int, max_sweeps: int) -> None:
        """Move a task, or a run of 2-3 consecutive tasks (or-opt), to the
        place (any plan, its own included) where the fleet cost drops most;
        sweep until a sweep changes nothing or the move budget is spent."""
        moves = 0
        improved = True
        seg_lengths = (1, 2, 3) if self.kappa == 0 else (1,)
        self._flatten()
        sweeps = 0
        while improved and moves < max_moves and sweeps < max_sweeps:
            improved = False
            sweeps += 1
            for k in seg_lengths:
                for a in range(self.nv):
                    i = 0
                    while i + k <= len(self.routes[a]) and moves < max_moves:
                        if self._try_move(a, i, k):
                            moves += 1
                            improved = True
                            self._flatten()
                        else:
                            i += 1

    def _try_move(self, a: int, i: int, k: int) -> bool:
        seg = self.routes[a][i:i + k]
        seq_a = self.routes[a][:i] + self.routes[a][i + k:]
        Ta, Ua, reta, arr_a = self._stats(a, seq_a)
        T = self.T.copy()
        U = self.U.copy()
        ret = self.ret.copy()
        T[a], U[a], ret[a] = Ta, Ua, reta
        F = self.flat
        other = F["rid"] != a
        Fo = {key: v[other] for key, v in F.items()}
        Fa = dict(arr_a, rid=np.full(len(arr_a["prev"]), a))
        d1, u1 = self._eval_seg(seg, Fo, T, ret)
        d2, u2 = self._eval_seg(seg, Fa, T, ret)
        delta = np.concatenate([d1, d2])
        urg = np.concatenate([u1, u2])
        rid = np.concatenate([Fo["rid"], Fa["rid"]])
        pos = np.concatenate([_positions(Fo["rid"]), np.arange(len(d2))])
        if self.objective is Objective.MINIMAX:
            order = np.argsort(-T, kind="stable")
            first = T[order[0]]
            second = T[order[1]] if self.nv > 1 else 0.0
            rest = np.where(rid == order[0], second, first)
            cost = (np.maximum(rest, T[rid] + delta) + _MINIMAX_TIE * (T.sum() + delta)
                    + self.kappa * (U.sum() + urg))
        else:
            cost = T.sum() + delta + self.kappa * (U.sum() + urg)
        best = int(np.argmin(cost))
        if not cost[best] < self._internal_cost(self.T, self.U) - 1e-7:
            return False
        b, p = int(rid[best]), int(pos[best])
        if b == a:
            seq_a[p:p] = seg
            if seq_a == self.routes[a]:
                return False
            self.routes[a] = seq_a
            self._refresh(a)
        else:
            self.routes[a] = seq_a
            self.routes[b][p:p] = seg
            self._refresh(a)
            self._refresh(b)
        return True


def _positions(rid: np.ndarray) -> np.ndarray:
    """Index of each flat position inside its own plan (rid is sorted)."""
    if len(rid) == 0:
        return np.zeros(0, int)
    starts = np.flatnonzero(np.r_[True, rid[1:] != rid[:-1]])
    counts = np.diff(np.r_[starts, len(rid)])
    return np.arange(len(rid)) - np.repeat(starts, counts)
