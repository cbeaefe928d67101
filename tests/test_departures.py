"""The departure rule (planner.departures), pure: departures kept apart by
their paths, not only by where the others are now."""
from __future__ import annotations

import math

import pytest

from planner.departures import (Airspace, Traffic, climb_out_length, conflicts, departure,
                                path_distance)

RADIUS, ALIM = 30.0, 15.0     # 3 x DMOD, ALIM: the defaults


def copter(where, standby, standby_alt, alt=0.0, climbing=True):
    return departure(where, alt, standby, standby_alt, climb_to=40.0 if climbing else None)


def test_seed_100168_two_copters_30m_apart_whose_legs_cross_conflict():
    """Parked exactly 3 x DMOD apart, each on its way over the other's spot
    (standby points 30 m and 38 m high: less than ALIM apart)."""
    a = copter((0.0, 0.0), (125.0, 37.0), 30.0)
    b = copter((30.0, 0.0), (-125.0, -37.0), 38.0)
    assert conflicts(b, [Traffic("a", a, reserved=True)], RADIUS, ALIM) == ["a"]
    # and still once the first is on its leg at 38 m, 20 m out
    a_leg = copter((19.0, 6.0), (125.0, 37.0), 30.0, alt=38.0, climbing=False)
    assert conflicts(b, [Traffic("a", a_leg, reserved=True)], RADIUS, ALIM) == ["a"]


def test_columns_exactly_radius_apart_with_legs_apart_are_clear():
    """The radius is inclusive: two climbs 30 m apart whose legs part ways."""
    a = copter((0.0, 0.0), (-125.0, 37.0), 30.0)
    b = copter((30.0, 0.0), (155.0, 37.0), 38.0)
    assert path_distance(a[0].path, b[0].path) == pytest.approx(30.0)
    assert conflicts(b, [Traffic("a", a, reserved=True)], RADIUS, ALIM) == []
    b_near = copter((29.9, 0.0), (155.0, 37.0), 38.0)
    assert conflicts(b_near, [Traffic("a", a, reserved=True)], RADIUS, ALIM) == ["a"]


def test_once_the_other_has_passed_only_its_remaining_path_counts():
    a_done = copter((125.0, 37.0), (125.0, 37.0), 30.0, alt=30.0, climbing=False)
    b = copter((30.0, 0.0), (-125.0, -37.0), 38.0)
    assert conflicts(b, [Traffic("a", a_done, reserved=True)], RADIUS, ALIM) == []


def test_bands_alim_apart_are_clear_even_over_each_other():
    """A leg at 80-95 m over a leg at 40-60 m: ALIM (15) or more apart."""
    high = departure((0.0, 0.0), 80.0, (300.0, 0.0), 95.0, climb_to=None)
    low = departure((0.0, 10.0), 40.0, (300.0, 10.0), 60.0, climb_to=None)
    assert conflicts(low, [Traffic("high", high, reserved=True)], RADIUS, ALIM) == []
    lower_gap = departure((0.0, 10.0), 40.0, (300.0, 10.0), 66.0, climb_to=None)
    assert conflicts(lower_gap, [Traffic("high", high, reserved=True)], RADIUS, ALIM) == ["high"]


def test_ordinary_traffic_counts_against_the_climb_only():
    """A copter hovering at 30 m over the spot: the climb (deaf) would go
    through it. The same copter over the leg, after the climb, is an
    en-route encounter, TCAS's; at 80 m it is clear of the climb."""
    mine = copter((0.0, 0.0), (200.0, 0.0), 38.0)
    over_spot = Traffic("h", (Airspace(((5.0, 0.0),), 30.0, 30.0),), reserved=False)
    over_leg = Traffic("h", (Airspace(((100.0, 0.0),), 38.0, 38.0),), reserved=False)
    high = Traffic("h", (Airspace(((0.0, 0.0),), 80.0, 80.0),), reserved=False)
    assert conflicts(mine, [over_spot], RADIUS, ALIM) == ["h"]
    assert conflicts(mine, [over_leg], RADIUS, ALIM) == []
    assert conflicts(mine, [high], RADIUS, ALIM) == []
    assert conflicts(mine, [Traffic("h", over_leg.airspace, reserved=True)], RADIUS, ALIM) == ["h"]


