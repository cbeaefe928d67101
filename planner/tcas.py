"""Vertical TCAS for the fleet, as the paper's low level: every cycle, pairs in
conflict get complementary resolution advisories, one climbs and one
descends, and each returns to its planned altitude when the pair diverges.

Pure: `Tcas.step(now, traffic)` takes the reported tracks and time and returns
the advisories; the runtime turns them into altitude commands. All pairs are
screened at once with numpy (a k-d tree first for large fleets). Thresholds
follow Paparazzi's module (TAU_TA 10 s, TAU_RA 5 s, DMOD 10 m, ALIM 15 m),
the range test uses TCAS II's modified tau: see ../shared/reference/tcas.md.

Senses. Every pair in resolution is oriented: one member is the *upper*.
As TCAS II chooses a sense, each orientation is flown forward to the
closest approach with both answering (a delay, then acceleration to their
climb or sink rate, from the vertical speeds they report); the one already
higher goes up (non-crossing) when that gives ALIM or more than crossing,
otherwise they cross (a climber too close below to level off keeps its
climb); a late pair whose members already fly opposite senses for others
keeps those when that gives ALIM or no less (neither may reverse); at
equal altitude the orientation that gives more, then the higher sysid
goes up (the lower descends, as in Paparazzi). One in its takeoff
climb (MAV_LANDED_STATE_TAKEOFF) cannot follow an advisory (ArduPlane's
NAV_TAKEOFF climbs to its altitude): it is not called non-compliant, the
worse end of its path (staying, or keeping its climb) is assumed, and a pair
with one such member is resolved at 2 x tau_ra; its sense is its own climb,
and one that its climb comes up into, in a stack too, climbs ahead of it
(`_fixed_senses`); those that climb ahead of it and of each other are kept
ALIM and a third apart at their closest approaches, flown with that same
response model, or share the shortfall where the stack cannot fit, which is
said in `no_room` (`_spread_climbs`). An aircraft with nobody in
conflict above it climbs, one with nobody below it descends, one with conflicts on both
sides holds its altitude. So within one cycle each aircraft has one sense
for all its conflicts, the upper of every pair moves up relative to the
lower (never both climbing, never both descending), and an orientation,
once set, stays until the pair clears, except for one reversal when an
aircraft keeps moving against its advisory.

Stacks (multi-threat). tau_ra gives a pair time for each member to move
half the ALIM they need; in a stack the outer aircraft move a whole ALIM or
more alone (the middle of three holds), so the pairs of a stack (three
that meet at once: the pair has a common partner) whose chain of conflicts
is L >= 3 long are resolved earlier, at (L - 1) x tau_ra capped by tau_ta.
Targets aim a third of ALIM past a partner that holds or goes the same way
(an altitude loop closes the last metres of a step slowly), are
worked out again when the stack around an aircraft changes (and may then
weaken, never turning back past where it is), and the orientation of a new
pair follows the chains already there, so a stack has no cycle. Three that
come into resolution together are ordered so that the one they meet last
holds in the middle when the order by altitude would leave a pair that
meets sooner short of ALIM and a third; the middle of a stack that a fourth
joins keeps holding (the newcomer takes the free side).

End. A pair clears after `clear_cycles` checks of it opening while not
inside (within DMOD and 2 x ALIM vertically, Paparazzi's test), or of ALIM
vertical separation, not closing vertically, outside DMOD with tau beyond
tau_ta (TCAS II's "clear of conflict"; two hovering multirotors): a new RA
needs tau_ra, so the way back to the planned altitudes does not start one.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace

import numpy as np

from .mission.model import TcasSettings

HUGE = 1e9
CO_ALTITUDE = 0.5      # m: closer than this, two aircraft are "at equal altitude"
WRONG_WAY = 0.5        # m/s against the advised sense counts as not complying
PROGRESS = 0.5         # m an aircraft must have moved its way after reversal_cycles
BEYOND = 1 / 3         # of ALIM: how far past a partner's level a stacked target aims
DENSE_MAX = 200        # up to this many aircraft every pair is screened directly
# How an aircraft is assumed to answer an advisory when a sense is chosen (TCAS II
# models its own response the same way, 5 s and 0.25 g for a pilot): the command
# reaches it within a cycle and its link, then its vertical speed changes at
# RESPONSE_ACCEL (the built-in fixed wing 3 m/s^2, multirotor 2.5) up to its rate.
RESPONSE_DELAY = 0.3   # s
RESPONSE_ACCEL = 2.5   # m/s^2


class Threat(enum.IntEnum):
    NONE = 0
    TA = 1   # traffic advisory: watch
    RA = 2   # resolution advisory: manoeuvre


@dataclass(frozen=True)
class Track:
    """One aircraft as reported: local metres (x east, y north, z up)."""

    sysid: int
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    age: float             # seconds since the report
    planned_altitude: float
    climb_rate: float = 5.0    # m/s it can climb and sink when advised (ArduPlane TECS_CLMB_MAX,
    sink_rate: float = 5.0     # TECS_SINK_MAX; a multirotor WPNAV_SPEED_UP/DN 2.5 and 1.5)
    follows: bool = True       # False during its takeoff climb (MAV_LANDED_STATE_TAKEOFF): ArduPlane's
                               # NAV_TAKEOFF climbs to its altitude whatever DO_CHANGE_ALTITUDE says
    takeoff_altitude: float | None = None   # where that climb ends, when known (the planner's NAV_TAKEOFF)


@dataclass(frozen=True)
class ResolutionAdvisory:
    sysid: int
    sense: int             # +1 climb, -1 descend, 0 hold altitude
    target_altitude: float
    intruder: int          # the most urgent of its intruders
    tau: float


@dataclass
class TcasDecision:
    advisories: dict[int, ResolutionAdvisory] = field(default_factory=dict)
    new_ra: list[tuple[int, int, float]] = field(default_factory=list)     # (a, b, tau)
    cleared: list[tuple[int, int]] = field(default_factory=list)
    new_ta: list[tuple[int, int, float]] = field(default_factory=list)
    returning: list[int] = field(default_factory=list)   # RA over: back to planned altitude
    stale: list[int] = field(default_factory=list)       # tracks too old to trust
    reversals: list[tuple[int, int]] = field(default_factory=list)   # pairs whose senses swapped
    noncompliant: list[tuple[int, str]] = field(default_factory=list)   # (sysid, what it did)
    no_room: list[tuple[int, int]] = field(default_factory=list)     # pairs the band cannot part
    climbing_out: list[int] = field(default_factory=list)   # in their takeoff climbs: the sense is their own


@dataclass
class _Pair:
    threat: Threat
    upper: int = 0             # RA: the member that goes up relative to the other
    tau: float = HUGE
    diverging: int = 0         # consecutive cycles diverging (hysteresis of the end)
    wrong: dict[int, int] = field(default_factory=dict)   # consecutive wrong-way cycles
    reversed: bool = False


@dataclass
class _Manoeuvre:
    """What one aircraft in resolution was told, to keep it steady."""

    sense: int
    target: float
    intruders: frozenset[int]
    start_alt: float
    cycles: int = 0
    reported: bool = False
    stack: frozenset[tuple] = frozenset()   # (partner, its sense, a climber's target) the target was set for
    committed: int = 0     # the last sense it moved with: a hold between keeps it (-1, 0, +1 is a reversal)
    settle: int = 0        # checks it needs to turn its vertical speed round to the sense (not counted against it)


@dataclass
class _PairMetrics:
    """Per screened pair (i < j by sysid), as numpy arrays."""

    i: np.ndarray
    j: np.ndarray
    tau: np.ndarray
    ra: np.ndarray
    ta: np.ndarray
    clear: np.ndarray          # diverging and not inside


class Tcas:
    def __init__(self, settings: TcasSettings) -> None:
        self.s = settings
        self.pairs: dict[tuple[int, int], _Pair] = {}
        self.manoeuvres: dict[int, _Manoeuvre] = {}
        self._reversing: set[int] = set()   # members of pairs reversed this cycle
        self._rates: dict[int, tuple[float, float]] = {}   # sysid -> (climb, sink) m/s this cycle
        self._bound: set[int] = set()       # sysids that cannot follow an advisory this cycle (takeoff)
        self._takeoff: dict[int, float] = {}  # where those climbs end, when known
        self._anchored: set[int] = set()    # holders kept holding when a stack grew late (_holds_for_sooner)
        self._ahead: set[int] = set()       # made to climb ahead of a climb out in this resolution (_fixed_senses)
        self._alt: dict[int, float] = {}
        self._vz: dict[int, float] = {}
        self._planned: dict[int, float] = {}

    def in_resolution(self, sysid: int) -> bool:
        return sysid in self.manoeuvres

    # -- screening: all pairs at once ------------------------------------------------
    def _screen(self, p: np.ndarray, v: np.ndarray, extra: list[tuple[int, int]],
                alone: np.ndarray | None = None) -> _PairMetrics:
        s = self.s
        n = len(p)
        if n <= DENSE_MAX:
            i, j = _all_pairs(n)
        else:
            from scipy.spatial import cKDTree
            # A pair with tau_mod < tau_ta is closer than dmod + tau_ta x its
            # closing speed (r^2 - dmod^2 < tau r |dv|): nothing farther can alert.
            speed = float(np.max(np.hypot(v[:, 0], v[:, 1]))) if n else 0.0
            reach = s.dmod + s.tau_ta * 2.0 * speed + 1.0
            ij = cKDTree(p[:, :2]).query_pairs(reach, output_type="ndarray")
            ij = ij.reshape(-1, 2)
            code = np.minimum(ij[:, 0], ij[:, 1]) * n + np.maximum(ij[:, 0], ij[:, 1])
            if extra:
                code = np.union1d(code, np.array([a * n + b for a, b in extra]))
            i, j = np.divmod(code, n)
        d = p[j] - p[i]
        dv = v[i] - v[j]
        r2 = d[:, 0] ** 2 + d[:, 1] ** 2                     # horizontal range squared
        closing = d[:, 0] * dv[:, 0] + d[:, 1] * dv[:, 1]    # -r * dr/dt: > 0 closing
        with np.errstate(divide="ignore", invalid="ignore"):
            # Modified tau of TCAS II, (r - DMOD^2/r) / (-dr/dt): protective
            # when the closure is slow; 0 once within DMOD.
            tau = np.where(closing > 1e-9, np.maximum(r2 - s.dmod ** 2, 0.0) / closing, HUGE)
            dz = d[:, 2]
            vz = -dv[:, 2]                                    # rate of change of dz
            t_coalt = np.where(dz * vz < 0, -dz / vz, HUGE)
            w2 = dv[:, 0] ** 2 + dv[:, 1] ** 2
            # horizontal miss distance if both keep their velocities (TCAS II's HMD filter)
            miss2 = np.where(closing > 1e-9, r2 - closing ** 2 / w2, r2)
        near_h = r2 < s.dmod ** 2
        level = np.abs(dz) < s.zthr
        hmd_ok = miss2 < s.hmd ** 2 if s.hmd > 0 else True
        # Within DMOD a new RA needs the pair not to be opening (hovering or
        # closing): one cleared as it opens, 2 x ALIM apart, is not called
        # back into resolution by its own way back to its planned altitude.
        held = near_h & (closing > -WRONG_WAY * np.sqrt(r2))
        ra = (((tau < s.tau_ra) & hmd_ok) | held) & (level | (t_coalt < s.tau_ra))
        if alone is not None and alone.any():
            # One that cannot follow an advisory yet (its takeoff climb) leaves
            # the whole ALIM to the other, where tau_ra gives each half of it:
            # resolved at 2 x tau_ra (within tau_ta), as a stack's outer ones
            # (not while both are climbing out: neither could do anything yet).
            early = min(2.0 * s.tau_ra, s.tau_ta)
            lone = alone[i] ^ alone[j]
            ra |= lone & (tau < early) & hmd_ok & (level | (t_coalt < early))
        ta = ((tau < s.tau_ta) | near_h) & (level | (t_coalt < s.tau_ta))
        # Apart and opening: no return into conflict. "Apart" is Paparazzi's
        # not inside (within DMOD and 2 x ALIM vertically): two multirotors
        # holding position one above the other, 2 x ALIM apart after their
        # advisories, would otherwise never end them (the soak saw one hover
        # 800 s over an idle one until its battery ran low).
        inside = near_h & (np.abs(dz) < 2.0 * s.alim)
        clear = (closing <= 0) & ~inside
        # or, TCAS II's "clear of conflict" when tau is large: ALIM apart
        # vertically, not closing vertically, and horizontally out of DMOD
        # with the range closing so slowly (two hovering multirotors, noise)
        # that tau is beyond tau_ta: a new RA needs tau_ra, so their return
        # to the planned altitudes does not start one again.
        apart = (np.abs(dz) >= s.alim) & (np.sign(dz) * vz > -WRONG_WAY)
        clear |= apart & ~near_h & (tau > s.tau_ta)
        return _PairMetrics(i, j, tau, ra, ta, clear)

    # -- one cycle ---------------------------------------------------------------------
    def step(self, now: float, traffic: list[Track]) -> TcasDecision:
        s = self.s
        out = TcasDecision()
        ages = {t.sysid: t.age for t in traffic}
        fresh = sorted((t for t in traffic if t.age <= s.max_age), key=lambda t: t.sysid)
        out.stale = sorted(t.sysid for t in traffic if t.age > s.max_age)
        ids = [t.sysid for t in fresh]
        index = {sid: k for k, sid in enumerate(ids)}
        p = np.array([t.position for t in fresh], dtype=float).reshape(-1, 3)
        v = np.array([t.velocity for t in fresh], dtype=float).reshape(-1, 3)
        before = set(self.manoeuvres)

        keep: dict[tuple[int, int], _Pair] = {}
        # Pairs in resolution with a member not heard recently coast on their
        # advisory (the intruder is still out there), up to 3 x max_age
        # (Paparazzi drops an intruder then).
        tracked = []
        for key, pair in self.pairs.items():
            if key[0] in index and key[1] in index:
                tracked.append((index[key[0]], index[key[1]]))
            elif pair.threat is Threat.RA:
                if max(ages.get(key[0], HUGE), ages.get(key[1], HUGE)) <= 3 * s.max_age:
                    keep[key] = pair
                else:
                    out.cleared.append(key)
        new: list[tuple[float, tuple[int, int]]] = []
        if len(fresh) >= 2:
            m = self._screen(p, v, tracked, np.array([not t.follows for t in fresh], dtype=bool))
            watched = np.zeros(len(m.i), dtype=bool)
            if tracked:
                n = len(fresh)
                watched = np.isin(m.i * n + m.j, np.array([a * n + b for a, b in tracked]))
            for k in np.flatnonzero(m.ra | m.ta | watched).tolist():
                key = (ids[m.i[k]], ids[m.j[k]])
                old = self.pairs.get(key)
                tau = float(m.tau[k])
                if old is not None and old.threat is Threat.RA:
                    old.diverging = old.diverging + 1 if m.clear[k] else 0
                    if old.diverging >= s.clear_cycles:
                        out.cleared.append(key)
                        continue
                    old.tau = tau
                    keep[key] = old
                elif m.ra[k]:
                    new.append((tau, key))
                elif m.ta[k]:
                    if old is None:
                        out.new_ta.append((key[0], key[1], tau))
                    keep[key] = _Pair(Threat.TA, tau=tau)
        alt = {sid: float(p[k, 2]) for sid, k in index.items()}
        vz = {sid: float(v[k, 2]) for sid, k in index.items()}
        planned = {t.sysid: t.planned_altitude for t in fresh}
        self._rates = {t.sysid: (t.climb_rate, t.sink_rate) for t in fresh}
        self._bound = {t.sysid for t in fresh if not t.follows}
        self._takeoff = {t.sysid: t.takeoff_altitude for t in fresh
                         if not t.follows and t.takeoff_altitude is not None}
        self._alt, self._vz, self._planned = alt, vz, planned
        new += self._multi_threat(keep, new, alt, vz, planned)
        self._check_compliance(keep, alt, vz, out)

        # New conflicts, most urgent first, are oriented: the higher goes up.
        # (the clearest altitude differences first, so that near ties fit the stack they make)
        down = _downward(keep)
        stacked = self._order_threes(new, keep)
        for tau, (a, b) in sorted(new, key=lambda n: (-abs(alt[n[1][0]] - alt[n[1][1]]), n)):
            up = stacked[(a, b)] if (a, b) in stacked else self._upper(a, b, alt, vz, tau, keep, planned, down)
            keep[(a, b)] = _Pair(Threat.RA, upper=up, tau=tau)
            down.setdefault(up, []).append(a + b - up)
        out.new_ra += [(a, b, tau) for tau, (a, b) in sorted(new)]
        self.pairs = keep

        senses, graph = self._senses(alt, out)
        self._advise(senses, graph, alt, planned, out)
        out.returning = sorted(before - set(self.manoeuvres))
        out.climbing_out = sorted(self._bound & set(out.advisories))
        return out

    def _multi_threat(self, pairs: dict[tuple[int, int], _Pair], new: list[tuple[float, tuple[int, int]]],
                      alt: dict[int, float], vz: dict[int, float],
                      planned: dict[int, float]) -> list[tuple[float, tuple[int, int]]]:
        """Traffic advisories to resolve now because they belong to a stack.

        tau_ra is enough for a pair, where each member moves half of the
        ALIM they need. In a chain of L aircraft in conflict (oriented by
        altitude, as they would be resolved) the outer ones must move
        (L - 1) / 2 x ALIM, the middle of three holds and its partners make a
        whole ALIM alone: so a traffic advisory of a pair with a common
        partner whose chain through it is L >= 3 long becomes a resolution at
        (L - 1) x tau_ra (at most tau_ta, the traffic advisories are all that
        is known sooner)."""
        s = self.s
        keys = [key for key, pr in pairs.items() if pr.threat is not Threat.NONE] + [key for _, key in new]
        mates: dict[int, set[int]] = {}
        for key in keys:
            mates.setdefault(key[0], set()).add(key[1])
            mates.setdefault(key[1], set()).add(key[0])
        # Only a stack, where the pair has a common partner (three that meet
        # at once): one head-on against two in trail is two conflicts one
        # after the other, each resolved as a pair.
        watch = [(pr.tau, key) for key, pr in pairs.items()
                 if pr.threat is Threat.TA and mates[key[0]] & mates[key[1]]]
        if not watch:
            return []
        oriented = [(key, pr.upper) for key, pr in pairs.items() if pr.threat is Threat.RA]
        down = _downward(pairs)
        oriented += [(key, self._upper(key[0], key[1], alt, vz, tau, pairs, planned, down))
                     for tau, key in new + [(pr.tau, key) for key, pr in pairs.items() if pr.threat is Threat.TA]]
        g = _Graph(oriented)
        promoted = []
        for tau, key in watch:
            chain = max(g.depth(x, g.above) + g.depth(x, g.below) + 1 for x in key)
            if chain >= 3 and tau < min(s.tau_ta, s.tau_ra * (chain - 1)):
                promoted.append((tau, key))
        return promoted

    def _upper(self, a: int, b: int, alt: dict[int, float], vz: dict[int, float], tau: float,
               pairs: dict, planned: dict[int, float], down: dict[int, list[int]]) -> int:
        """Which of a new pair goes up (unless a chain of pairs already puts
        one below the other): TCAS II's choice of sense, from the vertical
        separation each orientation would give at the closest approach with
        both aircraft answering (`_response`). The one higher now goes up
        (the non-crossing sense) when that gives ALIM or at least as much as
        crossing; otherwise they cross (one climbing fast from well below,
        too close to stop, keeps its climb). Two already flying opposite
        senses for other conflicts keep them if that gives ALIM or no less
        (neither may reverse). At equal altitude the sense that
        gives more, then the one already climbing (or the other of one
        already descending) for its other conflicts, else the higher sysid."""
        # One already below the other through a chain of pairs in resolution
        # stays below: a stack stays a stack (no cycle), whatever a metre says.
        if _reaches(down, a, b):
            return a
        if _reaches(down, b, a):
            return b
        # TCAS II's sense selection: model both senses to the closest approach
        # (at most tau_ta, for a stack resolved early), each aircraft answering
        # its advisory (delay, then acceleration to its rate) from the vertical
        # speed it reports; keep the order the pair has now (non-crossing)
        # when that still gives ALIM, else take the sense that gives more.
        ahead = min(max(tau, 0.0), self.s.tau_ta)

        def at(x: int, sense: int) -> float:
            """Where x will be at the closest approach if told `sense`. One in
            its takeoff climb, deaf to it, may keep its climb or level off at
            its takeoff altitude: take the worse end for this sense (so an
            aircraft is not sent under a climber it cannot stop)."""
            if x not in self._bound:
                return _response(alt[x], vz[x], sense, ahead, *self._rates[x])
            ends = (alt[x], self._own_path(x, ahead))
            return min(ends) if sense > 0 else max(ends)

        up_a, up_b = at(a, +1) - at(b, -1), at(b, +1) - at(a, -1)
        # Both already flying complementary senses for other conflicts (a late
        # joiner): keep them, as TCAS II keeps an existing sense rather than
        # reverse it, when that orientation gives ALIM or no less than the
        # other. The other would ask each to reverse, which neither may: both
        # would hold and the pair have no room.
        ca, cb = (self._committed(x) for x in (a, b))
        if ca * cb < 0:
            kept, other = (up_a, up_b) if ca > 0 else (up_b, up_a)
            if kept >= self.s.alim or kept >= other:
                return a if ca > 0 else b
        dz = alt[b] - alt[a]
        if abs(dz) >= CO_ALTITUDE:
            higher, kept, crossing = (b, up_b, up_a) if dz > 0 else (a, up_a, up_b)
            if kept >= self.s.alim or kept >= crossing:
                return higher
            return a + b - higher
        if abs(up_a - up_b) >= CO_ALTITUDE:
            return a if up_a > up_b else b
        sa, sb = (self._sense_now(x, pairs) for x in (a, b))
        if sa > 0 or sb < 0:
            return a
        if sb > 0 or sa < 0:
            return b
        return max(a, b)

    def _order_threes(self, new: list[tuple[float, tuple[int, int]]],
                      pairs: dict[tuple[int, int], _Pair]) -> dict[tuple[int, int], int]:
        """Orientation of three aircraft that come into resolution together
        (all three pairs new, none already resolving anything): the middle
        of the stack holds and its two partners each make ALIM from it
        alone, so the middle should not be one of the pair that meets first
        (a late joiner between two that meet sooner holds, and they part
        around it). Each order of the three is flown forward to each pair's
        closest approach (`_response`; the middle holds); the order by
        altitude (no one crosses another's level) is kept when it gives ALIM
        and a third to every pair, or unless another gives a least separation clearly
        (CO_ALTITUDE) larger, as `_upper` does for a pair."""
        taus = {key: tau for tau, key in new}
        busy = {x for key, pr in pairs.items() if pr.threat is Threat.RA for x in key}
        mates: dict[int, set[int]] = {}
        for key in taus:
            mates.setdefault(key[0], set()).add(key[1])
            mates.setdefault(key[1], set()).add(key[0])
        out: dict[tuple[int, int], int] = {}
        for a in sorted(mates):
            for b in sorted(mates[a]):
                for c in sorted(mates[a] & mates[b]):
                    trio = (a, b, c)
                    if not a < b < c or len(mates[a] | mates[b] | mates[c]) > 3 or busy & set(trio) \
                            or self._bound & set(trio):
                        continue

                    def least(order: tuple[int, int, int]) -> float:
                        top, mid, bot = order
                        worst = HUGE
                        for up, low in ((top, mid), (mid, bot), (top, bot)):
                            t = min(max(taus[(min(up, low), max(up, low))], 0.0), self.s.tau_ta)

                            def at(x: int) -> float:
                                if x == mid:
                                    return self._alt[x]
                                return _response(self._alt[x], self._vz[x], +1 if x == top else -1, t,
                                                 *self._rates[x])
                            worst = min(worst, at(up) - at(low))
                        return worst

                    by_alt = tuple(sorted(trio, key=lambda x: (self._alt[x], x), reverse=True))
                    orders = [(t, m, b_) for t in trio for m in trio for b_ in trio if len({t, m, b_}) == 3]
                    best = max(orders, key=least)
                    keep = least(by_alt)
                    # (ALIM and the third: a partner of the one that holds makes its
                    # separation alone, and its altitude loop slows at the end of the step)
                    enough = self.s.alim * (1 + BEYOND)
                    order = by_alt if keep >= enough or least(best) <= keep + CO_ALTITUDE else best
                    top, mid, bot = order
                    for up, low in ((top, mid), (mid, bot), (top, bot)):
                        out[(min(up, low), max(up, low))] = up
        return out

    def _own_path(self, x: int, ahead: float) -> float:
        """Where x will be `ahead` s from now on its own path: its vertical
        speed, up to its planned level. One in its takeoff climb climbs at
        its type's climb rate (or faster if it reports so; from a standstill
        on its takeoff roll too) to its takeoff altitude, or on to its
        planned level if that is higher (its mission's, until its advisory
        reaches it after the takeoff)."""
        z0, vz, goal = self._alt[x], self._vz[x], self._planned.get(x)
        if x in self._bound and goal is not None:
            goal = max(goal, self._takeoff.get(x, goal))
            if goal > z0:
                return min(z0 + max(vz, self._rates[x][0]) * ahead, goal)
        z = z0 + vz * ahead
        if goal is not None and (goal - z0) * vz > 0:
            z = min(z, goal) if vz > 0 else max(z, goal)
        return z

    def _fixed_senses(self, g: "_Graph", alt: dict[int, float],
                      senses: dict[int, int]) -> tuple[dict[int, int], set[int]]:
        """Senses that are given, not chosen: one in its takeoff climb climbs
        (holds once levelling at its takeoff altitude) whatever it is told,
        and one above it that its climb comes up into (its path at their
        closest approach, as for a pair, within ALIM and the third of where
        that one is, or descends to by then) must climb ahead of it, turning
        round if it was descending: a hold or a descent there meets
        the climb (soak seed 100104). So, up the stack, must one above those,
        within ALIM and the third of where they climb to. Returns (the
        climbers' senses, the ones that must climb)."""
        s = self.s
        gap = s.alim * (1 + BEYOND)
        fixed = {x: (+1 if self._own_path(x, HUGE) > alt[x] + CO_ALTITUDE else 0)
                 for x in g.members if x in self._bound and x in alt}
        for x in [x for x, sense in fixed.items() if sense > 0 and x in self._takeoff]:
            # its takeoff ends ALIM and a third below everyone above it:
            # past it, it follows its advisory (resent when its mission item
            # moves on), so its sense is chosen as any other's (the paper's
            # Figure 5: yellow climbing out under red circling at 80 m
            # levels off and comes down while red climbs)
            # (one with others under it keeps its climb: that is what parts them)
            above = [m for m in g.members if m in alt and x in g.below.get(m, ())]
            top = max(self._takeoff[x], alt[x])
            if above and not g.below.get(x) and all(alt[m] >= top + gap for m in above):
                del fixed[x]
        if not any(fixed.values()):
            return fixed, set()
        reach: dict[int, float] = {}       # how high a climber (its path) or one ahead of it gets
        forced: set[int] = set()
        for x in sorted(g.members, key=lambda m: g.depth(m, g.below)):
            if x in fixed or x not in alt:
                continue
            need, low = -HUGE, alt[x]
            for j in g.below.get(x, ()):
                tau = min(max(self.pairs[(min(x, j), max(x, j))].tau, 0.0), s.tau_ta)
                if fixed.get(j, 0) > 0:
                    need = max(need, self._own_path(j, tau) + gap)
                elif j in reach:
                    need = max(need, reach[j] + gap)
                else:
                    continue
                if senses.get(x, 0) < 0:
                    low = min(low, max(_response(alt[x], self._vz[x], -1, tau, *self._rates[x]),
                                       s.min_altitude))
            if need > low:
                forced.add(x)
                reach[x] = need
        return fixed, forced

    def _settle(self, x: int, sense: int) -> int:
        """Checks an aircraft told `sense` needs before it can be moving its
        way, as the senses are chosen (`_response`): the command's delay,
        then its vertical speed against the sense taken out at
        RESPONSE_ACCEL. A copter climbing at 2.5 m/s toward its standby
        point and told to descend needs 1.3 s, which the compliance checks
        had counted against it (soak seed 100095)."""
        against = max(0.0, -sense * self._vz.get(x, 0.0))
        return int((RESPONSE_DELAY + against / RESPONSE_ACCEL) / self.s.period)

    def _committed(self, x: int) -> int:
        """The sense x moves with in its resolution, kept through a hold
        between (what `may` in _senses will not let it reverse); 0 if none."""
        man = self.manoeuvres.get(x)
        return 0 if man is None else (man.sense or man.committed)

    @staticmethod
    def _sense_now(sysid: int, pairs: dict[tuple[int, int], _Pair]) -> int:
        above = below = False
        for key, pair in pairs.items():
            if pair.threat is Threat.RA and sysid in key:
                if pair.upper == sysid:
                    below = True
                else:
                    above = True
        return 0 if above == below else (+1 if below else -1)

    def _check_compliance(self, pairs: dict[tuple[int, int], _Pair], alt: dict[int, float],
                          vz: dict[int, float], out: TcasDecision) -> None:
        """Count the cycles each member of a resolving pair moves against its
        advisory; after `reversal_cycles` of it, with the pair's vertical gap
        closing, the pair reverses once (the non-complier goes its own way,
        the other the opposite). Also says who, after as many cycles, has
        neither moved its way nor is moving its way now."""
        s = self.s
        self._reversing = set()
        for key, pair in pairs.items():
            if pair.threat is not Threat.RA or key[0] not in alt or key[1] not in alt:
                continue
            upper = pair.upper
            lower = key[0] if upper == key[1] else key[1]
            gap_rate = vz[upper] - vz[lower]      # < 0: the vertical gap is closing
            for me in key:
                man = self.manoeuvres.get(me)
                if man is None or man.sense == 0 or me in self._bound or man.cycles < man.settle:
                    pair.wrong[me] = 0     # (one in its takeoff climb, or still turning round, is not disobeying)
                    continue
                # against its sense, and not merely settling back onto a target
                # it overshot (a weakened advisory, an altitude loop's overshoot)
                if man.sense * vz[me] < -WRONG_WAY and (man.target - alt[me]) * man.sense > -PROGRESS:
                    pair.wrong[me] = pair.wrong.get(me, 0) + 1
                else:
                    pair.wrong[me] = 0
                if (pair.wrong[me] >= s.reversal_cycles and not pair.reversed
                        and gap_rate < -WRONG_WAY):
                    pair.upper = me if man.sense < 0 else (key[0] if me == key[1] else key[1])
                    pair.reversed = True
                    pair.wrong = {}
                    self._reversing |= set(key)
                    out.reversals.append(key)
                    out.noncompliant.append((me, f"{'descending' if man.sense > 0 else 'climbing'} "
                                                 f"at {abs(vz[me]):.1f} m/s against its advisory"))
                    break
        for me, man in self.manoeuvres.items():
            if me not in alt or man.sense == 0 or man.reported or me in self._bound:
                continue
            man.cycles += 1
            moved = (alt[me] - man.start_alt) * man.sense
            if (man.cycles >= s.reversal_cycles + man.settle and moved < PROGRESS
                    and man.sense * vz[me] <= 0 and abs(man.target - alt[me]) > 1.0):
                man.reported = True
                out.noncompliant.append((me, f"has not {'climbed' if man.sense > 0 else 'descended'} "
                                             f"after {man.cycles} checks ({moved:+.1f} m)"))

    def _senses(self, alt: dict[int, float], out: TcasDecision) -> tuple[dict[int, int], _Graph]:
        """One sense per aircraft from the orientation of its pairs, within the
        altitude band: an aircraft that cannot climb (ceiling) or descend
        (floor) holds, and the other of its pair takes the whole manoeuvre.

        An aircraft's place in its stack of conflicts (the longest chain of
        oriented pairs below it and above it) gives the sense: top climbs,
        bottom descends, the middle of three holds. Stacks of four or more
        cannot be complementary with three senses; their upper half climbs
        and lower half descends, to stacked targets (see _advise)."""
        s = self.s
        g = _Graph([(key, pr.upper) for key, pr in self.pairs.items() if pr.threat is Threat.RA])
        senses = {}
        for x in g.members:
            up, down = g.depth(x, g.above), g.depth(x, g.below)
            if up + down <= 2:
                senses[x] = +1 if up == 0 else -1 if down == 0 else 0
            elif up and down and (x in self._anchored or self._holds_for_sooner(x)):
                # the middle of a stack that another joins late keeps holding:
                # its partners are already moving away from it, and setting
                # off now would close on one it meets sooner; the newcomer
                # takes the free side beyond the end it joins
                senses[x] = 0
                self._anchored.add(x)
            else:
                senses[x] = (down > up) - (down < up)
        fixed, forced = self._fixed_senses(g, alt, senses)
        senses.update(fixed)
        senses.update({x: +1 for x in forced})
        self._ahead |= forced
        margin = s.alim / 3

        def room(x: int, sense: int) -> bool:
            if x not in alt:
                return True
            return (s.max_altitude - alt[x] if sense > 0 else alt[x] - s.min_altitude) >= margin

        def may(x: int, sense: int) -> bool:
            """Whether x may go `sense` without reversing the sense it has
            moved with in this resolution (a hold between does not reset it);
            one that a climb it cannot stop comes up into may turn up."""
            return (self._committed(x) * sense >= 0 or x in self._reversing or (sense > 0 and x in forced)
                    or self._only_unsteerable(x, g))

        def goes_with(x: int, sense: int, side: dict[int, set[int]]) -> bool:
            """Whether all of x's partners beyond it on that side go `sense`,
            and so may x."""
            return all(senses[j] == sense for j in side.get(x, ())) and may(x, sense)

        for x in g.members:
            if x in fixed:
                continue           # it flies its takeoff whatever it is told
            man = self.manoeuvres.get(x)
            if not may(x, senses[x]):
                senses[x] = 0      # a new place in a deep stack weakens a sense, never reverses it
            if senses[x] != 0 and (man is None or man.sense != senses[x]) and not room(x, senses[x]):
                senses[x] = 0
        for upper, lower in g.edges:
            if senses[upper] > senses[lower] or (senses[upper] == senses[lower] != 0):
                continue
            if fixed.get(lower, 0) > 0 and upper not in forced:
                continue           # above the climb's reach: it need not climb ahead of it
            free_l, free_u = lower not in fixed, upper not in fixed
            if free_l and not g.below.get(lower) and room(lower, -1) and may(lower, -1):
                senses[lower] = -1
            elif free_u and not g.above.get(upper) and room(upper, +1) and may(upper, +1):
                senses[upper] = +1
            elif free_l and lower not in forced and goes_with(lower, -1, g.below) and room(lower, -1):
                senses[lower] = -1     # a deep stack: it descends above the ones that descend under it
            elif free_u and (goes_with(upper, +1, g.above) or lower in fixed or lower in forced) \
                    and room(upper, +1) and may(upper, +1):
                senses[upper] = +1     # (over a climber: ahead of it)
            else:
                out.no_room.append((min(upper, lower), max(upper, lower)))
        return senses, g

    def _only_unsteerable(self, x: int, g: "_Graph") -> bool:
        """Whether every partner of x is one TCAS cannot steer for good (its
        own failsafe's landing, a pilot's: deaf, and not merely in a takeoff
        climb that ends). Not reversing keeps a pair's senses complementary;
        such a partner has no sense to keep, its path is its own, so x may
        turn to whichever side has room (soak seed 100080: a plane out of
        its takeoff at 40 m, committed to the climb it had flown, was left
        level under one gliding down onto it on its battery failsafe)."""
        mates = g.above.get(x, set()) | g.below.get(x, set())
        return bool(mates) and all(j in self._bound and j not in self._takeoff for j in mates)

    def _holds_for_sooner(self, x: int) -> bool:
        """Whether x holds in the middle of its stack and its new partners
        meet it at least tau_ra / 2 later than the ones it holds for (a late
        joiner, not one more of a stack converging at once)."""
        man = self.manoeuvres.get(x)
        if man is None or man.sense != 0:
            return False
        old, new = HUGE, HUGE
        for key, pr in self.pairs.items():
            if pr.threat is Threat.RA and x in key:
                if key[0] + key[1] - x in man.intruders:
                    old = min(old, pr.tau)
                else:
                    new = min(new, pr.tau)
        return new < HUGE and new - old >= self.s.tau_ra / 2

    def _advise(self, senses: dict[int, int], g: "_Graph", alt: dict[int, float],
                planned: dict[int, float], out: TcasDecision) -> None:
        """Targets: ALIM beyond the intruders (beyond their targets when they
        go the same way), or the planned altitude if that is farther; never
        backing off during the advisory; within the band."""
        s = self.s
        manoeuvres: dict[int, _Manoeuvre] = {}
        targets: dict[int, float] = {}
        # climbers from the bottom of their stack up, descenders from the top down
        order = sorted(g.members, key=lambda x: (senses[x] == 0,
                                                 g.depth(x, g.below if senses[x] >= 0 else g.above)))
        for x in order:
            sense = senses[x]
            prev = self.manoeuvres.get(x)
            mates = frozenset(g.above.get(x, set()) | g.below.get(x, set()))
            same = prev is not None and prev.sense == sense
            # (and the target of one climbing out under it, which it is set around)
            stack = frozenset((j, senses.get(j, 0), targets.get(j) if j in self._bound else None) for j in mates)
            if prev is not None and (x not in alt or (same and stack == prev.stack)):
                # not heard (coast on what it was told), or nothing changed around it
                man = prev if same else _Manoeuvre(sense, prev.target, mates, prev.start_alt,
                                                   committed=sense or prev.committed)
            else:
                # Worked out again when its partners or their senses change (one
                # may have become the middle of a stack), from where the
                # manoeuvre began so that the target does not run ahead of it.
                own = prev.start_alt if same else alt[x]

                def level(j: int) -> float | None:
                    """Where partner j will be: its target if it goes our way
                    or its altitude if it holds, either a third of ALIM
                    farther (we make that separation alone, and an altitude
                    loop closes the last metres of a step slowly: aiming past
                    the bare ALIM gets ALIM sooner), else where it is now.
                    One climbing out flies its own path whatever sense it
                    was given (a hold at the floor, say): that comes first."""
                    if j in self._bound and j in alt:
                        # climbing out, deaf to its advisory: anywhere from here
                        # to its own path's altitude when they meet
                        tau = self.pairs[(min(x, j), max(x, j))].tau
                        # (and the third: we make all of the separation alone)
                        ends = (alt[j], self._own_path(j, min(max(tau, 0.0), s.tau_ta)))
                        if sense > 0 and senses.get(j) == sense and j in targets and g.below.get(j):
                            # and its advisory, taken once out of its takeoff, where it
                            # climbs clear of ones under it
                            ends += (targets[j],)
                        return (max(ends) if sense > 0 else min(ends)) + sense * s.alim * BEYOND
                    if senses.get(j) == sense and j in targets:
                        return targets[j] + sense * s.alim * BEYOND
                    if j in alt and senses.get(j) == 0:
                        return alt[j] + sense * s.alim * BEYOND
                    return alt.get(j)

                ends_climb = x in self._bound and sense > 0 and not g.below.get(x)
                if ends_climb:
                    # deaf, nobody under it: its advisory is where its takeoff
                    # takes it, and it stays there once out of it (the others
                    # are set around its climb)
                    target = max(self._takeoff.get(x, planned[x]), alt[x])
                elif sense > 0:
                    known = [z for j in g.below.get(x, ()) if (z := level(j)) is not None]
                    target = max(planned[x], max([own, *known]) + s.alim)
                elif sense < 0:
                    known = [z for j in g.above.get(x, ()) if (z := level(j)) is not None]
                    target = min(planned[x], min([own, *known]) - s.alim)
                else:
                    target = prev.target if prev is not None and prev.sense == 0 else own
                if same and not ends_climb:
                    # A changed stack may need less of it (weaken, as TCAS II
                    # does), but not back past where it is now, nor nearer
                    # than ALIM and the third to where a partner it must pass
                    # is now (a partner's new sense takes time to show).
                    side = g.below if sense > 0 else g.above
                    guard = [alt[j] + sense * s.alim * (1 + BEYOND) for j in side.get(x, ()) if j in alt]
                    if sense > 0:
                        target = max(target, min(prev.target, max([alt[x], *guard])))
                    else:
                        target = min(target, max(prev.target, min([alt[x], *guard])))
                target = float(min(max(target, s.min_altitude), s.max_altitude))
                man = _Manoeuvre(sense, target, mates | (prev.intruders if prev else frozenset()), own,
                                 prev.cycles if same else 0, prev.reported if same else False, stack,
                                 sense or (prev.committed if prev else 0),
                                 prev.settle if same else self._settle(x, sense))
            # In a stack of four or more, stay ALIM (and the third) beyond the
            # partners that go the same way (their targets were set first), kept or not.
            # (beyond one in its takeoff climb only if that target is where it
            # climbs clear of ones under it: else level() has its path, as for a pair)
            if sense > 0:
                floor = [targets[j] + s.alim * (1 + BEYOND) for j in g.below.get(x, ())
                         if senses.get(j) == sense and j in targets and (j not in self._bound or g.below.get(j))]
                if floor and man.target < max(floor):
                    man = replace(man, target=float(min(max(floor), s.max_altitude)),
                                  intruders=man.intruders | mates)
            elif sense < 0:
                roof = [targets[j] - s.alim * (1 + BEYOND) for j in g.above.get(x, ())
                        if senses.get(j) == sense and j in targets and j not in self._bound]
                if roof and man.target > min(roof):
                    man = replace(man, target=float(max(min(roof), s.min_altitude)),
                                  intruders=man.intruders | mates)
            manoeuvres[x] = man
            targets[x] = man.target
            urgent = min(mates, key=lambda j: self.pairs[(min(x, j), max(x, j))].tau)
            tau = self.pairs[(min(x, urgent), max(x, urgent))].tau
            out.advisories[x] = ResolutionAdvisory(x, man.sense, man.target, urgent, tau)
        self._spread_climbs(g, senses, alt, manoeuvres, out)
        self._part_at_band_edge(g, senses, alt, manoeuvres, out)
        self.manoeuvres = manoeuvres
        self._anchored &= {x for x, m in manoeuvres.items() if m.sense == 0}
        self._ahead &= {x for x, m in manoeuvres.items() if m.sense > 0}

    def _predicted(self, x: int, tau: float, target: float) -> float:
        """Where x, climbing, will be in tau s: one climbing out on its own
        path, else its response (`_response`) up to its target (or where it
        is, if above it)."""
        if x in self._bound:
            return self._own_path(x, tau)
        return min(_response(self._alt[x], self._vz[x], +1, tau, *self._rates[x]), max(target, self._alt[x]))

    def _spread_climbs(self, g: "_Graph", senses: dict[int, int], alt: dict[int, float],
                       manoeuvres: dict[int, _Manoeuvre], out: TcasDecision) -> None:
        """Two of a stack that both climb (ahead of one climbing out under
        them, say) start close and climb at the same rate: targets ALIM apart
        are not enough, the upper one must be ALIM and the third above the
        lower one *at their closest approach*, flown with the model senses
        are chosen with (`_response`, up to the targets). Bottom up: the
        upper's target is raised to the lower's predicted altitude there,
        ALIM and the third, and ALIM more when it needs its full climb until
        then (its altitude loop slows over the last metres of a step: a
        target just enough leaves it short, found exploring); if even its
        full climb is short, the lower one's target comes down to fit under
        it, but not below where it is now nor below what it needs over the
        climbing ones under it: where both cannot be met it is set halfway,
        sharing the shortfall (within the band; the ceiling caps the top)."""
        if not self._ahead:
            return     # (every pair below needs one made to climb ahead)
        s = self.s
        gap = s.alim * (1 + BEYOND)

        def tau(a: int, b: int) -> float:
            return min(max(self.pairs[(min(a, b), max(a, b))].tau, 0.0), s.tau_ta)

        def climbing(x: int) -> bool:
            return senses.get(x) == 1 and x in manoeuvres and x in alt

        def set_target(x: int, z: float) -> None:
            z = float(min(max(z, s.min_altitude), s.max_altitude))
            manoeuvres[x] = replace(manoeuvres[x], target=z)
            a = out.advisories[x]
            out.advisories[x] = ResolutionAdvisory(x, a.sense, z, a.intruder, a.tau)

        for x in sorted(g.members, key=lambda m: g.depth(m, g.below)):
            if not climbing(x):
                continue
            for lo in sorted(g.below.get(x, ()), key=lambda m: g.depth(m, g.below)):
                if not climbing(lo) or not {x, lo} <= self._ahead | self._bound \
                        or not self._ahead & {x, lo} or lo in self._bound and not g.below.get(lo):
                    continue     # (other stacks: the floor in _advise; straight over a climber: level())
                if x in self._bound:
                    # climbing out over one climbing ahead of another: its own
                    # path; its advisory, taken after its takeoff, clears that one's
                    if manoeuvres[x].target < manoeuvres[lo].target + gap:
                        set_target(x, manoeuvres[lo].target + gap)
                    continue
                t = tau(x, lo)
                z_lo = self._predicted(lo, t, manoeuvres[lo].target)
                # (its full climb, or the ceiling: under it the lower one must fit)
                free = min(_response(alt[x], self._vz[x], +1, t, *self._rates[x]), s.max_altitude)
                if free < z_lo + gap and lo not in self._bound:
                    # short even at its full climb: the lower one stays lower
                    under = {k: self._predicted(k, tau(lo, k), manoeuvres[k].target) + gap
                             for k in g.below.get(lo, ()) if climbing(k)}
                    need = max(under.values(), default=-HUGE)
                    fit = free - gap
                    z = max(fit if need <= fit else (need + fit) / 2, alt[lo])
                    if need > fit:
                        # the stack cannot fit: the pairs left short of ALIM and the
                        # third are said (their altitude loops may leave them short of ALIM)
                        short = [k for k, zk in under.items() if zk > z + 1e-6]
                        short += [x] if free - z < gap - 1e-6 else []
                        for key in ((min(k, lo), max(k, lo)) for k in short):
                            if key not in out.no_room:
                                out.no_room.append(key)
                    if z < manoeuvres[lo].target:
                        set_target(lo, z)
                        z_lo = self._predicted(lo, t, z)
                want = z_lo + gap + (s.alim if free < z_lo + gap + s.alim else 0.0)
                if manoeuvres[x].target < want:
                    set_target(x, want)

    def _part_at_band_edge(self, g: "_Graph", senses: dict[int, int], alt: dict[int, float],
                           manoeuvres: dict[int, _Manoeuvre], out: TcasDecision) -> None:
        """Two of a stack going the same way whose lower (descending) met the
        floor, or whose upper (climbing) met the ceiling, end less than ALIM
        and the third apart (the margin every same-way pair of a stack aims
        for, see _advise): the one at the edge has the farthest to go and its
        altitude loop closes the last metres of that step slowly, so targets
        merely ALIM apart leave less than ALIM when they meet. The other one
        stops short, ALIM and the third from it (else ALIM), when that is
        still on its own side of where it is now (it backs off a little but
        does not reverse); otherwise, short of ALIM, the pair has no room."""
        alim = self.s.alim
        for _ in range(len(manoeuvres)):
            moved = False
            for upper, lower in g.edges:
                su, sl = senses.get(upper), senses.get(lower)
                if su != sl or su == 0 or upper not in manoeuvres or lower not in manoeuvres \
                        or self._bound & {upper, lower}:
                    continue
                tu, tl = manoeuvres[upper].target, manoeuvres[lower].target
                if tu - tl >= alim * (1 + BEYOND) - 1e-6:
                    continue
                mover, here = (upper, alt.get(upper)) if su < 0 else (lower, alt.get(lower))
                for gap in (alim * (1 + BEYOND), alim):
                    need = tl + gap if su < 0 else tu - gap
                    if here is not None and (need - here) * su >= -1e-6 and (
                            self.s.min_altitude <= need <= self.s.max_altitude):
                        break
                else:
                    if tu - tl < alim - 1e-6:
                        key = (min(upper, lower), max(upper, lower))
                        if key not in out.no_room:
                            out.no_room.append(key)
                    continue
                if (need - (tu if su < 0 else tl)) * su >= -1e-6:
                    continue     # the fallback (ALIM) is no better than what it has
                manoeuvres[mover] = replace(manoeuvres[mover], target=float(need))
                a = out.advisories[mover]
                out.advisories[mover] = ResolutionAdvisory(mover, a.sense, float(need), a.intruder, a.tau)
                moved = True
            if not moved:
                break


def _response(z: float, vz: float, sense: int, t: float, climb: float, sink: float) -> float:
    """Altitude t s ahead of one told to go `sense` now: its vertical speed
    held for RESPONSE_DELAY, then changed at RESPONSE_ACCEL toward its climb
    (or sink) rate; one already faster that way keeps its speed."""
    d = min(t, RESPONSE_DELAY)
    z, t = z + vz * d, t - d
    want = climb if sense > 0 else -sink
    if (want - vz) * sense <= 0:
        return z + vz * t
    acc = RESPONSE_ACCEL * sense
    ramp = min(t, (want - vz) / acc)
    return z + vz * ramp + 0.5 * acc * ramp ** 2 + want * (t - ramp)


def closest_approach(a: Track, b: Track) -> tuple[float, float, float]:
    """(time s, horizontal m, vertical m) of the closest horizontal approach
    if both keep their velocities (now if they are already opening)."""
    d = np.subtract(b.position, a.position)
    w = np.subtract(b.velocity, a.velocity)
    w2 = float(w[0] ** 2 + w[1] ** 2)
    t = max(0.0, -float(d[0] * w[0] + d[1] * w[1]) / w2) if w2 > 1e-9 else 0.0
    at = d + w * t
    return t, float(np.hypot(at[0], at[1])), float(abs(at[2]))


def _downward(pairs: dict[tuple[int, int], _Pair]) -> dict[int, list[int]]:
    """Upper -> lowers of the pairs in resolution."""
    down: dict[int, list[int]] = {}
    for key, pair in pairs.items():
        if pair.threat is Threat.RA:
            down.setdefault(pair.upper, []).append(key[0] + key[1] - pair.upper)
    return down


def _reaches(down: dict[int, list[int]], top: int, bottom: int) -> bool:
    """Whether `bottom` is below `top` through a chain of pairs in resolution."""
    if top not in down:
        return False
    seen, todo = {top}, [top]
    while todo:
        for y in down.get(todo.pop(), ()):
            if y == bottom:
                return True
            if y not in seen:
                seen.add(y)
                todo.append(y)
    return False


_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _all_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays of every pair i < j (cached: the fleet size rarely changes)."""
    if n not in _PAIRS:
        _PAIRS.clear()
        _PAIRS[n] = np.triu_indices(n, k=1)
    return _PAIRS[n]


class _Graph:
    """Pairs in resolution as edges upper -> lower, with the longest chain
    of conflicts above and below each aircraft."""

    def __init__(self, oriented: list[tuple[tuple[int, int], int]]) -> None:
        self.above: dict[int, set[int]] = {}
        self.below: dict[int, set[int]] = {}
        self.edges: list[tuple[int, int]] = []
        for key, upper in oriented:
            lower = key[0] if upper == key[1] else key[1]
            self.edges.append((upper, lower))
            self.below.setdefault(upper, set()).add(lower)
            self.above.setdefault(lower, set()).add(upper)
        self.members = sorted(set(self.above) | set(self.below))
        self._memo: dict[tuple[int, int], int] = {}

    def depth(self, x: int, side: dict[int, set[int]], seen: frozenset = frozenset()) -> int:
        key = (x, id(side))
        if key in self._memo:
            return self._memo[key]
        nxt = [j for j in side.get(x, ()) if j not in seen]   # a cycle (noise) is cut
        d = 1 + max((self.depth(j, side, seen | {x}) for j in nxt), default=-1) if nxt else 0
        self._memo[key] = d
        return d
