"""Vertical TCAS for the fleet, as the paper's low level: every cycle, pairs in
conflict get complementary resolution advisories, one climbs and one
descends, and each returns to its planned altitude when the pair diverges.

Pure: `Tcas.step(now, traffic)` takes the reported tracks and time and returns
the advisories; the runtime turns them into altitude commands. All pairs are
tested at once with numpy. Thresholds follow Paparazzi's module (TAU_TA 10 s,
TAU_RA 5 s, DMOD 10 m, ALIM 15 m): see ../shared/reference/tcas.md.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .mission.model import TcasSettings

HUGE = 1e9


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
    intruder: int
    tau: float


@dataclass
class TcasDecision:
    advisories: dict[int, ResolutionAdvisory] = field(default_factory=dict)
    new_ra: list[tuple[int, int, float]] = field(default_factory=list)     # (a, b, tau)
    cleared: list[tuple[int, int]] = field(default_factory=list)
    new_ta: list[tuple[int, int, float]] = field(default_factory=list)
    returning: list[int] = field(default_factory=list)   # RA over: back to planned altitude
    stale: list[int] = field(default_factory=list)       # tracks too old to trust


@dataclass
class _Pair:
    threat: Threat
    senses: dict[int, int]
    targets: dict[int, float]


class Tcas:
    def __init__(self, settings: TcasSettings) -> None:
        self.s = settings
        self.pairs: dict[tuple[int, int], _Pair] = {}

    def in_resolution(self, sysid: int) -> bool:
        return any(sysid in key and p.threat is Threat.RA for key, p in self.pairs.items())

    def step(self, now: float, traffic: list[Track]) -> TcasDecision:
        s = self.s
        out = TcasDecision()
        fresh = [t for t in traffic if t.age <= s.max_age]
        out.stale = [t.sysid for t in traffic if t.age > s.max_age]
        ids = [t.sysid for t in fresh]
        before_ra = {sid for key, p in self.pairs.items() if p.threat is Threat.RA for sid in key}
        if len(fresh) < 2:
            for key in list(self.pairs):
                if self.pairs[key].threat is Threat.RA:
                    out.cleared.append(key)
            self.pairs.clear()
            out.returning = sorted(before_ra)
            return out
        p = np.array([t.position for t in fresh], dtype=float)
        v = np.array([t.velocity for t in fresh], dtype=float)
        d = p[None, :, :] - p[:, None, :]          # d[i, j] = p_j - p_i
        dv = v[:, None, :] - v[None, :, :]         # dv[i, j] = v_i - v_j
        r2 = np.einsum("ijk,ijk->ij", d, d)
        closing = np.einsum("ijk,ijk->ij", d, dv)  # > 0 when closing
        with np.errstate(divide="ignore", invalid="ignore"):
            # Modified tau (TCAS II): (r^2 - DMOD^2) / (r * rdot) * r, i.e.
            # protective at slow closure; falls back to 0 inside DMOD.
            tau = np.where(closing > 1e-9, np.maximum(r2 - s.dmod ** 2, 0.0) / closing, HUGE)
        dz = d[:, :, 2]
        vz_rel = -dv[:, :, 2]                      # rate of change of dz
        with np.errstate(divide="ignore", invalid="ignore"):
            t_coalt = np.where(dz * vz_rel < 0, -dz / vz_rel, HUGE)
        horiz = np.hypot(d[:, :, 0], d[:, :, 1])
        inside = (horiz < s.dmod) & (np.abs(dz) < 2 * s.alim)
        vertical = (np.abs(dz) < 2 * s.alim) | (t_coalt < s.tau_ra)
        ra_now = ((tau < s.tau_ra) & vertical) | inside
        ta_now = ((tau < s.tau_ta) & ((np.abs(dz) < 3 * s.alim) | (t_coalt < s.tau_ta))) | inside
        diverging = closing <= 0

        n = len(fresh)
        keep: dict[tuple[int, int], _Pair] = {}
        candidates: list[tuple[float, int, int]] = []
        for i in range(n):
            for j in range(i + 1, n):
                key = (ids[i], ids[j])
                old = self.pairs.get(key)
                if old is not None and old.threat is Threat.RA:
                    if diverging[i, j] and not inside[i, j]:
                        out.cleared.append(key)
                        continue
                    keep[key] = old
                    continue
                if ra_now[i, j]:
                    candidates.append((float(tau[i, j]), i, j))
                elif ta_now[i, j]:
                    if old is None:
                        out.new_ta.append((key[0], key[1], float(tau[i, j])))
                    keep[key] = _Pair(Threat.TA, {}, {})
        for key, pair in list(self.pairs.items()):
            if key not in keep and pair.threat is Threat.RA and key not in out.cleared:
                out.cleared.append(key)   # one of the two is gone or stale

        # Senses: an aircraft flies one sense per cycle. Established RAs keep
        # theirs (no reversals); new pairs, most urgent first, complement them.
        sense: dict[int, int] = {}
        for pair in keep.values():
            if pair.threat is Threat.RA:
                for sid, sn in pair.senses.items():
                    sense.setdefault(sid, sn)
        index = {sid: k for k, sid in enumerate(ids)}
        for t, i, j in sorted(candidates):
            a, b = ids[i], ids[j]
            sa, sb = sense.get(a), sense.get(b)
            if sa is None and sb is None:
                dz_ab = p[j, 2] - p[i, 2]
                if dz_ab > s.alim / 2:
                    sa, sb = -1, +1
                elif dz_ab < -s.alim / 2:
                    sa, sb = +1, -1
                else:   # co-altitude: the lower sysid descends (Paparazzi's rule)
                    sa, sb = (-1, +1) if a < b else (+1, -1)
            elif sa is None:
                sa = -sb
            elif sb is None:
                sb = -sa
            elif sa == sb and sa != 0:
                # Both already committed the same way by other threats: neither
                # reverses; the one nearer the other's way holds its altitude
                # (the higher of two descenders, the lower of two climbers).
                a_first = (p[i, 2], -a) > (p[j, 2], -b)   # a is higher (tie: lower sysid)
                if (sa < 0) == a_first:
                    sa = 0
                else:
                    sb = 0
            sense[a], sense[b] = sa, sb
            za, zb = p[i, 2], p[j, 2]
            targets = {a: self._target(sa, za, zb, fresh[i].planned_altitude),
                       b: self._target(sb, zb, za, fresh[j].planned_altitude)}
            keep[(a, b)] = _Pair(Threat.RA, {a: sa, b: sb}, targets)
            out.new_ra.append((a, b, t))
        self.pairs = keep

        # One advisory per aircraft: its sense, to the most demanding target.
        for (a, b), pair in keep.items():
            if pair.threat is not Threat.RA:
                continue
            for me, other in ((a, b), (b, a)):
                sn = sense[me]
                target = pair.targets.get(me)
                if target is None or pair.senses.get(me) != sn:
                    i, j = index[me], index[other]
                    target = self._target(sn, p[i, 2], p[j, 2], fresh[i].planned_altitude)
                    pair.senses[me], pair.targets[me] = sn, target
                prev = out.advisories.get(me)
                if prev is None or (sn > 0 and target > prev.target_altitude) or (
                        sn < 0 and target < prev.target_altitude) or sn != prev.sense:
                    i, j = index[me], index[other]
                    out.advisories[me] = ResolutionAdvisory(me, sn, target, other, float(tau[i, j]))
        now_ra = set(out.advisories)
        out.returning = sorted(before_ra - now_ra)
        return out

    def _target(self, sense: int, own: float, intruder: float, planned: float) -> float:
        s = self.s
        if sense > 0:
            target = max(planned, max(own, intruder) + s.alim)
        elif sense < 0:
            target = min(planned, min(own, intruder) - s.alim)
        else:
            target = own
        return float(min(max(target, s.min_altitude), s.max_altitude))
