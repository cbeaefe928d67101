"""A mission's survey zones are checked and framed once (coverage.SweepZone,
Mission.sweep_zone), and lanes laid from them are polygon_lanes' lanes."""
from __future__ import annotations

import dataclasses
import math
import random

import pytest

from planner.coverage import SweepZone, polygon_lanes
from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission

from .support import ROOT


def _convex(rnd: random.Random) -> list[tuple[float, float]]:
    """A random convex polygon: points on an ellipse, in angle order."""
    n = rnd.randint(3, 8)
    angles = sorted(rnd.uniform(0, 6.283) for _ in range(n))
    a, b, cx, cy = rnd.uniform(50, 900), rnd.uniform(50, 900), rnd.uniform(-2e3, 2e3), rnd.uniform(-2e3, 2e3)
    return [(cx + a * math.cos(t), cy + b * math.sin(t)) for t in angles]


def test_lanes_from_a_sweep_zone_are_polygon_lanes():
    rnd = random.Random(7)
    tried = 0
    for _ in range(300):
        pts = _convex(rnd)
        try:
            zone = SweepZone.of(pts)
        except ValueError:
            continue        # nearly collinear corners: polygon_lanes refuses them too
        tried += 1
        spacing, radius = rnd.uniform(10, 200), rnd.choice([0.0, rnd.uniform(5, 80)])
        near = (rnd.uniform(-3e3, 3e3), rnd.uniform(-3e3, 3e3))
        for start in (None, near):
            assert zone.lanes(spacing, radius, start, radius) == polygon_lanes(
                pts, spacing, radius, start_near=start, turn_radius=radius)
    assert tried > 200


@pytest.mark.parametrize("pts, why", [
    ([(0, 0), (1, 0)], "at least 3 vertices"),
    ([(0, 0), (10, 0), (10, 10), (5, 2), (0, 10)], "not convex"),
    ([(0, 0), (10, 0), (20, 0)], "collinear"),
])
def test_a_bad_zone_is_refused_as_polygon_lanes_refuses_it(pts, why):
    with pytest.raises(ValueError, match=why):
        SweepZone.of(pts)
    with pytest.raises(ValueError, match=why):
        polygon_lanes(pts, 10.0, 0.0)


def test_lane_arguments_are_checked():
    zone = SweepZone.of([(0, 0), (100, 0), (100, 50), (0, 50)])
    for bad in ({"spacing": 0.0}, {"spacing": float("nan")}, {"overshoot": -1.0},
                {"turn_radius": float("inf")}, {"start_near": (float("nan"), 0.0)}):
        args = {"spacing": 10.0, "overshoot": 0.0, "start_near": None, "turn_radius": 0.0, **bad}
        with pytest.raises(ValueError):
            zone.lanes(**args)


def test_a_mission_frames_each_zone_once_and_a_changed_zone_anew():
    m = load_mission(ROOT / "missions" / "paper.xml")
    s = m.surveys[0]
    assert m.sweep_zone(s) is m.sweep_zone(s)          # made with the mission, not per call
    assert m.sweep_zone(s).vertices == m.zone(s)
    # a zone not in the file (a part of a shared zone, an edited copy) is framed from its own corners
    other = dataclasses.replace(s, corner1=m.surveys[1].corner1, corner2=m.surveys[1].corner2)
    assert m.sweep_zone(other) is not m.sweep_zone(s)
    assert m.sweep_zone(other).vertices == m.zone(other)


def test_to_int_many_is_to_int_of_each_point():
    o = GeoOrigin(43.46223, 1.27289, 185.0)
    rnd = random.Random(3)
    pts = [(rnd.uniform(-2e4, 2e4), rnd.uniform(-2e4, 2e4)) for _ in range(20000)]
    assert o.to_int_many(pts) == [o.to_int(x, y) for x, y in pts]


def test_a_rectangle_lays_as_the_general_polygon_does():
    """The rectangle's shortcut (every lane spans it whole) gives what the
    strip-by-strip extents give."""
    rnd = random.Random(9)
    for _ in range(300):
        x0, y0, w, h = (rnd.randint(-2000, 2000), rnd.randint(-2000, 2000),
                        rnd.randint(10, 1500), rnd.randint(10, 1500))
        zone = SweepZone.of([(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)])
        assert zone.rectangle
        general = dataclasses.replace(zone, rectangle=False)
        spacing, radius = rnd.uniform(5, 300), rnd.choice([0.0, rnd.uniform(5, 120)])
        near = (rnd.uniform(-4e3, 4e3), rnd.uniform(-4e3, 4e3))
        assert zone.lanes(spacing, radius, near, radius) == general.lanes(spacing, radius, near, radius)
    assert not SweepZone.of([(0, 0), (100, 0), (120, 50), (0, 50)]).rectangle      # a trapezoid
    assert not SweepZone.of([(0, 0), (100, 30), (70, 130), (-30, 100)]).rectangle  # slanted: the general way


def test_at_each_is_quick_at_each_point():
    from planner.link.wire import MAV, MissionItem
    points = [(434622300 + i, 12728900 - 7 * i) for i in range(20)]
    assert MissionItem.at_each(MAV.MAV_CMD_NAV_WAYPOINT, points, 80.0) == [
        MissionItem.quick(MAV.MAV_CMD_NAV_WAYPOINT, x=x, y=y, z=80.0) for x, y in points]
    assert MissionItem.at_each(MAV.MAV_CMD_NAV_WAYPOINT, points, 80.0)[0] == MissionItem(
        MAV.MAV_CMD_NAV_WAYPOINT, x=points[0][0], y=points[0][1], z=80.0)
