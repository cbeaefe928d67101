"""Airspace kept for an aircraft the planner can no longer hear (pure).

An aircraft declared DEAD because its link went silent may still be flying:
ArduCopter (FS_GCS_ENABLE), ArduPlane (FS_GCS_ENABL) and PX4 (NAV_DLL_ACT)
all ship with the GCS failsafe off, so it flies on with its mission; with
the failsafe on it returns home at about its altitude. TCAS cannot steer
what it cannot hear, so whoever takes its task over, is sent through
where it was last seen, or is already working there, flies at an altitude
clear of every one it may be at (from the one it last reported to those its
mission was taking it to), until it is heard again or its battery must be
flat (the soak, seed 100071: a replacement on the same lanes at the same
altitude met it 6 m apart as its link came back).

An aircraft DEAD but heard and still in the air (its battery failsafe's
landing, or a landing the planner ordered) is coming down from where it is:
nothing below it is clear until it is seen on the ground, so whoever is sent
there flies 2 x ALIM over it (soak seed 300021: a replacement sent to hover
at 25 m over a PX4 copter landing from 25 m on its battery failsafe).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

Point = tuple[float, float]
Band = tuple[float, float]     # (lowest, highest) altitude, m


def lost_band(last: float, bound_for: Iterable[float]) -> Band:
    """The altitudes a silent aircraft may be at: from the last it reported
    to every one it was on its way to (its mission's remaining items, its
    task's level, an advisory's target). Its last altitude alone is not
    enough: the soak's seed 100197 lost one at 55 m climbing to 80 m, and
    the aircraft that took its task over, sent 2 x ALIM above 55 m, met it
    at 85 m."""
    zs = [last, *(z for z in bound_for if math.isfinite(z))]
    return min(zs), max(zs)


def deconflicted_altitude(altitude: float, reserved: Iterable[float | Band], separation: float,
                          floor: float, ceiling: float, may_descend: bool,
                          columns: Iterable[float] = ()) -> float | None:
    """The altitude to fly a task planned at `altitude`, at least
    `separation` from every reserved altitude or band (lo, hi: a lost
    aircraft anywhere between its last altitude and those it was sent to)
    and `separation` above the top of every column (an aircraft coming
    down from there to the ground), within [floor, ceiling].

    `altitude` itself when it is clear; else the lowest clear one above it
    (a survey flown higher keeps its lanes and only widens each lane's
    footprint: more overlap, no gap); else, when `may_descend` (not for a
    survey: a lower footprint would leave gaps between lanes spaced for
    this altitude), the highest clear one below it. None when nothing in
    the band is clear."""
    held = sorted(r if isinstance(r, tuple) else (r, r) for r in reserved)
    tops = sorted(columns)
    eps = 1e-6

    def clear(z: float) -> bool:
        return (floor - eps <= z <= ceiling + eps
                and all(z <= lo - separation + eps or z >= hi + separation - eps for lo, hi in held)
                and all(z >= c + separation - eps for c in tops))

    if clear(altitude):
        return altitude
    up = sorted(z for z in [hi + separation for _, hi in held] + [c + separation for c in tops]
                if z > altitude and clear(z))
    if up:
        return up[0]
    if may_descend:
        down = sorted((z for z in (lo - separation for lo, _ in held) if z < altitude and clear(z)),
                      reverse=True)
        if down:
            return down[0]
    return None


def passes_near(path: Sequence[Point], point: Point, radius: float) -> bool:
    """Whether the polyline `path` (one point: a hover) comes within
    `radius` of `point` (horizontal metres)."""
    if len(path) == 1:
        return math.hypot(path[0][0] - point[0], path[0][1] - point[1]) < radius
    return any(_segment_distance(a, b, point) < radius for a, b in zip(path, path[1:]))


def _segment_distance(a: Point, b: Point, p: Point) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
    return math.hypot(a[0] + t * dx - p[0], a[1] + t * dy - p[1])
