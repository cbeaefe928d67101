"""Surveillance of a rectangle by parallel lanes (the paper's section V:
"dividing the zone as the parallel lines", circling outside the zone at
each turn). Pure geometry in local metres, x east, y north.

Lanes run along the rectangle's long side, which gives the fewest lanes and
so the fewest turns; they alternate direction (boustrophedon) and overshoot
both edges so a fixed wing makes its turn outside the zone and is straight
and level over all of it.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

G = 9.80665  # m/s², standard gravity

# Tolerance on short_side / spacing, so 320 m at 80 m gives 4 lanes, not 5.
_EPS = 1e-9


def turn_radius(speed: float, bank_deg: float = 35.0) -> float:
    """Radius (m) of a coordinated level turn at ``speed`` (m/s) and bank
    ``bank_deg``: R = V² / (g·tan φ). About 32 m at 15 m/s and 35°."""
    if not (math.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed must be finite and >= 0, got {speed!r}")
    if not (0.0 < bank_deg < 90.0):
        raise ValueError(f"bank_deg must be in (0, 90), got {bank_deg!r}")
    return speed * speed / (G * math.tan(math.radians(bank_deg)))


@dataclass(frozen=True)
class Lane:
    """One straight sweep, flown from ``start`` to ``end``; ``index`` is
    its place in flying order, so a handover can resume at a given lane."""

    index: int
    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)


def survey_lanes(
    corner1: tuple[float, float],
    corner2: tuple[float, float],
    spacing: float,
    overshoot: float,
    start_near: tuple[float, float] | None = None,
) -> list[Lane]:
    """Boustrophedon lanes covering the axis-aligned rectangle with opposite
    corners ``corner1`` and ``corner2``.

    n = ceil(short_side / spacing) lanes, evenly spread (actual step
    short_side / n <= spacing) with the outer lanes half a step inside the
    edges, each extended ``overshoot`` metres beyond both edges. Of the four
    possible starts (either outer lane, either direction) the one whose first
    point is nearest ``start_near`` is chosen; without it, the lane nearest
    the south (or west) edge flown towards east (or north). Ties go to that
    same order: low lane first, then forward direction.
    """
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be finite and > 0, got {spacing!r}")
    if not (math.isfinite(overshoot) and overshoot >= 0):
        raise ValueError(f"overshoot must be finite and >= 0, got {overshoot!r}")
    coords = (*corner1, *corner2, *(start_near or ()))
    if not all(math.isfinite(c) for c in coords):
        raise ValueError("corners and start_near must be finite")
    x_lo, x_hi = sorted((corner1[0], corner2[0]))
    y_lo, y_hi = sorted((corner1[1], corner2[1]))
    width, height = x_hi - x_lo, y_hi - y_lo
    if width <= 0 or height <= 0:
        raise ValueError(f"degenerate rectangle {width:g} m x {height:g} m")

    along_x = width >= height  # lanes run east-west when the zone is wide
    if along_x:
        along_lo, along_hi, cross_lo, cross = x_lo, x_hi, y_lo, height
    else:
        along_lo, along_hi, cross_lo, cross = y_lo, y_hi, x_lo, width
    count = max(1, math.ceil(cross / spacing - _EPS))
    step = cross / count
    offsets = [cross_lo + (k + 0.5) * step for k in range(count)]
    a_start, a_end = along_lo - overshoot, along_hi + overshoot

    def point(along: float, across: float) -> tuple[float, float]:
        return (float(along), float(across)) if along_x else (float(across), float(along))

    def plan(reverse_stack: bool, reverse_first: bool) -> list[Lane]:
        stack = offsets[::-1] if reverse_stack else offsets
        lanes = []
        for index, across in enumerate(stack):
            backwards = (index % 2 == 1) != reverse_first
            a, b = (a_end, a_start) if backwards else (a_start, a_end)
            lanes.append(Lane(index, point(a, across), point(b, across)))
        return lanes

    options = [plan(rs, rf) for rs in (False, True) for rf in (False, True)]
    if start_near is None:
        return options[0]
    return min(options, key=lambda lanes: math.dist(lanes[0].start, start_near))


def lanes_length(lanes: Sequence[Lane]) -> float:
    """Rough path length (m) of flying ``lanes`` in order: the lanes plus a
    straight hop from each lane's end to the next one's start (one spacing
    for boustrophedon lanes). It ignores the shape of the turn, so it is a
    lower bound, good enough for time estimates."""
    total = sum(lane.length for lane in lanes)
    total += sum(math.dist(a.end, b.start) for a, b in zip(lanes, lanes[1:]))
    return total


# --- convex polygons, sensor footprints, alternate lanes, splitting ----------
#
# Lane direction for a polygon: the direction of the polygon's minimum width
# (rotating calipers: the minimum is always reached with one edge flush, so
# the lanes run parallel to that edge). It gives the fewest lanes, hence the
# fewest turns; for a rectangle it is the long side, as ``survey_lanes``. Ties
# (a square, a regular polygon) go to the longer edge, then to the edge
# nearest east-west, then to the first edge in the given order.

# QGroundControl survey defaults (its Survey / CameraCalc settings).
QGC_SIDE_OVERLAP = 0.70          # fraction of the footprint shared by neighbour lanes
QGC_FRONT_OVERLAP = 0.70
QGC_DISTANCE_TO_SURFACE = 100.0  # m
QGC_TURNAROUND_FIXED_WING = 30.0  # m flown straight beyond the zone before turning
QGC_TURNAROUND_MULTIROTOR = 10.0


def spacing_from_footprint(altitude: float, hfov_deg: float,
                           side_overlap: float = QGC_SIDE_OVERLAP) -> float:
    """Lane spacing (m) for a downward camera: footprint width
    w = 2·alt·tan(hfov/2) across the track, spacing = w·(1 − side_overlap).

    ``altitude`` in m above the ground (flat ground assumed), ``hfov_deg``
    the horizontal field of view across the track in degrees (0..180),
    ``side_overlap`` in [0, 1). QGC's default overlap is 70 %.
    """
    if not (math.isfinite(altitude) and altitude > 0):
        raise ValueError(f"altitude must be finite and > 0, got {altitude!r}")
    if not (math.isfinite(hfov_deg) and 0.0 < hfov_deg < 180.0):
        raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg!r}")
    if not (math.isfinite(side_overlap) and 0.0 <= side_overlap < 1.0):
        raise ValueError(f"side_overlap must be in [0, 1), got {side_overlap!r}")
    width = 2.0 * altitude * math.tan(math.radians(hfov_deg) / 2.0)
    return width * (1.0 - side_overlap)


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convexity_problem(vertices: Sequence[tuple[float, float]]) -> str | None:
    """None if ``vertices`` (either winding) form a strictly convex simple
    polygon; otherwise what is wrong with it, in words."""
    n = len(vertices)
    if n < 3:
        return f"a polygon needs at least 3 vertices, got {n}"
    if not all(math.isfinite(c) for v in vertices for c in v):
        return "vertices must be finite"
    for i in range(n):
        if vertices[i] == vertices[(i + 1) % n]:
            return f"vertices {i + 1} and {(i + 1) % n + 1} are the same point"
    scale = max(max(abs(c) for v in vertices for c in v), 1.0)
    sign = 0
    turning = 0.0
    # Turns all one way add up to a multiple of 2 pi; each is under pi, so
    # with 3 or 4 vertices that is 2 pi: only 5 and more (a pentagram) can
    # wind twice, and only they need the sum (surveys are mostly rectangles).
    wind = n > 4
    for i in range(n):
        a, b, c = vertices[i - 1], vertices[i], vertices[(i + 1) % n]
        cr = _cross(a, b, c)
        if abs(cr) <= 1e-12 * scale * scale:
            return f"vertex {i + 1} is collinear with its neighbours (degenerate corner)"
        s = 1 if cr > 0 else -1
        if sign and s != sign:
            return f"the polygon is not convex (it turns the other way at vertex {i + 1})"
        sign = s
        if wind:
            h1 = math.atan2(b[1] - a[1], b[0] - a[0])
            h2 = math.atan2(c[1] - b[1], c[0] - b[0])
            turning += (h2 - h1 + math.pi) % (2 * math.pi) - math.pi
    if abs(turning) > 2 * math.pi + 1e-6:
        return "the polygon is not convex (its edges cross each other)"
    return None


def _sweep_frame(vertices: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], tuple[float, float]]:
    """(u, n): unit lane direction and unit cross direction for the
    minimum-width edge, with the tie rules above. u points east (or north
    when the edge is north-south) so results are stable."""
    n = len(vertices)
    best = None
    for i in range(n):
        a, b = vertices[i], vertices[(i + 1) % n]
        length = math.dist(a, b)
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        if ux < -1e-12 or (abs(ux) <= 1e-12 and uy < 0):
            ux, uy = -ux, -uy
        # the cross direction points east, or north for east-west lanes,
        # so lane 0 is the west (south) one, as in survey_lanes
        nx, ny = (uy, -ux) if uy > 1e-12 else (-uy, ux)
        cross = [v[0] * nx + v[1] * ny for v in vertices]
        width = max(cross) - min(cross)
        key = (round(width, 6), -round(length, 6), round(1 - abs(ux), 9), i)
        if best is None or key < best[0]:
            best = (key, (ux, uy), (nx, ny))
    assert best is not None
    return best[1], best[2]


def alternate_order(count: int, skip: int) -> list[int]:
    """An order to fly ``count`` neighbouring lanes (0..count-1) so that
    consecutive lanes are at least ``skip`` lanes apart, as short as can be
    found. ``skip`` <= 1 gives the plain order. For skip 2 and an odd count
    this is QGC's FlyAlternateTransects (0, 2, 4, …, then back …, 3, 1) when
    that is feasible; otherwise the lanes are flown in ``skip`` interleaved
    passes, or found by a short search. Small counts (≤ 9) are solved
    exactly. Such an order exists exactly when count >= 2·skip; with fewer
    lanes the one with the largest smallest gap is given (some turns then
    need a loop).

    The same count and skip always give the same order: found once (for 9
    lanes, up to 2^9 x 81 steps of search), then remembered.
    """
    return list(_alternate_order(count, skip))


@functools.lru_cache(maxsize=512)
def _alternate_order(count: int, skip: int) -> tuple[int, ...]:
    return tuple(_find_alternate_order(count, skip))


def _find_alternate_order(count: int, skip: int) -> list[int]:
    """The search behind alternate_order."""
    if count <= 0:
        return []
    if skip <= 1 or count == 1:
        return list(range(count))

    def gaps(order: list[int]) -> tuple[int, int]:
        diffs = [abs(a - b) for a, b in itertools.pairwise(order)]
        return (min(diffs), sum(diffs))

    candidates: list[list[int]] = [list(range(count))]
    groups = [list(range(r, count, skip)) for r in range(skip)]
    snake: list[int] = []
    for r, g in enumerate(groups):
        snake.extend(g if r % 2 == 0 else g[::-1])
    candidates.append(snake)
    candidates.append([i for g in groups for i in g])
    if count <= 9:
        exact = _exact_order(count, skip)
        if exact is not None:
            candidates.append(exact)
    elif min(gaps(snake)[0], gaps(candidates[-1])[0]) < skip:
        searched = _search_order(count, skip)
        if searched is not None:
            candidates.append(searched)

    def rank(order: list[int]) -> tuple[int, int]:
        smallest, total = gaps(order)
        return (0 if smallest >= skip else 1, -smallest if smallest < skip else 0) + (total,)  # type: ignore[return-value]

    return min(candidates, key=rank)


def _search_order(count: int, skip: int, budget: int = 50_000) -> list[int] | None:
    """A path over all lanes with every jump >= skip, by depth-first search
    taking the nearest allowed lane first (short transits); None if the
    budget of steps runs out first."""
    steps = 0
    for first in range(count):
        order, used = [first], {first}
        choices = [iter(sorted((j for j in range(count) if abs(j - first) >= skip),
                               key=lambda j: (abs(j - first), j)))]
        while choices:
            steps += 1
            if steps > budget:
                return None
            if len(order) == count:
                return order
            nxt = next((j for j in choices[-1] if j not in used), None)
            if nxt is None:
                choices.pop()
                used.discard(order.pop())
                continue
            order.append(nxt)
            used.add(nxt)
            choices.append(iter(sorted((j for j in range(count)
                                        if j not in used and abs(j - nxt) >= skip),
                                       key=lambda j, n=nxt: (abs(j - n), j))))
    return None


def _exact_order(count: int, skip: int) -> list[int] | None:
    """Shortest Hamiltonian path over lanes with all jumps >= skip (DP over
    subsets), None if there is none."""
    full = (1 << count) - 1
    inf = float("inf")
    cost = [[inf] * count for _ in range(1 << count)]
    back: dict[tuple[int, int], int] = {}
    for i in range(count):
        cost[1 << i][i] = 0
    for mask in range(1 << count):
        for last in range(count):
            c = cost[mask][last]
            if c == inf:
                continue
            for nxt in range(count):
                if mask & (1 << nxt) or abs(nxt - last) < skip:
                    continue
                m2 = mask | (1 << nxt)
                c2 = c + abs(nxt - last)
                if c2 < cost[m2][nxt]:
                    cost[m2][nxt] = c2
                    back[(m2, nxt)] = last
    end = min(range(count), key=lambda i: (cost[full][i], i))
    if cost[full][end] == inf:
        return None
    order = [end]
    mask = full
    while len(order) < count:
        prev = back[(mask, order[-1])]
        mask &= ~(1 << order[-1])
        order.append(prev)
    order.reverse()
    if order[0] > order[-1]:  # prefer starting from the low side
        order.reverse()
    return order


def polygon_lanes(
    vertices: Sequence[tuple[float, float]],
    spacing: float,
    overshoot: float,
    start_near: tuple[float, float] | None = None,
    turn_radius: float = 0.0,
    alternate: bool | None = None,
) -> list[Lane]:
    """Lanes covering the convex polygon ``vertices`` (either winding).

    Lanes run parallel to the minimum-width edge (see the note above);
    n = ceil(width / spacing) lanes, evenly spread with the outer ones half a
    step inside, exactly as ``survey_lanes`` (which it reproduces on a
    rectangle). Each lane spans the polygon over its whole strip (± half a
    step), so slanted edges are covered too, and is extended ``overshoot``
    metres beyond both ends: a fixed wing passes ``overshoot`` ≈ its turn
    radius (or QGC's 30 m turnaround) to turn outside the zone; a multirotor,
    which turns in place, passes 0.

    Consecutive lanes are flown in opposite directions. ``alternate``: None
    (auto) flies alternate lanes when ``turn_radius`` > 0 and the lane step
    is less than 2·turn_radius, so that every U-turn joins lanes at least
    2R apart (``alternate_order``); True forces that ordering (needs
    turn_radius > 0 to mean anything), False forbids it. Of the four
    starts (either end of the order, either direction) the one whose first
    point is nearest ``start_near`` is chosen; without it, low lane first,
    flown forward (east, or north for a north-south lane).
    """
    _check_lane_arguments(spacing, overshoot, turn_radius, start_near)
    return SweepZone.of(vertices).lay(spacing, overshoot, start_near, turn_radius, alternate)


def _check_lane_arguments(spacing: float, overshoot: float, turn_radius: float,
                          start_near: tuple[float, float] | None) -> None:
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be finite and > 0, got {spacing!r}")
    if not (math.isfinite(overshoot) and overshoot >= 0):
        raise ValueError(f"overshoot must be finite and >= 0, got {overshoot!r}")
    if not (math.isfinite(turn_radius) and turn_radius >= 0):
        raise ValueError(f"turn_radius must be finite and >= 0, got {turn_radius!r}")
    if start_near is not None and not all(math.isfinite(c) for c in start_near):
        raise ValueError("start_near must be finite")


def centroid(vertices: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """The mean of the vertices: a zone's representative point."""
    n = len(vertices)
    return (sum(p[0] for p in vertices) / n, sum(p[1] for p in vertices) / n)


@dataclass(frozen=True)
class SweepZone:
    """A convex zone checked once, in the frame its lanes run in (the
    minimum-width edge's direction, see the note above). A mission's zones
    are fixed, so each is checked and framed when the mission is made
    (Mission.sweep_zone); a decision then only lays lanes from it."""

    vertices: tuple[tuple[float, float], ...]
    u: tuple[float, float]              # unit lane direction
    n: tuple[float, float]              # unit cross direction
    local: tuple[tuple[float, float], ...]   # each vertex as (along, cross)
    cross_lo: float
    width: float                        # across the lanes
    # a rectangle square to its lanes (a file's corner1/corner2 zone): every
    # lane spans it whole, from `along` to `along_end`
    rectangle: bool = False
    along: float = 0.0
    along_end: float = 0.0
    centre: tuple[float, float] = (0.0, 0.0)    # of the vertices (centroid)

    @classmethod
    def of(cls, vertices: Sequence[tuple[float, float]]) -> "SweepZone":
        """ValueError, saying what is wrong, unless ``vertices`` (either
        winding) form a strictly convex polygon."""
        pts = tuple((float(x), float(y)) for x, y in vertices)
        problem = convexity_problem(pts)
        if problem is not None:
            raise ValueError(problem)
        (ux, uy), (nx, ny) = _sweep_frame(pts)
        local = tuple((x * ux + y * uy, x * nx + y * ny) for x, y in pts)
        cross_lo, cross_hi = min(c for _, c in local), max(c for _, c in local)
        along, along_end = min(a for a, _ in local), max(a for a, _ in local)
        corners = {(a, c) for a in (along, along_end) for c in (cross_lo, cross_hi)}
        return cls(pts, (ux, uy), (nx, ny), local, cross_lo, cross_hi - cross_lo,
                   len(pts) == 4 and set(local) == corners, along, along_end, centroid(pts))

    def lanes(self, spacing: float, overshoot: float, start_near: tuple[float, float] | None = None,
              turn_radius: float = 0.0, alternate: bool | None = None) -> list[Lane]:
        """polygon_lanes over this zone."""
        _check_lane_arguments(spacing, overshoot, turn_radius, start_near)
        return self.lay(spacing, overshoot, start_near, turn_radius, alternate)

    def _rows(self, count: int, step: float, overshoot: float) -> list[tuple[float, float, float]]:
        """(cross, along start, along end) of each of ``count`` lanes ``step``
        apart: the zone's along-track extent over the lane's strip (its
        vertices in the strip, and where its edges cross the strip's two
        sides; a side shared by two strips is crossed once), ``overshoot``
        beyond both ends."""
        local, lo = self.local, self.cross_lo
        if self.rectangle:
            return [(lo + (k + 0.5) * step, self.along - overshoot, self.along_end + overshoot)
                    for k in range(count)]
        n = len(local)
        sides = [lo + j * step for j in range(count + 1)]
        rows = []
        # where the edges cross each side, once per side
        crossings: list[list[float]] = [[] for _ in sides]
        for i in range(n):
            (a0, c0), (a1, c1) = local[i], local[(i + 1) % n]
            if c0 == c1:
                continue
            for j, c in enumerate(sides):
                t = (c - c0) / (c1 - c0)
                if 0.0 <= t <= 1.0:
                    crossings[j].append(a0 + t * (a1 - a0))
        for k in range(count):
            below, above = sides[k] - 1e-9, sides[k + 1] + 1e-9
            values = crossings[k] + crossings[k + 1] + [a for a, c in local if below <= c <= above]
            rows.append((lo + (k + 0.5) * step, min(values) - overshoot, max(values) + overshoot))
        return rows

    def lay(self, spacing: float, overshoot: float, start_near: tuple[float, float] | None,
            turn_radius: float, alternate: bool | None) -> list[Lane]:
        """lanes() with its arguments already checked."""
        (ux, uy), (nx, ny), local = self.u, self.n, self.local
        cross_lo, cross = self.cross_lo, self.width
        count = max(1, math.ceil(cross / spacing - _EPS))
        step = cross / count
        rows = self._rows(count, step, overshoot)

        skip = 1
        if alternate is None:
            alternate = turn_radius > 0 and step < 2 * turn_radius - 1e-9
        if alternate and turn_radius > 0:
            skip = max(1, math.ceil(2 * turn_radius / step - _EPS))
        order = alternate_order(count, skip) if alternate else list(range(count))

        def point(along: float, across: float) -> tuple[float, float]:
            # to 1e-9 m, so an axis-aligned zone's lanes are its round numbers
            # (round(v * 1e9) / 1e9: round(v, 9) within an ulp, at half its cost)
            x = along * ux + across * nx
            y = along * uy + across * ny
            return (round(x * 1e9) / 1e9 + 0.0, round(y * 1e9) / 1e9 + 0.0)

        ends = [(point(a0, c), point(a1, c)) for c, a0, a1 in rows]   # each row's two ends, once
        reverse_order = reverse_first = False
        if start_near is not None:
            # Only the first point decides between the four starts (the
            # first of equals: low lane first, flown forward)
            best = math.inf
            for ro in (False, True):
                first = ends[order[-1] if ro else order[0]]
                for rf in (False, True):
                    d = math.dist(first[rf], start_near)
                    if d < best:
                        best, reverse_order, reverse_first = d, ro, rf
        lanes = []
        for index, row in enumerate(order[::-1] if reverse_order else order):
            p0, p1 = ends[row]
            backwards = (index % 2 == 1) != reverse_first
            lanes.append(_lane(index, p1, p0) if backwards else _lane(index, p0, p1))
        return lanes


def _lane(index: int, start: tuple[float, float], end: tuple[float, float]) -> Lane:
    """Lane(index, start, end) without the frozen dataclass's __init__, which
    sets each field through object.__setattr__ (a sixth of laying a zone)."""
    lane = object.__new__(Lane)
    lane.__dict__.update(index=index, start=start, end=end)
    return lane


def rectangle_vertices(corner1: tuple[float, float],
                       corner2: tuple[float, float]) -> list[tuple[float, float]]:
    """The four corners (counter-clockwise from south-west) of the
    axis-aligned rectangle with opposite corners ``corner1``, ``corner2``."""
    x_lo, x_hi = sorted((float(corner1[0]), float(corner2[0])))
    y_lo, y_hi = sorted((float(corner1[1]), float(corner2[1])))
    return [(x_lo, y_lo), (x_hi, y_lo), (x_hi, y_hi), (x_lo, y_hi)]


def min_lane_gap(lanes: Sequence[Lane]) -> float:
    """Smallest distance between consecutive lanes' lines (m): each U-turn
    joins two lanes this far apart at least. inf for fewer than 2 lanes."""
    gaps = []
    for a, b in itertools.pairwise(lanes):
        dx, dy = a.end[0] - a.start[0], a.end[1] - a.start[1]
        norm = math.hypot(dx, dy)
        gaps.append(abs(_cross(a.start, a.end, b.start)) / norm if norm else math.dist(a.end, b.start))
    return min(gaps, default=math.inf)


def _reindex(lanes: Sequence[Lane]) -> list[Lane]:
    return [Lane(i, lane.start, lane.end) for i, lane in enumerate(lanes)]


def _reverse(lanes: Sequence[Lane]) -> list[Lane]:
    """The same lanes flown the other way round (last lane first, each lane
    flipped): still a valid boustrophedon."""
    return [Lane(i, lane.end, lane.start) for i, lane in enumerate(reversed(lanes))]


def split_lanes(lanes: Sequence[Lane], k: int) -> list[list[Lane]]:
    """Cut ``lanes`` (in flying order) into ``k`` contiguous groups whose
    path lengths (``lanes_length``, hops inside a group included) are as
    even as possible: the longest group is as short as it can be (exact DP).
    Each group is re-indexed from 0 (its own flying order). With fewer
    lanes than ``k``, only len(lanes) non-empty groups are returned.

    For a plain boustrophedon, contiguous groups are contiguous strips of
    the zone; for an alternate-lane order they interleave, so split a plain
    order and let each aircraft re-plan its strip if it needs alternation.
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k!r}")
    n = len(lanes)
    if n == 0:
        return []
    k = min(k, n)
    lengths = [lane.length for lane in lanes]
    hops = [math.dist(a.end, b.start) for a, b in itertools.pairwise(lanes)]
    prefix = [0.0]
    for length in lengths:
        prefix.append(prefix[-1] + length)
    hop_prefix = [0.0]
    for h in hops:
        hop_prefix.append(hop_prefix[-1] + h)

    def cost(i: int, j: int) -> float:  # lanes i..j-1
        return prefix[j] - prefix[i] + hop_prefix[j - 1] - hop_prefix[i]

    inf = math.inf
    best = [[inf] * (n + 1) for _ in range(k + 1)]
    cut = [[0] * (n + 1) for _ in range(k + 1)]
    best[0][0] = 0.0
    for g in range(1, k + 1):
        for j in range(g, n + 1):
            for i in range(g - 1, j):
                value = max(best[g - 1][i], cost(i, j))
                if value < best[g][j] - 1e-9:
                    best[g][j], cut[g][j] = value, i
    bounds = [n]
    for g in range(k, 0, -1):
        bounds.append(cut[g][bounds[-1]])
    bounds.reverse()
    return [_reindex(lanes[bounds[g]:bounds[g + 1]]) for g in range(k)]


def survey_time(lanes: Sequence[Lane], speed: float,
                start: tuple[float, float] | None = None) -> float:
    """Estimated seconds to fly ``lanes`` at ``speed`` m/s, from ``start``
    (a straight transit to the first lane) when given: (transit +
    ``lanes_length``) / speed. A lower bound, like ``lanes_length``."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be finite and > 0, got {speed!r}")
    if not lanes:
        return 0.0
    transit = math.dist(start, lanes[0].start) if start is not None else 0.0
    return (transit + lanes_length(lanes)) / speed