def test_a_planes_climb_out_runs_straight_ahead_then_turns():
    """Parked facing north: the climb-out ends ahead of it, and its turn
    towards a standby point behind it can take it up to two turn radii aside."""
    length = climb_out_length(40.0, 15.0, 5.0, on_ground=True)
    assert length == pytest.approx(120.0 + 50.0)
    plane = departure((0.0, 0.0), 0.0, (0.0, -300.0), 80.0, climb_to=40.0, climb_out=length,
                      course=0.0, turn=33.0, circle=60.0)
    climb = plane[0]
    assert climb.deaf and climb.path == ((0.0, 0.0), pytest.approx((0.0, 170.0)))
    # a copter parked 60 m east of the climb-out's end: clear of the line, not of the turn
    beside_end = copter((60.0, 170.0), (60.0, 170.0), 30.0)
    assert conflicts(beside_end, [Traffic("p", plane, reserved=True)], RADIUS, ALIM) == ["p"]
    # a standby point to the east: the turn is to the right, a turn radius aside
    east = departure((0.0, 0.0), 0.0, (300.0, 0.0), 80.0, climb_to=40.0, climb_out=length,
                     course=0.0, turn=33.0, circle=60.0)
    assert conflicts(beside_end, [Traffic("p", east, reserved=True)], RADIUS, ALIM) == ["p"]
    west_of_end = copter((-60.0, 170.0), (-60.0, 170.0), 30.0)
    assert conflicts(west_of_end, [Traffic("p", east, reserved=True)], RADIUS, ALIM) == []
    assert conflicts(west_of_end, [Traffic("p", plane, reserved=True)], RADIUS, ALIM) == ["p"]
    # straight ahead: no turn at all
    ahead = departure((0.0, 0.0), 0.0, (0.0, 600.0), 80.0, climb_to=40.0, climb_out=length,
                      course=0.0, turn=33.0)
    assert len(ahead) == 2
    far = copter((200.0, 100.0), (250.0, 100.0), 30.0)
    assert conflicts(far, [Traffic("p", plane, reserved=True)], RADIUS, ALIM) == []
    # heading unknown: anywhere within the climb-out's length
    blind = departure((0.0, 0.0), 0.0, (0.0, -300.0), 80.0, climb_to=40.0, climb_out=length,
                      course=None, turn=33.0)
    south = copter((0.0, -150.0), (40.0, -150.0), 30.0)
    assert conflicts(south, [Traffic("p", blind, reserved=True)], RADIUS, ALIM) == ["p"]


def test_two_planes_side_by_side_do_not_climb_out_together():
    """Seed 100104: planes parked 30 m apart climbing out at once; the first's
    turn at the end of its climb-out is within reach of the second's."""
    length = climb_out_length(40.0, 15.0, 5.0, on_ground=True)
    first = departure((0.0, 0.0), 0.0, (250.0, 0.0), 80.0, climb_to=40.0, climb_out=length,
                      course=0.0, turn=33.0, circle=60.0)
    second = departure((30.0, 0.0), 0.0, (-250.0, 0.0), 95.0, climb_to=40.0, climb_out=length,
                       course=0.0, turn=33.0, circle=60.0)
    assert conflicts(second, [Traffic("first", first, reserved=True)], RADIUS, ALIM) == ["first"]


def test_a_standby_circle_on_the_way_is_kept_clear_of_climbs_only():
    """Once there, a plane circling is traffic for TCAS: another's leg may
    cross its circle (an en-route encounter), another's climb may not."""
    plane = departure((0.0, 0.0), 70.0, (250.0, 0.0), 80.0, climb_to=None, circle=60.0)
    passing = departure((0.0, 80.0), 70.0, (400.0, 80.0), 75.0, climb_to=None)
    assert path_distance(plane[0].path, passing[0].path) == pytest.approx(80.0)
    assert conflicts(passing, [Traffic("p", plane, reserved=True)], RADIUS, ALIM) == []
    climbing = departure((250.0, 80.0), 0.0, (250.0, 80.0), 75.0, climb_to=70.0)
    assert conflicts(climbing, [Traffic("p", plane, reserved=True)], RADIUS, ALIM) == ["p"]


@pytest.mark.parametrize("p, q, d", [
    (((0, 0), (10, 0)), ((5, -5), (5, 5)), 0.0),           # crossing
    (((0, 0), (10, 0)), ((0, 3), (10, 3)), 3.0),           # parallel
    (((0, 0),), ((3, 4),), 5.0),                           # two points
    (((0, 0), (10, 0)), ((13, 4),), 5.0),                  # beyond an end
    (((0, 0), (0, 10)), ((0, 10), (5, 10)), 0.0),          # touching
])
def test_path_distance(p, q, d):
    assert path_distance(p, q) == pytest.approx(d)
    assert path_distance(q, p) == pytest.approx(d)
    assert math.isfinite(path_distance(p, q))
