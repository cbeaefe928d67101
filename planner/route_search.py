"""The search behind routing.plan_fleet: build plans, then improve them.

Three stages, each bounded by a deterministic effort count (never a clock):

1. Regret-2 insertion (CostInsertTaskToPlan / InsertTaskToPlan of the paper,
   with the task that would lose most by waiting going first).
2. Relocate / or-opt local search: move a task or a run of 2-3 tasks to the
   place in the fleet where the cost drops most.
3. Ruin and recreate (large neighbourhood search): take out a few related
   tasks (near each other, or from the route that sets the makespan), put
   them back at their cheapest places, keep the result under a simulated
   annealing rule; the best plan seen is returned. Seeded, so deterministic.

Every aircraft's insertion places live in one (aircraft x place) matrix, so
pricing one task against the whole fleet is a handful of array gathers;
after a change only the changed aircraft's row is rewritten.

Pure: no clock, no I/O. Internal module: use routing.plan_fleet.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

import numpy as np

from planner.routing import Objective, Vehicle, Work, can_do

# MINIMAX breaks ties between equal makespans by total time, so the aircraft
# that are not the last one still fly short plans.
MINIMAX_TIE = 1e-4
_EPS = 1e-6
# Above this many tasks a move or insertion is priced only at places near
# the task (GRANULAR_K nearest on each side) and at every plan's two ends.
GRANULAR_FROM = 200
GRANULAR_K = 12
# Tail exchanges try every pair of plans at every cut: up to this many tasks.
TAILS_UP_TO = 400
TAILS_FLEET_UP_TO = 40
# Simulated annealing starts at this fraction of the cost / sqrt(tasks) and
# cools a hundredfold. MINIMAX runs warmer: its cost is one plan's time, full
# of plateaus where most moves change nothing (10 x 30, four seeds: worst gap
# to OR-Tools 8.2 % at 0.05, 0.2 % at 0.15).
TEMPERATURE = 0.05
TEMPERATURE_MINIMAX = 0.15
# Ruin and recreate skips each place with this probability when putting a
# task back (the "blinks" of SISR, Christiaens & Vanden Berghe 2020).
BLINK = 0.02
# Plans longer than this are priced with array operations in _stats.
STATS_ARRAYS_FROM = 24
# relocate screens this many runs of a plan at a time with arrays, and only
# tries the moves the screen cannot rule out by this margin (a move must win
# 1e-7 s; the screen's roundings are far smaller).
SCREEN_RUNS = 32
SCREEN_SLACK = 5e-8


class FleetSearch:
    """Mutable working state of one plan_fleet call (never escapes it).

    Distances come from one matrix: rows are "from" nodes (task exits 0..W-1,
    then aircraft positions W..W+V-1), columns task entries.
    """

    def __init__(self, vehicles: Sequence[Vehicle], works: Sequence[Work],
                 objective: Objective, urgency: float, seed: int = 0) -> None:
        self.objective = objective
        self.minimax = objective is Objective.MINIMAX
        self.kappa = urgency
        self.nv, self.nw = len(vehicles), len(works)
        vpos = np.array([v.position for v in vehicles], float).reshape(-1, 2)
        self.speed = np.array([v.speed for v in vehicles], float)
        self.endur = np.array([v.endurance for v in vehicles], float)
        self.bounded = bool(np.isfinite(self.endur).any())   # else skip endurance checks
        has_home = np.array([v.home is not None for v in vehicles], bool)
        home = np.array([v.home if v.home is not None else v.position
                         for v in vehicles], float).reshape(-1, 2)
        entry = np.array([w.entry for w in works], float).reshape(-1, 2)
        exit_ = np.array([w.exit for w in works], float).reshape(-1, 2)
        src = np.vstack([exit_, vpos])
        # one more column, "nothing next", 0 m from anywhere: the end of a
        # plan is priced like any other place
        self.dm = np.zeros((self.nw + self.nv, self.nw + 1))
        self.dm[:, :self.nw] = _distances(src, entry)                      # (W+V, W+1)
        # seconds from each task's exit (or the start, for an empty plan) home
        self.home_s = np.where(has_home[None, :],
                               _distances(src, home), 0.0)
        self.home_s = self.home_s / self.speed[None, :]                   # (W+V, V)
        self.prio = np.array([w.priority for w in works], float)
        length = np.array([w.length for w in works], float)
        dur = np.array([w.duration for w in works], float)
        self.wtime = length[:, None] / self.speed[None, :] + dur[:, None]   # (W, V)
        # capability matching once per distinct (needs, capabilities) pair
        needs = sorted({w.needs for w in works}, key=sorted)
        caps = sorted({v.capabilities for v in vehicles}, key=sorted)
        table = np.array([[can_do(Vehicle("", (0.0, 0.0), 1.0, c), Work("", (0.0, 0.0), (0.0, 0.0), needs=n))
                           for c in caps] for n in needs], bool).reshape(len(needs), len(caps))
        wi = np.array([needs.index(w.needs) for w in works], int)
        vi = np.array([caps.index(v.capabilities) for v in vehicles], int)
        self.able = table[wi[:, None], vi[None, :]].reshape(self.nw, self.nv)
        self.dmT = np.ascontiguousarray(self.dm.T)                          # (W+1, W+V)
        # aircraft-major copies: stage 1 reads one aircraft's row at a time
        self.wtimeT = np.ascontiguousarray(self.wtime.T)                    # (V, W)
        self.ableT = np.ascontiguousarray(self.able.T)                      # (V, W)
        self.homeT = np.ascontiguousarray(self.home_s[:self.nw].T)          # (V, W)
        self.able_all = self.able.all(axis=1).tolist()    # tasks any aircraft can do
        self.length, self.dur = length, dur
        self.length_l, self.dur_l = length.tolist(), dur.tolist()
        # the same as Python lists, for the per-plan loops (distances are read
        # with dm.item: listing 1.1 M of them would cost more than the reads)
        self.wtime_l = self.wtime.tolist()
        self.home_l = self.home_s.tolist()
        self.prio_l = self.prio.tolist()
        self.speed_l = self.speed.tolist()
        # tasks related to each task (nearest entries first), for the ruin step
        self.entry = entry
        self.rng = random.Random(seed)
        self.nprng = np.random.default_rng(seed)
        self.routes: list[list[int]] = [[] for _ in vehicles]
        self.T = np.zeros(self.nv)          # plan time
        self.U = np.zeros(self.nv)          # Σ p · done (urgency term, unscaled)
        self.ret = np.zeros(self.nv)        # flight home after the last task
        self.near_in = self.near_out = None
        self._ends_cache: np.ndarray | None = None
        if self.nw > GRANULAR_FROM:
            k = GRANULAR_K
            exits = self.dm[:self.nw, :self.nw].copy()
            np.fill_diagonal(exits, np.inf)
            entries = self.dmT[:self.nw, :self.nw].copy()   # the same, one row per entry
            np.fill_diagonal(entries, np.inf)
            self.near_in = np.argpartition(entries, k, axis=1)[:, :k].copy()  # exit near j's entry
            self.near_out = np.argpartition(exits, k, axis=1)[:, :k].copy()   # entry near j's exit
        self._layout([1] * self.nv)
        for r in range(self.nv):
            self._refresh(r)

    # -- the place table ----------------------------------------------------

    def _layout(self, need: Sequence[int]) -> None:
        """Give every aircraft a slot range twice the places it needs (at
        least 4) in flat arrays, and rewrite all of them. Called again only
        when a plan outgrows its range, so growth costs O(1) amortised."""
        cap = np.maximum(4, 2 * np.asarray(need, int)).astype(int)
        self.cap = cap
        # slot 0 is never a place: where tasks in no plan point (slot_of)
        self.off = np.concatenate([[1], 1 + np.cumsum(cap)[:-1]]).astype(int)
        size = 1 + int(cap.sum())
        self.Frid = np.concatenate([[0], np.repeat(np.arange(self.nv), cap)])   # aircraft of each slot
        self.Finv = 1.0 / self.speed[self.Frid]          # its seconds per metre
        # rows: node flown from before the place, task after it (W if none)
        self.Fi = np.zeros((2, size), int)
        # rows: seconds prev -> next now, done time of the task before,
        # Σ priority of the tasks after
        self.Ff = np.zeros((3, size))
        self.Fvalid = np.zeros(size, bool)   # slot holds a place
        self.off_l = self.off.tolist()
        self.slot_of = np.zeros(self.nw, int)   # slot of the place before each task
        self.lens = np.zeros(self.nv, int)      # tasks in each plan
        for r in range(self.nv):
            self._write(r, self._stats(r, self.routes[r])[3])

    def _write(self, r: int, places: tuple[list, ...]) -> None:
        o, n = self.off_l[r], len(places[0])
        for row, values in zip((*self.Fi, *self.Ff), places):
            row[o:o + n] = values
        self.Fvalid[o:o + n] = True
        self.Fvalid[o + n:o + int(self.cap[r])] = False
        self.slot_of[places[1][:n - 1]] = np.arange(o, o + n - 1)   # the plan's tasks
        self.lens[r] = n - 1
        self._ends_cache = None

    def _flat(self) -> tuple[np.ndarray, ...]:
        return (self.Fi[0], self.Fi[1], self.Ff[0], self.Ff[1], self.Ff[2])

    def _candidates(self, first: int, last: int) -> tuple[np.ndarray, tuple[np.ndarray, ...], np.ndarray, np.ndarray, np.ndarray]:
        """Places worth pricing for a run from ``first`` to ``last``: all of
        them for small instances; for large ones (granular neighbourhood)
        the places after the tasks whose exit is nearest to its entry,
        before the tasks whose entry is nearest to its exit, and every
        plan's start and end. Returns (slots, places, aircraft, seconds per
        metre, valid)."""
        if self.near_in is None:
            return (np.arange(len(self.Frid)), self._flat(), self.Frid, self.Finv, self.Fvalid)
        idx = self._near_slots(first, last)
        fi, ff = self.Fi[:, idx], self.Ff[:, idx]
        return (idx, (fi[0], fi[1], ff[0], ff[1], ff[2]), self.Frid[idx],
                self.Finv[idx], self.Fvalid[idx])

    def _near_slots(self, first: int, last: int) -> np.ndarray:
        """The granular candidate slots of _candidates for one run (an
        empty plan's place twice: ruin and recreate's blinks draw one
        number per slot, so the list keeps its length)."""
        return np.concatenate([self.slot_of[self.near_in[first]] + 1,
                               self.slot_of[self.near_out[last]], self.off, self.off + self.lens])

    def _ends(self) -> np.ndarray:
        """Every plan's first place and, if it has tasks, its last (an
        empty plan's only place once), for the screen: the same for every
        run, cached until a plan changes."""
        if self._ends_cache is None:
            self._ends_cache = np.concatenate([self.off, (self.off + self.lens)[self.lens > 0]])
        return self._ends_cache

    def _stats(self, r: int, seq: Sequence[int]) -> tuple[float, float, float, tuple[Sequence, ...]]:
        """Time, urgency sum, trip home and insertion places of plan ``seq``
        for vehicle ``r``: place k means "before the k-th task". Plain
        Python for short plans (array calls cost more than they save),
        arrays for long ones; both add in the same order, so the same
        plan gets the same figures to the last bit."""
        if len(seq) > STATS_ARRAYS_FROM:
            return self._stats_arrays(r, seq)
        s = self.speed_l[r]
        dm, wt, prio = self.dm.item, self.wtime_l, self.prio_l
        node = self.nw + r
        prev = [node]
        old = []
        dprev = [0.0]
        t = u = 0.0
        for j in seq:
            leg = dm(node, j) / s
            old.append(leg)
            t += leg + wt[j][r]
            u += prio[j] * t
            dprev.append(t)
            node = j
            prev.append(j)
        old.append(0.0)
        psuf = [0.0] * (len(seq) + 1)
        acc = 0.0
        for k in range(len(seq) - 1, -1, -1):
            acc += prio[seq[k]]
            psuf[k] = acc
        nxt = list(seq) + [self.nw]
        back = self.home_l[node][r]
        return t, u, back, (prev, nxt, old, dprev, psuf)

    def _stats_arrays(self, r: int, seq: Sequence[int]) -> tuple[float, float, float, tuple[np.ndarray, ...]]:
        """_stats for a long plan: one gather per quantity, cumulative sums
        in flight order (the loop's order, so its roundings too)."""
        sq = np.asarray(seq, int)
        n = len(sq)
        prev = np.empty(n + 1, int)
        prev[0] = self.nw + r
        prev[1:] = sq
        nxt = np.empty(n + 1, int)
        nxt[:n] = sq
        nxt[n] = self.nw
        old = np.zeros(n + 1)
        old[:n] = self.dm[prev[:n], sq] / self.speed_l[r]
        done = np.cumsum(old[:n] + self.wtime[sq, r])
        dprev = np.zeros(n + 1)
        dprev[1:] = done
        p = self.prio[sq]
        psuf = np.zeros(n + 1)
        psuf[:n] = np.cumsum(p[::-1])[::-1]
        u = float(np.cumsum(p * done)[-1])
        return float(done[-1]), u, self.home_l[int(sq[-1])][r], (prev, nxt, old, dprev, psuf)

    def _refresh(self, r: int) -> None:
        """Recompute aircraft ``r``'s totals and rewrite its places."""
        t, u, back, places = self._stats(r, self.routes[r])
        self.T[r], self.U[r], self.ret[r] = t, u, back
        if len(places[0]) > self.cap[r]:
            self._grow(r, 2 * len(places[0]))
        self._write(r, places)

    def _grow(self, r: int, cap: int) -> None:
        """Move plan r to a new slot range of ``cap`` slots at the end (its
        old range becomes dead slots): doubling keeps growth O(1) amortised."""
        start = len(self.Frid)
        self.Fvalid[self.off_l[r]:self.off_l[r] + int(self.cap[r])] = False
        self.Fi = np.concatenate([self.Fi, np.zeros((2, cap), int)], axis=1)
        self.Ff = np.concatenate([self.Ff, np.zeros((3, cap))], axis=1)
        self.Fvalid = np.concatenate([self.Fvalid, np.zeros(cap, bool)])
        self.Frid = np.concatenate([self.Frid, np.full(cap, r)])
        self.Finv = np.concatenate([self.Finv, np.full(cap, 1.0 / self.speed_l[r])])
        self.off[r], self.cap[r] = start, cap
        self.off_l[r] = start

    def _place_eval(self, seg: Sequence[int], r, inv, places: tuple[np.ndarray, ...],
                    valid: np.ndarray, T: np.ndarray, ret: np.ndarray) -> tuple[np.ndarray, np.ndarray | float]:
        """Segment ``seg`` (flown in order) at each place: (time added,
        urgency added), inf time where the aircraft cannot do it or its
        endurance (with the way home) would not last. ``r`` is the aircraft
        of each place (an index array, or one int) and ``inv`` its seconds
        per metre. Urgency is exact for one task (longer runs only move when
        urgency is 0)."""
        prev, nxt, old, dprev, psuf = places
        first, last = seg[0], seg[-1]
        if len(seg) == 1:
            metres, dur = self.length_l[first], self.dur_l[first]
            able_all = self.able_all[first]
        else:
            metres = (sum(self.dm.item(x, y) for x, y in zip(seg, seg[1:]))
                      + sum(self.length_l[j] for j in seg))
            dur = sum(self.dur_l[j] for j in seg)
            able_all = all(self.able_all[j] for j in seg)
        delta = self._added(first, last, metres, dur, prev, nxt, old, inv)
        ok = valid
        if not able_all:
            able = self.able[first] if len(seg) == 1 else self.able[seg].all(axis=0)
            ok = ok & able[r]
        if self.bounded:
            back = np.where(nxt != self.nw, ret[r], self.home_s[last, r])
            ok = ok & (T[r] + delta + back <= self.endur[r] + _EPS)
        if not self.kappa:
            return np.where(ok, delta, np.inf), 0.0
        urg = self.prio[first] * (dprev + delta + old - self.dm[last, nxt] * inv) + delta * psuf
        return np.where(ok, delta, np.inf), np.where(ok, urg, 0.0)

    def _added(self, first, last, metres, dur, prev, nxt, old, inv):
        """Seconds a run (first and last task, metres flown and seconds of
        work inside it) adds at places (node before, task after, their
        leg's seconds, aircraft's seconds per metre); broadcasts. Rows of
        dmT / dm are contiguous: one cache-friendly gather each."""
        return self.dmT[first, prev] * inv + (self.dm[last, nxt] + metres) * inv + (dur - old)

    # -- costs --------------------------------------------------------------
    def cost(self) -> float:
        """Internal objective (the priority bonus, constant for a given set
        of served tasks, left out)."""
        if self.minimax:
            return float(self.T.max(initial=0.0) + MINIMAX_TIE * self.T.sum()
                         + self.kappa * self.U.sum())
        return float(self.T.sum() + self.kappa * self.U.sum())

    def _insert_scores(self, delta: np.ndarray, urg: np.ndarray, T_r) -> np.ndarray:
        """Fleet cost increase of each insertion (T_r: time of each place's
        aircraft, broadcasting with delta)."""
        if self.minimax:
            m = self.T.max(initial=0.0)
            return (np.maximum(m, T_r + delta) - m + MINIMAX_TIE * delta + self.kappa * urg)
        return delta + self.kappa * urg

    # -- stage 1: regret-2 insertion ----------------------------------------
    def _best_in_route(self, J: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CostInsertTaskToPlan for tasks J (ascending) into plan r: best
        (time added, urgency added, place). Tables are read place by place
        along aircraft-major rows, so each gather walks memory forwards."""
        o, n = self.off_l[r], len(self.routes[r]) + 1
        prev, nxt, old, dprev, psuf = (x[o:o + n][:, None] for x in self._flat())
        s = self.speed[r]
        d_in = self.dm[prev, J] / s
        wt = self.wtimeT[r][J]
        delta = d_in + wt + (self.dmT[nxt, J] / s - old)
        ok = self.ableT[r][J]
        if np.isfinite(self.endur[r]):
            back = np.where(nxt != self.nw, self.ret[r], self.homeT[r][J])
            ok = ok & (self.T[r] + delta + back <= self.endur[r] + _EPS)
        idx = np.arange(len(J))
        if not self.kappa:
            delta = np.where(ok, delta, np.inf)
            pos = np.argmin(delta, axis=0)
            return delta[pos, idx], np.zeros(len(J)), pos
        urg = np.where(ok, self.prio[J] * (dprev + d_in + wt) + delta * psuf, 0.0)
        delta = np.where(ok, delta, np.inf)
        pos = np.argmin(delta + self.kappa * urg, axis=0)
        return delta[pos, idx], urg[pos, idx], pos

    def _update_best(self, J: np.ndarray, r: int, p: int, D: np.ndarray,
                     G: np.ndarray, P: np.ndarray) -> None:
        """Plan r just got a task at place p: refresh row r of the best
        insertions (aircraft x task) of tasks J. With no urgency and no
        endurance limit only the two new places (either side of the new
        task) can be better than a task's old best, unless that old best
        was the place just split."""
        if self.kappa or self.bounded:
            D[r, J], G[r, J], P[r, J] = self._best_in_route(J, r)
            return
        o = self.off_l[r]
        prev, nxt, old = (x[o + p:o + p + 2][:, None] for x in self._flat()[:3])
        s = self.speed[r]
        d2 = (self.dm[prev, J] + self.dmT[nxt, J]) / s + self.wtimeT[r][J] - old
        d2 = np.where(self.ableT[r][J], d2, np.inf)
        Drow, Prow = D[r], P[r]               # row views: plain gathers are faster
        Dr, old_p = Drow[J], Prow[J]
        keep = old_p != p
        moved = old_p + (old_p > p)           # old places after p shift by one
        pick = (d2[1] < d2[0]).astype(int)    # the first of the two on a tie
        dn = np.where(pick == 1, d2[1], d2[0])
        better = dn < Dr
        tie = (dn == Dr) & (p + pick < moved)
        take = better | tie | ~keep
        Drow[J] = np.where(take, dn, Dr)
        Prow[J] = np.where(take, p + pick, moved)
        # a split best that a new place matches is still the best: every
        # other place cost at least as much, and those before p more
        split = J[~keep & (dn > Dr)]
        if len(split):
            Drow[split], G[r][split], Prow[split] = self._best_in_route(split, r)

    def insert_all(self) -> None:
        """Regret-2 insertion: the task whose best plan beats its second best
        by most goes in first (a task only one aircraft can take: infinite
        regret); ties to the cheaper insertion, then input order. The best
        two scores of each task are kept and only recomputed for tasks the
        last insertion may have changed. Score tables are aircraft x task."""
        nw, nv = self.nw, self.nv
        D = np.full((nv, nw), np.inf)
        G = np.zeros((nv, nw))
        P = np.zeros((nv, nw), int)
        every = np.arange(nw)
        for r in range(nv):
            D[r], G[r], P[r] = self._best_in_route(every, r)
        alive = np.ones(nw, bool)
        m = self.T.max(initial=0.0)
        sc = self._insert_scores(D, G, self.T[:, None])
        b1, b2 = _two_smallest(sc)
        while alive.any():
            # b1 <= b2, and a placed task has b1 = inf: inf regret where
            # only one plan fits, -inf where none does or it is placed
            with np.errstate(invalid="ignore"):
                regret = np.where(np.isfinite(b1), b2 - b1, -np.inf)
            best = regret.max()
            if best == -np.inf:
                return          # what is left fits nowhere: unassigned
            top = np.flatnonzero(regret == best)
            if len(top) > 1:
                top = top[b1[top] == b1[top].min()]
            j = int(top[0])
            r = int(np.argmin(sc[:, j]))
            self.routes[r].insert(int(P[r, j]), j)
            self._refresh(r)
            alive[j] = False
            b1[j] = b2[j] = np.inf
            left = np.flatnonzero(alive & self.ableT[r])
            if len(left):
                self._update_best(left, r, int(P[r, j]), D, G, P)
            m_new = self.T.max(initial=0.0)
            if self.minimax and m_new != m:     # makespan moved: every score changes
                m = m_new
                rows = np.flatnonzero(alive)
                sc[:, rows] = self._insert_scores(D[:, rows], G[:, rows], self.T[:, None])
                b1[rows], b2[rows] = _two_smallest(sc[:, rows])
                continue
            if not len(left):
                continue
            old = sc[r][left]
            new = self._insert_scores(D[r][left], G[r][left], self.T[r])
            sc[r][left] = new
            hit = left[(old <= b2[left]) | (new <= b2[left])]
            if len(hit):
                b1[hit], b2[hit] = _two_smallest(sc[:, hit])

    # -- stage 2: local search -------------------------------------------------
    def local_search(self, max_moves: int, max_sweeps: int, plans: set[int] | None = None) -> None:
        """Relocate / or-opt, then tail exchanges (small fleets and instances
        only, as every pair of plans is tried at every cut), again while
        they help."""
        self.relocate(max_moves, max_sweeps, plans=plans)
        if self.nw > TAILS_UP_TO or self.nv > TAILS_FLEET_UP_TO:
            return
        for _ in range(max_sweeps):
            changed = self.exchange_tails(2)
            if not changed or not self.relocate(max_moves, max_sweeps, plans=changed):
                break


    def relocate(self, max_moves: int, max_sweeps: int, seg_lengths: Sequence[int] = (1, 2, 3),
                 plans: set[int] | None = None) -> int:
        """Move a task, or a run of 2-3 consecutive tasks (or-opt), to the
        place (any plan, its own included) where the fleet cost drops most;
        sweep until a sweep changes nothing or the budget is spent. After
        the first sweep only runs starting at a task next to a change of the
        last sweep are tried again ("don't look" marks). ``plans``: the
        plans whose tasks start marked (None: all). Returns the number of
        moves made."""
        moves = 0
        if self.kappa:
            seg_lengths = (1,)
        screen = not self.kappa     # urgency moves every done time: no cheap bound
        look = {j for r in (range(self.nv) if plans is None else plans) for j in self.routes[r]}
        sweeps = 0
        while look and moves < max_moves and sweeps < max_sweeps:
            sweeps += 1
            again: set[int] = set()
            for k in seg_lengths:
                for a in range(self.nv):
                    route = self.routes[a]
                    i = 0
                    maybe: dict[int, bool] = {}     # screened runs, valid until a move
                    while i + k <= len(route) and moves < max_moves:
                        if route[i] not in look:
                            i += 1
                            continue
                        if screen:
                            if i not in maybe:
                                starts = [x for x in range(i, len(route) - k + 1)
                                          if route[x] in look][:SCREEN_RUNS]
                                maybe = dict(zip(starts, self._screen(a, np.array(starts), k).tolist()))
                            if not maybe[i]:
                                i += 1
                                continue
                        seg = route[i:i + k]
                        moved = self._try_move(a, i, k)
                        if moved is None:
                            i += 1
                            continue
                        moves += 1
                        maybe = {}
                        b, p = moved
                        route = self.routes[a]
                        again.update(seg)
                        again.update(route[max(0, i - 1):i + 1])
                        again.update(self.routes[b][max(0, p - 1):p + k + 1])
                        look.update(again)
            look = again
        return moves

    def _screen(self, a: int, starts: np.ndarray, k: int) -> np.ndarray:
        """For the runs of ``k`` tasks at indices ``starts`` of plan ``a``,
        all at once: could _try_move find an improving move? False only
        where it surely cannot (so skipping the call changes nothing): no
        place at least SCREEN_SLACK better than the run's current one,
        endurance left out (it only forbids). MINISUM: a move helps iff it
        adds less time than it saves. MINIMAX: unless the run leaves the
        plan that sets the makespan (then always "maybe"), the makespan
        rises by at least what the receiving plan grows past it (by
        ``added`` when that plan is the makespan's own), and the tie-break
        term changes by MINIMAX_TIE x (added - saved)."""
        top = int(np.argmax(self.T))
        if self.minimax and a == top:
            return np.ones(len(starts), bool)
        sq = np.asarray(self.routes[a], int)
        o, s = self.off_l[a], self.speed_l[a]
        runs = [sq[starts + t] for t in range(k)]
        first, last = runs[0], runs[-1]
        inner = np.zeros(len(starts))
        for x, y in zip(runs, runs[1:]):
            inner += self.dm[x, y]
        body = inner / s + sum(self.wtime[x, a] for x in runs)
        metres = inner + sum(self.length[x] for x in runs)
        dur = sum(self.dur[x] for x in runs)
        before = np.where(starts > 0, sq[np.maximum(starts - 1, 0)], self.nw + a)
        after = np.where(starts + k < len(sq), sq[np.minimum(starts + k, len(sq) - 1)], self.nw)
        gain = self.Ff[0, o + starts] + body + self.Ff[0, o + starts + k] - self.dm[before, after] / s
        at = (o + starts)[:, None]
        if self.near_in is None:
            groups = [np.arange(len(self.Frid))[None, :]]
        else:    # the near places of each run, then the ends every run shares
            groups = [np.concatenate([self.slot_of[self.near_in[first]] + 1,
                                      self.slot_of[self.near_out[last]]], axis=1),
                      self._ends()[None, :]]
        least = np.full(len(starts), np.inf)
        for idx in groups:
            rid = self.Frid[idx]
            delta = self._added(first[:, None], last[:, None], metres[:, None], dur[:, None],
                                self.Fi[0, idx], self.Fi[1, idx], self.Ff[0, idx], self.Finv[idx])
            ok = self.Fvalid[idx] & ((idx < at) | (idx > at + k))
            for x in runs:
                ok = ok & self.ableT[rid, x[:, None]]
            if self.minimax:
                grown = self.T[rid] + delta - np.where(rid == a, gain[:, None], 0.0)
                rise = np.where(rid == top, delta, np.maximum(grown - self.T[top], 0.0))
                delta = MINIMAX_TIE * (delta - gain[:, None]) + rise
            else:
                delta = delta - gain[:, None]
            least = np.minimum(least, np.where(ok, delta, np.inf).min(axis=1))
        return least < -SCREEN_SLACK

    def _try_move(self, a: int, i: int, k: int) -> tuple[int, int] | None:
        """Best place in the fleet for the run of ``k`` tasks at index ``i``
        of plan ``a``; make the move if it lowers the cost and return the
        plan and index it went to (None: no move)."""
        route = self.routes[a]
        seg = route[i:i + k]
        o = self.off_l[a]
        s = self.speed_l[a]
        before = self.nw + a if i == 0 else route[i - 1]
        after = route[i + k] if i + k < len(route) else self.nw
        dm, wt = self.dm.item, self.wtime_l
        body = sum(dm(x, y) for x, y in zip(seg, seg[1:])) / s + sum(wt[j][a] for j in seg)
        old = self.Ff[0]
        gain = (float(old[o + i]) + body + float(old[o + i + k])
                - dm(before, after) / s)
        plain = not (self.minimax or self.kappa or self.bounded)
        T, ret = self.T, self.ret
        if not plain:              # the fleet's times with the run taken out
            T = T.copy()
            T[a] -= gain
            ret = ret.copy()
            if after == self.nw:
                ret[a] = self.home_l[before][a] if i else 0.0
            if (i + k < len(route) or i > 0) and T[a] + ret[a] > self.endur[a] + _EPS:
                return None        # taking the run out would strand the aircraft
        idx, places, rid, inv, valid = self._candidates(seg[0], seg[-1])
        if self.kappa:
            # the urgency of the plan left behind needs its real done times
            Ta, Ua, reta, own = self._stats(a, route[:i] + route[i + k:])
            T[a], ret[a] = Ta, reta
            Usum = self.U.sum() - self.U[a] + Ua
            d1, u1 = self._place_eval(seg, rid, inv, places, valid & (rid != a), T, ret)
            own_a = tuple(np.array(x) for x in own)
            d2, u2 = self._place_eval(seg, a, 1.0 / s, own_a, np.ones(len(own[0]), bool), T, ret)
            n1 = len(d1)
            delta = np.concatenate([d1, d2])
            urg = np.concatenate([u1, u2])
            rid = np.concatenate([rid, np.full(len(d2), a)])
        else:
            # same-plan places away from the run are unchanged by taking it
            # out; the k + 1 places touching it all mean "put it back"
            Usum = 0.0
            delta, urg = self._place_eval(seg, rid, inv, places,
                                          valid & ((idx < o + i) | (idx > o + i + k)), T, ret)
            n1 = len(delta)
        if plain:                  # MINISUM: better iff it adds less than it saved
            f = int(np.argmin(delta))
            if not delta[f] < gain - 1e-7:
                return None
        else:
            if self.minimax:
                top = int(np.argmax(T))
                first = T[top]
                second = np.partition(T, -2)[-2] if self.nv > 1 else 0.0
                rest = np.where(rid == top, second, first)
                cost = (np.maximum(rest, T[rid] + delta) + MINIMAX_TIE * (T.sum() + delta)
                        + self.kappa * (Usum + urg))
            else:
                cost = T.sum() + delta + self.kappa * (Usum + urg)
            f = int(np.argmin(cost))
            if not cost[f] < self.cost() - 1e-7:
                return None
        rest_a = route[:i] + route[i + k:]
        if f >= n1:                       # own plan, exact (urgency) branch
            p = f - n1
            rest_a[p:p] = seg
            if rest_a == route:
                return None
            self.routes[a] = rest_a
            self._refresh(a)
            return a, p
        slot = int(idx[f])
        b = int(self.Frid[slot])
        p = slot - self.off_l[b]
        if b == a:
            p = p if p < i else p - k      # index in the plan without the run
            rest_a[p:p] = seg
            self.routes[a] = rest_a
            self._refresh(a)
            return a, p
        else:
            self.routes[a] = rest_a
            self.routes[b][p:p] = seg
            self._refresh(a)
            self._refresh(b)
        return b, p

    # -- stage 2b: exchange tails (2-opt*) --------------------------------
    def _tails(self, r: int) -> tuple[np.ndarray, ...]:
        """Plan r cut before each of its places k: (node flown from, first
        task of the tail (W if none), time of the head, metres and seconds
        of work of the tail from its first entry on, tail doable by each
        aircraft (bool, places x aircraft), tail's last node)."""
        seq = self.routes[r]
        o, n = self.off_l[r], len(seq) + 1
        prev, nxt = self.Fi[0, o:o + n], self.Fi[1, o:o + n]
        head = self.Ff[1, o:o + n]
        metres = np.zeros(n)
        work = np.zeros(n)
        able = np.ones((n, self.nv), bool)
        for k in range(n - 2, -1, -1):
            j = seq[k]
            inner = self.dm.item(j, seq[k + 1]) if k + 1 < len(seq) else 0.0
            metres[k] = metres[k + 1] + self.length_l[j] + inner
            work[k] = work[k + 1] + self.dur_l[j]
            able[k] = able[k + 1] & self.able[j]
        last = seq[-1] if seq else self.nw + r
        return prev, nxt, head, metres, work, able, last

    def exchange_tails(self, max_passes: int) -> set[int]:
        """2-opt* between every two plans: plan a keeps its head and flies
        b's tail, b keeps its head and flies a's (a whole plan may change
        hands). The best improving exchange of each pair is made; passes
        repeat while one helps. Not with urgency (done times of whole
        tails move). Returns the plans changed."""
        changed: set[int] = set()
        if self.kappa or self.nv < 2:
            return changed
        for _ in range(max_passes):
            improved = False
            tails = {r: self._tails(r) for r in range(self.nv)}
            for a in range(self.nv):
                for b in range(a + 1, self.nv):
                    if not (self.routes[a] or self.routes[b]):
                        continue
                    if self._exchange(a, b, tails[a], tails[b]):
                        improved = True
                        changed.update((a, b))
                        tails[a], tails[b] = self._tails(a), self._tails(b)
            if not improved:
                break
        return changed

    def _exchange(self, a: int, b: int, ta: tuple, tb: tuple) -> bool:
        pa, na, ha, ma, wa, able_a, last_a = ta
        pb, nb, hb, mb, wb, able_b, last_b = tb
        ia, ib = 1.0 / self.speed_l[a], 1.0 / self.speed_l[b]
        # new a = head_a(i) + tail_b(j); new b = head_b(j) + tail_a(i)
        Ta = ha[:, None] + (self.dm[pa[:, None], nb[None, :]] + mb[None, :]) * ia + wb[None, :]
        Tb = hb[None, :] + (self.dm[pb[None, :], na[:, None]] + ma[:, None]) * ib + wa[:, None]
        ok = able_b[None, :, a] & able_a[:, None, b]
        if self.bounded:
            end_a = np.where(nb[None, :] != self.nw, last_b, pa[:, None])
            end_b = np.where(na[:, None] != self.nw, last_a, pb[None, :])
            ok &= Ta + self.home_s[end_a, a] <= self.endur[a] + _EPS
            ok &= Tb + self.home_s[end_b, b] <= self.endur[b] + _EPS
        ok[-1, -1] = False                     # nothing exchanged
        if self.minimax:
            others = np.delete(self.T, [a, b])
            rest = others.max(initial=0.0)
            total = self.T.sum() - self.T[a] - self.T[b]
            cost = np.maximum(rest, np.maximum(Ta, Tb)) + MINIMAX_TIE * (total + Ta + Tb)
        else:
            cost = Ta + Tb + (self.T.sum() - self.T[a] - self.T[b])
        cost = np.where(ok, cost, np.inf)
        f = int(np.argmin(cost))
        i, j = divmod(f, cost.shape[1])
        if not cost[i, j] < self.cost() - 1e-7:
            return False
        ra, rb = self.routes[a], self.routes[b]
        self.routes[a], self.routes[b] = ra[:i] + rb[j:], rb[:j] + ra[i:]
        self._refresh(a)
        self._refresh(b)
        return True

    # -- stage 3: ruin and recreate -------------------------------------------
    def _insert_one(self, j: int, blink: float = 0.0) -> bool:
        """Put task j at its cheapest place in the fleet (False: none fits);
        each place is skipped with probability ``blink`` (diversity)."""
        idx, places, rid, inv, valid = self._candidates(j, j)
        if blink:
            valid = valid & (self.nprng.random(len(valid)) >= blink)
        d, u = self._place_eval([j], rid, inv, places, valid, self.T, self.ret)
        sc = self._insert_scores(d, u, self.T[rid])
        f = int(np.argmin(sc))
        if not np.isfinite(sc[f]):
            return False
        slot = int(idx[f])
        r = int(self.Frid[slot])
        p = slot - self.off_l[r]
        self.routes[r].insert(p, j)
        self._refresh(r)
        return True

    def ruin_recreate(self, iterations: int, max_remove: int | None = None) -> set[int]:
        """Large neighbourhood search: ``iterations`` rounds of take out
        1..max_remove related tasks and reinsert them cheapest first place;
        simulated annealing accepts a worse plan now and then so the search
        leaves local optima; the best plan seen is kept. Returns the plans
        it changed."""
        if iterations <= 0 or self.nw < 2:
            return set()
        if max_remove is None:
            max_remove = max(3, min(12, self.nw // 3))
        rng = self.rng
        served = [j for r in self.routes for j in r]
        if not served:
            return set()
        where = self._where()
        unplaced = sorted(set(range(self.nw)) - set(where))
        cur_key = (len(unplaced), self.cost())
        best_key, best_routes = cur_key, [list(r) for r in self.routes]
        start = [list(r) for r in self.routes]
        near = self._neighbours(max_remove)
        t0 = (TEMPERATURE_MINIMAX if self.minimax else TEMPERATURE) * cur_key[1] / max(1, self.nw) ** 0.5
        t1 = t0 / 100.0
        for it in range(iterations):
            temp = t0 * (t1 / t0) ** (it / max(1, iterations - 1))
            saved = [list(r) for r in self.routes]
            q = rng.randint(1, max_remove)
            take = self._ruin_pick(q, near, where)
            touched = {where[j] for j in take}
            for r in touched:
                self.routes[r] = [x for x in self.routes[r] if x not in take]
                self._refresh(r)
            order = take + unplaced
            mode = rng.random()
            if mode < 0.5:
                rng.shuffle(order)
            elif mode < 0.75:
                order.sort(key=lambda j: -float(self.dm[self.nw:, j].min()))
            left = []
            for j in order:
                if not self._insert_one(j, BLINK):
                    left.append(j)
            feasible = all(not self.routes[r] or self.T[r] + self.ret[r] <= self.endur[r] + _EPS
                           for r in touched)
            key = (len(left), self.cost()) if feasible else (math.inf, math.inf)
            if key[0] < cur_key[0] or (key[0] == cur_key[0]
                                       and key[1] < cur_key[1] - temp * math.log(rng.random() + 1e-300)):
                cur_key, unplaced = key, left
                where = self._where()
                if key < best_key:
                    best_key, best_routes = key, [list(r) for r in self.routes]
            else:
                for r in range(self.nv):
                    if self.routes[r] != saved[r]:
                        self.routes[r] = saved[r]
                        self._refresh(r)
        changed = {r for r in range(self.nv) if start[r] != best_routes[r]}
        for r in range(self.nv):
            if self.routes[r] != best_routes[r]:
                self.routes[r] = best_routes[r]
                self._refresh(r)
        return changed

    def _ruin_pick(self, q: int, near: np.ndarray, where: dict[int, int]) -> list[int]:
        """Up to ``q`` planned tasks to take out, one of three ways: a task
        and its nearest tasks; strings of consecutive tasks around a task
        and around its nearest neighbour in another plan (so an order can
        be rebuilt, reversed or split); for MINIMAX, tasks of the plan that
        sets the makespan."""
        rng = self.rng
        mode = rng.random()
        if self.minimax and self.nv > 1 and mode < 0.3:
            pool = list(self.routes[int(np.argmax(self.T))])
            rng.shuffle(pool)
            if pool:
                centre = pool[0]
                take = pool[: (q + 1) // 2] + [x for x in near[centre] if x in where]
                return list(dict.fromkeys(take))[:q]
        centre = rng.randrange(self.nw)
        if mode < 0.65 or centre not in where:
            return [j for j in [centre, *near[centre][: q - 1]] if j in where]
        take: list[int] = []
        other = next((int(x) for x in near[centre] if x in where and where[x] != where[centre]), None)
        for c in (centre, other):
            if c is None or len(take) >= q:
                continue
            route = self.routes[where[c]]
            n = rng.randint(1, min(len(route), q - len(take)))
            pos = route.index(c)
            start = rng.randint(max(0, pos - n + 1), min(pos, len(route) - n))
            take += route[start:start + n]
        return take

    def _where(self) -> dict[int, int]:
        return {j: r for r, seq in enumerate(self.routes) for j in seq}

    def _neighbours(self, k: int) -> np.ndarray:
        """For each task, its ``k`` nearest other tasks (entry to entry)."""
        k = min(k, self.nw - 1)
        e = self.entry
        d = _distances(e, e)
        np.fill_diagonal(d, np.inf)
        idx = np.argpartition(d, k - 1, axis=1)[:, :k] if k < self.nw - 1 else np.argsort(d, axis=1)[:, :k]
        rows = np.arange(self.nw)[:, None]
        return idx[rows, np.argsort(d[rows, idx], axis=1, kind="stable")]


def default_search_rounds(n_vehicles: int, n_works: int) -> int:
    """Ruin-and-recreate rounds when the caller does not say: about 25 per
    task for small instances (each round is cheap there and a few percent
    matter), falling as n^-1.5 for large ones (a round costs more, the
    construction and local search are already close, and 100 aircraft x
    1000 tasks must stay under a second)."""
    n = max(1, n_works)
    return int(min(25 * n, 1000, 300_000 / n ** 1.5))


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Metres from each point of ``a`` to each of ``b`` (rows of x, y), in
    place on one buffer: np.hypot's overflow-safe scaling costs three times
    as much and local metres never come near overflow."""
    d = np.subtract.outer(a[:, 0], b[:, 0])
    dy = np.subtract.outer(a[:, 1], b[:, 1])
    d *= d
    dy *= dy
    d += dy
    return np.sqrt(d, out=d)


def _two_smallest(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column-wise smallest and second smallest (inf when a column has one)."""
    if a.shape[0] >= 2:
        two = np.partition(a, 1, axis=0)
        return two[0].copy(), two[1].copy()
    return a[0].copy(), np.full(a.shape[1], np.inf)