@dataclass(frozen=True)
class SplitPlan:
    """How a zone's lanes are shared: ``groups[i]`` is flown by aircraft
    ``aircraft[i]`` (an index into the ``starts``/``speeds`` given), oriented
    to start at the end nearer it; ``finish`` is the estimated time (s) the
    last one is done."""

    groups: tuple[tuple[Lane, ...], ...]
    aircraft: tuple[int, ...]
    finish: float


def plan_split(lanes: Sequence[Lane], starts: Sequence[tuple[float, float]],
               speeds: Sequence[float], k: int | None = None) -> SplitPlan:
    """Share ``lanes`` among ``k`` (default: all) of the aircraft standing at
    ``starts`` with cruise ``speeds``: split them with ``split_lanes``, then
    give groups to aircraft so that the last finishes earliest (every
    assignment tried for up to 7 aircraft, greedy beyond), each group flown
    from whichever end is nearer its aircraft. Time includes the transit
    from the aircraft's position. Pure."""
    if len(starts) != len(speeds) or not starts:
        raise ValueError("starts and speeds must be non-empty and of equal length")
    k = len(starts) if k is None else k
    if not 1 <= k <= len(starts):
        raise ValueError(f"k must be in 1..{len(starts)}, got {k!r}")
    groups = split_lanes(lanes, k)
    if not groups:
        return SplitPlan((), (), 0.0)

    def oriented(group: list[Lane], who: int) -> tuple[list[Lane], float]:
        forward, backward = group, _reverse(group)
        t1 = survey_time(forward, speeds[who], starts[who])
        t2 = survey_time(backward, speeds[who], starts[who])
        return (forward, t1) if t1 <= t2 else (backward, t2)

    n_ac = len(starts)
    best: tuple[float, tuple[int, ...]] | None = None
    if n_ac <= 7:
        for combo in itertools.permutations(range(n_ac), len(groups)):
            finish = max(oriented(g, who)[1] for g, who in zip(groups, combo))
            if best is None or finish < best[0] - 1e-9:
                best = (finish, combo)
    else:
        free = set(range(n_ac))
        chosen = []
        for g in sorted(range(len(groups)), key=lambda i: -lanes_length(groups[i])):
            who = min(free, key=lambda w: (oriented(groups[g], w)[1], w))
            free.discard(who)
            chosen.append((g, who))
        combo = tuple(who for _, who in sorted(chosen))
        best = (max(oriented(g, who)[1] for g, who in zip(groups, combo)), combo)
    assert best is not None
    finish, combo = best
    flown = tuple(tuple(oriented(g, who)[0]) for g, who in zip(groups, combo))
    return SplitPlan(flown, tuple(combo), finish)


def should_split(lanes: Sequence[Lane], starts: Sequence[tuple[float, float]],
                 speeds: Sequence[float], min_gain: float = 0.0) -> int:
    """How many of the aircraft at ``starts`` should share the zone: the
    smallest k whose ``plan_split`` finishes at least ``min_gain`` seconds
    sooner than every smaller k (k = 1: the best single aircraft). Returns 1
    when splitting does not pay (short zone, helpers far away)."""
    best_k, best_t = 1, plan_split(lanes, starts, speeds, 1).finish
    for k in range(2, min(len(starts), len(lanes)) + 1):
        t = plan_split(lanes, starts, speeds, k).finish
        if t < best_t - min_gain:
            best_k, best_t = k, t
    return best_k
