"""Vertical TCAS for the fleet, as the paper's low level: every cycle, pairs in
conflict get complementary resolution advisories, one climbs and one
descends, and each returns to its planned altitude when the pair diverges.

Pure: `Tcas.step(now, traffic)` takes the reported tracks and time and returns
the advisories; the runtime turns them into altitude commands. All pairs are
screened at once with numpy (a k-d tree first for large fleets). Thresholds
follow Paparazzi's module (TAU_TA 10 s, TAU_RA 5 s, DMOD 10 m, ALIM 15 m),
the range test uses TCAS II's modified tau: see ../shared/reference/tcas.md.

Senses. Every pair in resolution is oriented: one member is the *upper*
(the one already higher; at equal altitude the higher sysid, so the lower
sysid descends as in Paparazzi). An aircraft with nobody in conflict above
it climbs, one with nobody below it descends, one with conflicts on both
sides holds its altitude. So within one cycle each aircraft has one sense
for all its conflicts, the upper of every pair moves up relative to the
lower (never both climbing, never both descending), and an orientation,
once set, stays until the pair clears, except for one reversal when an
aircraft keeps moving against its advisory.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .mission.model import TcasSettings

HUGE = 1e9
CO_ALTITUDE = 0.5      # m: closer than this, two aircraft are "at equal altitude"
WRONG_WAY = 0.5        # m/s against the advised sense counts as not complying
PROGRESS = 0.5         # m an aircraft must have moved its way after reversal_cycles
DENSE_MAX = 200        # up to this many aircraft every pair is screened directly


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

    def in_resolution(self, sysid: int) -> bool:
        return sysid in self.manoeuvres

    # -- screening: all pairs at once ------------------------------------------------
    def _screen(self, p: np.ndarray, v: np.ndarray, extra: list[tuple[int, int]]) -> _PairMetrics:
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
        ra = (((tau < s.tau_ra) & hmd_ok) | near_h) & (level | (t_coalt < s.tau_ra))
        ta = ((tau < s.tau_ta) | near_h) & (level | (t_coalt < s.tau_ta))
        # Apart and opening: no return into conflict. "Apart" is Paparazzi's
        # not inside (within DMOD and 2 x ALIM vertically): two multirotors
        # holding position one above the other, ALIM apart after their
        # advisories, would otherwise never end them (the soak saw one hover
        # 800 s over an idle one until its battery ran low).
        inside = near_h & (np.abs(dz) < 2.0 * s.alim)
        clear = (closing <= 0) & ~inside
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
            m = self._screen(p, v, tracked)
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
        self._check_compliance(keep, alt, vz, out)

        # New conflicts, most urgent first, are oriented: the higher goes up.
        for tau, (a, b) in sorted(new):
            keep[(a, b)] = _Pair(Threat.RA, upper=self._upper(a, b, alt, vz, tau, keep), tau=tau)
            out.new_ra.append((a, b, tau))
        self.pairs = keep

        senses, graph = self._senses(alt, out)
        self._advise(senses, graph, alt, {t.sysid: t.planned_altitude for t in fresh}, out)
        out.returning = sorted(before - set(self.manoeuvres))
        return out

    def _upper(self, a: int, b: int, alt: dict[int, float], vz: dict[int, float], tau: float,
               pairs: dict) -> int:
        """Which of a new pair goes up: the one higher at the closest
        approach, its altitude projected with its vertical speed over at most
        tau_ra (TCAS II's sense; for two level aircraft the one already
        higher, and one climbing through the other's level is not told to
        reverse its climb, Paparazzi's rule for a climbing peer); at equal
        altitude the one already climbing (or the other of one already
        descending) for its other conflicts, else the higher sysid."""
        ahead = min(max(tau, 0.0), self.s.tau_ra)
        dz = (alt[b] + vz[b] * ahead) - (alt[a] + vz[a] * ahead)
        if abs(dz) < CO_ALTITUDE:
            dz = alt[b] - alt[a]
        if abs(dz) >= CO_ALTITUDE:
            return b if dz > 0 else a
        sa, sb = (self._sense_now(x, pairs) for x in (a, b))
        if sa > 0 or sb < 0:
            return a
        if sb > 0 or sa < 0:
            return b
        return max(a, b)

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
                if man is None or man.sense == 0:
                    pair.wrong[me] = 0
                    continue
                if man.sense * vz[me] < -WRONG_WAY:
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
            if me not in alt or man.sense == 0 or man.reported:
                continue
            man.cycles += 1
            moved = (alt[me] - man.start_alt) * man.sense
            if (man.cycles >= s.reversal_cycles and moved < PROGRESS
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
            else:
                senses[x] = (down > up) - (down < up)
        margin = s.alim / 3

        def room(x: int, sense: int) -> bool:
            if x not in alt:
                return True
            return (s.max_altitude - alt[x] if sense > 0 else alt[x] - s.min_altitude) >= margin

        for x in g.members:
            man = self.manoeuvres.get(x)
            if man is not None and man.sense * senses[x] < 0 and x not in self._reversing:
                senses[x] = 0      # a new place in a deep stack weakens a sense, never reverses it
            if senses[x] != 0 and (man is None or man.sense != senses[x]) and not room(x, senses[x]):
                senses[x] = 0
        for upper, lower in g.edges:
            if senses[upper] > senses[lower] or (senses[upper] == senses[lower] != 0):
                continue
            if not g.below.get(lower) and room(lower, -1):
                senses[lower] = -1
            elif not g.above.get(upper) and room(upper, +1):
                senses[upper] = +1
            else:
                out.no_room.append((min(upper, lower), max(upper, lower)))
        return senses, g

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
            if prev is not None and (x not in alt or (prev.sense == sense and mates <= prev.intruders)):
                man = prev if prev.sense == sense else _Manoeuvre(sense, prev.target, mates, prev.start_alt)
            else:
                own = alt[x]

                def level(j: int) -> float | None:
                    """Where partner j will be: its target if it goes our way,
                    a third of ALIM farther if it holds (we make the whole
                    separation alone, so not just to its edge), else now."""
                    if senses.get(j) == sense and j in targets:
                        return targets[j]
                    if j in alt and senses.get(j) == 0:
                        return alt[j] + sense * s.alim / 3
                    return alt.get(j)

                if sense > 0:
                    known = [z for j in g.below.get(x, ()) if (z := level(j)) is not None]
                    target = max(planned[x], max([own, *known]) + s.alim)
                elif sense < 0:
                    known = [z for j in g.above.get(x, ()) if (z := level(j)) is not None]
                    target = min(planned[x], min([own, *known]) - s.alim)
                else:
                    target = prev.target if prev is not None and prev.sense == 0 else own
                if prev is not None and prev.sense == sense:
                    target = max(target, prev.target) if sense > 0 else min(target, prev.target)
                target = float(min(max(target, s.min_altitude), s.max_altitude))
                man = _Manoeuvre(sense, target, mates | (prev.intruders if prev else frozenset()), own)
            # In a stack of four or more, stay ALIM beyond the partners that go
            # the same way (their targets were set first), kept or not.
            if sense > 0:
                floor = [targets[j] + s.alim for j in g.below.get(x, ()) if senses.get(j) == sense and j in targets]
                if floor and man.target < max(floor):
                    man = _Manoeuvre(sense, float(min(max(floor), s.max_altitude)), man.intruders | mates,
                                     man.start_alt, man.cycles, man.reported)
            elif sense < 0:
                roof = [targets[j] - s.alim for j in g.above.get(x, ()) if senses.get(j) == sense and j in targets]
                if roof and man.target > min(roof):
                    man = _Manoeuvre(sense, float(max(min(roof), s.min_altitude)), man.intruders | mates,
                                     man.start_alt, man.cycles, man.reported)
            manoeuvres[x] = man
            targets[x] = man.target
            urgent = min(mates, key=lambda j: self.pairs[(min(x, j), max(x, j))].tau)
            tau = self.pairs[(min(x, urgent), max(x, urgent))].tau
            out.advisories[x] = ResolutionAdvisory(x, man.sense, man.target, urgent, tau)
        self._part_at_band_edge(g, senses, alt, manoeuvres, out)
        self.manoeuvres = manoeuvres

    def _part_at_band_edge(self, g: "_Graph", senses: dict[int, int], alt: dict[int, float],
                           manoeuvres: dict[int, _Manoeuvre], out: TcasDecision) -> None:
        """Two of a stack going the same way whose lower (descending) met the
        floor, or whose upper (climbing) met the ceiling, end less than ALIM
        apart: the other one stops short, ALIM from it, when that is still on
        its own side of where it is now (it backs off a little but does not
        reverse); otherwise the pair is said to have no room."""
        alim = self.s.alim
        for _ in range(len(manoeuvres)):
            moved = False
            for upper, lower in g.edges:
                su, sl = senses.get(upper), senses.get(lower)
                if su != sl or su == 0 or upper not in manoeuvres or lower not in manoeuvres:
                    continue
                tu, tl = manoeuvres[upper].target, manoeuvres[lower].target
                if tu - tl >= alim - 1e-6:
                    continue
                mover, need = (upper, tl + alim) if su < 0 else (lower, tu - alim)
                here = alt.get(mover)
                if here is None or (need - here) * su < -1e-6 or not (
                        self.s.min_altitude <= need <= self.s.max_altitude):
                    key = (min(upper, lower), max(upper, lower))
                    if key not in out.no_room:
                        out.no_room.append(key)
                    continue
                m = manoeuvres[mover]
                manoeuvres[mover] = _Manoeuvre(m.sense, float(need), m.intruders, m.start_alt,
                                               m.cycles, m.reported)
                a = out.advisories[mover]
                out.advisories[mover] = ResolutionAdvisory(mover, a.sense, float(need), a.intruder, a.tau)
                moved = True
            if not moved:
                break


def closest_approach(a: Track, b: Track) -> tuple[float, float, float]:
    """(time s, horizontal m, vertical m) of the closest horizontal approach
    if both keep their velocities (now if they are already opening)."""
    d = np.subtract(b.position, a.position)
    w = np.subtract(b.velocity, a.velocity)
    w2 = float(w[0] ** 2 + w[1] ** 2)
    t = max(0.0, -float(d[0] * w[0] + d[1] * w[1]) / w2) if w2 > 1e-9 else 0.0
    at = d + w * t
    return t, float(np.hypot(at[0], at[1])), float(abs(at[2]))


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
