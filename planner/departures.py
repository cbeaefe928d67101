"""Departures from the field kept apart by their paths (pure).

A departure is the airspace an aircraft will fly through from where it
stands to its standby point: its takeoff climb (straight up where it stands
for a multirotor, straight ahead for a fixed wing's climb-out, then its turn
towards the standby point), the leg to the standby point (changing from the
takeoff altitude to the standby altitude on the way), and, for a plane, its
standby circle. During the climb it cannot follow a TCAS advisory (ArduPlane's
NAV_TAKEOFF, ArduCopter's GUIDED takeoff: MAV_LANDED_STATE_TAKEOFF), and
two multirotors that meet while climbing or hovering cannot make `alim` in
time (the soak, seed 100168: two copters parked 30 m apart, each on its way
crossing the other's, 8.7 m and 2.2 m).

So a departure may start only when it keeps `radius` (3 x DMOD, a distance
of exactly `radius` is clear) horizontally from every other departure still
to be flown (their standby circles excepted), unless their altitude bands
are `alim` or more apart; and when its climb keeps that distance from the
other aircraft in the air (where they are now) and from the standby circles
of those on their way, which TCAS can steer. Where a departure crosses such
traffic after its climb, the encounter is an en-route one, TCAS's (the
paper's Figure 5: yellow's climb-out crosses red's standby circle).

No clock, no I/O: the controller describes each aircraft's departure from
its telemetry and carries out the answer."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

Point = tuple[float, float]

GROUND_ROLL = 50.0   # m a plane may roll before it lifts off (ArduPlane's TKOFF_*; the SITL's 25 m)


@dataclass(frozen=True)
class Airspace:
    """Part of a flight: within `margin` of the polyline `path` (one point:
    a column or a circle about it) horizontally, between `lo` and `hi` m.
    `deaf`: a takeoff climb, which does not follow TCAS's advisories.
    `settled`: circling its standby point, as it will once there: traffic
    for TCAS, kept clear of others' climbs only."""
    path: tuple[Point, ...]
    lo: float
    hi: float
    margin: float = 0.0
    deaf: bool = False
    settled: bool = False
    # (min x, min y, max x, max y) widened by the margin: most pairs of a
    # large fleet are told apart by their boxes alone
    box: tuple[float, float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        xs, ys = [p[0] for p in self.path], [p[1] for p in self.path]
        m = self.margin
        object.__setattr__(self, "box", (min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m))


@dataclass(frozen=True)
class Traffic:
    """Another aircraft's airspace. `reserved`: a departure still to be
    flown (or one that cannot be seen: a lost link), kept clear by the
    whole of a new departure; else ordinary traffic where it is now, kept
    clear by the new departure's climb only."""
    name: str
    airspace: tuple[Airspace, ...]
    reserved: bool


def climb_out_length(climb: float, speed: float, climb_rate: float, on_ground: bool) -> float:
    """Horizontal metres a fixed wing flies while it climbs `climb` m at
    `climb_rate` and `speed` (plus its ground roll if still on the ground)."""
    return max(0.0, climb) * speed / climb_rate + (GROUND_ROLL if on_ground else 0.0)


def departure(where: Point, alt: float, standby: Point, standby_alt: float, *,
              climb_to: float | None, climb_out: float = 0.0, course: float | None = None,
              turn: float = 0.0, circle: float = 0.0) -> tuple[Airspace, ...]:
    """What is left of a departure from `where` at `alt` m.

    `climb_to`: the takeoff altitude while it still climbs to it (None once
    the takeoff is over). `climb_out`: the horizontal length of that climb
    (0 for a multirotor), along `course` (degrees from north, clockwise;
    None when unknown: anywhere within that distance). `turn`: the plane's
    turn radius (its turn towards the standby point after the climb-out,
    see _turn). `circle`: its loiter radius about the standby point (0 for
    a multirotor, which hovers there)."""
    pieces: list[Airspace] = []
    start, start_alt, leg_margin = where, alt, 0.0
    if climb_to is not None:
        if climb_out > 0 and course is None:
            end, margin = where, climb_out
            leg_margin = climb_out
        else:
            c = math.radians(course or 0.0)
            end, margin = (where[0] + climb_out * math.sin(c), where[1] + climb_out * math.cos(c)), 0.0
        pieces.append(Airspace((where, end) if end != where else (where,), min(alt, climb_to), climb_to,
                               margin, deaf=True))
        if turn > 0:
            piece = _turn(end, course, standby, turn, margin, min(climb_to, standby_alt),
                          max(climb_to, standby_alt))
            if piece is not None:
                pieces.append(piece)
        start, start_alt = end, max(alt, climb_to)
    pieces.append(Airspace((start, standby) if start != standby else (standby,),
                           min(start_alt, standby_alt), max(start_alt, standby_alt), leg_margin))
    if circle > 0:
        pieces.append(Airspace((standby,), standby_alt, standby_alt, circle, settled=True))
    return tuple(pieces)


def _turn(end: Point, course: float | None, standby: Point, radius: float, blur: float,
          lo: float, hi: float) -> Airspace | None:
    """Where a plane turns from its climb-out `course` towards `standby`:
    within `radius` of the centre of a turn to the standby point's side;
    within two radii of `end` when the point is straight behind (either
    side) or the course unknown (`blur`: how far `end` may be off); None
    when the point is straight ahead (no turn)."""
    if course is None:
        return Airspace((end,), lo, hi, 2 * radius + blur)
    c = math.radians(course)
    ux, uy = math.sin(c), math.cos(c)
    dx, dy = standby[0] - end[0], standby[1] - end[1]
    side = ux * dy - uy * dx          # > 0: the standby point is to the left
    if abs(side) < radius:
        if ux * dx + uy * dy >= 0:
            return None
        return Airspace((end,), lo, hi, 2 * radius + blur)
    px, py = (-uy, ux) if side > 0 else (uy, -ux)
    return Airspace(((end[0] + radius * px, end[1] + radius * py),), lo, hi, radius + blur)


def conflicts(mine: Sequence[Airspace], traffic: Sequence[Traffic], radius: float,
              alim: float) -> list[str]:
    """The names of the traffic a departure `mine` would come within
    `radius` (plus both margins) of horizontally while their altitude
    bands are less than `alim` apart: [] when it may go. A climb (deaf)
    counts against everything; the rest of a departure against the rest of
    a reserved one, standby circles (settled) excepted."""
    names = []
    for t in traffic:
        if any(_close(a, b, radius, alim) for a in mine for b in t.airspace
               if a.deaf or b.deaf or (t.reserved and not (a.settled or b.settled))):
            names.append(t.name)
    return names


def _close(a: Airspace, b: Airspace, radius: float, alim: float) -> bool:
    gap = max(b.lo - a.hi, a.lo - b.hi)
    if gap >= alim:
        return False
    (ax0, ay0, ax1, ay1), (bx0, by0, bx1, by1) = a.box, b.box
    if max(bx0 - ax1, ax0 - bx1) >= radius or max(by0 - ay1, ay0 - by1) >= radius:
        return False
    return path_distance(a.path, b.path) < radius + a.margin + b.margin


def path_distance(p: Sequence[Point], q: Sequence[Point]) -> float:
    """Least horizontal distance between two polylines (one point each at least)."""
    ps = list(zip(p, p[1:])) or [(p[0], p[0])]
    qs = list(zip(q, q[1:])) or [(q[0], q[0])]
    return min(_segments(a, b, c, d) for a, b in ps for c, d in qs)


def _segments(a: Point, b: Point, c: Point, d: Point) -> float:
    if _cross(a, b, c, d):
        return 0.0
    return min(_to_segment(a, c, d), _to_segment(b, c, d), _to_segment(c, a, b), _to_segment(d, a, b))


def _cross(a: Point, b: Point, c: Point, d: Point) -> bool:
    """Whether segments ab and cd properly cross (touching is caught by the distances)."""
    def side(p: Point, q: Point, r: Point) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    d1, d2, d3, d4 = side(c, d, a), side(c, d, b), side(a, b, c), side(a, b, d)
    return d1 * d2 < 0 and d3 * d4 < 0


def _to_segment(p: Point, a: Point, b: Point) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
    return math.hypot(a[0] + t * dx - p[0], a[1] + t * dy - p[1])
