"""Surveillance of a rectangle by parallel lanes (the paper's section V:
"dividing the zone as the parallel lines", circling outside the zone at
each turn). Pure geometry in local metres, x east, y north.

Lanes run along the rectangle's long side, which gives the fewest lanes and
so the fewest turns; they alternate direction (boustrophedon) and overshoot
both edges so a fixed wing makes its turn outside the zone and is straight
and level over all of it.
"""

from __future__ import annotations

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
