"""Survey lanes: expectations worked out by hand on the paper's zones."""

from __future__ import annotations

import itertools
import math

import pytest

from planner.coverage import (
    QGC_SIDE_OVERLAP,
    Lane,
    alternate_order,
    convexity_problem,
    lanes_length,
    min_lane_gap,
    plan_split,
    polygon_lanes,
    rectangle_vertices,
    should_split,
    spacing_from_footprint,
    split_lanes,
    survey_lanes,
    survey_time,
    turn_radius,
)


def test_turn_radius_known_values():
    # reference: "about 40 m at 15 m/s and 30° bank"; tan(30°) = 0.57735
    assert turn_radius(15.0, 30.0) == pytest.approx(225 / (9.80665 * 0.5773503), rel=1e-6)
    assert 39.5 < turn_radius(15.0, 30.0) < 40.0
    # tan(35°) = 0.7002075
    assert turn_radius(15.0) == pytest.approx(225 / (9.80665 * 0.7002075), rel=1e-6)
    assert turn_radius(0.0) == 0.0
    # twice the speed, four times the radius
    assert turn_radius(30.0) == pytest.approx(4 * turn_radius(15.0))


@pytest.mark.parametrize("speed,bank", [(-1, 35), (15, 0), (15, 90), (math.nan, 35), (15, -10)])
def test_turn_radius_rejects_nonsense(speed, bank):
    with pytest.raises(ValueError):
        turn_radius(speed, bank)


def test_paper_zone_s1_s2_default_start():
    # S1 (-320, 300), S2 (0, 700): 320 m wide, 400 m tall -> lanes run north-south,
    # ceil(320/80) = 4 lanes at x = -320 + 40, +120, +200, +280.
    lanes = survey_lanes((-320, 300), (0, 700), 80, 60)
    assert lanes == [
        Lane(0, (-280.0, 240.0), (-280.0, 760.0)),
        Lane(1, (-200.0, 760.0), (-200.0, 240.0)),
        Lane(2, (-120.0, 240.0), (-120.0, 760.0)),
        Lane(3, (-40.0, 760.0), (-40.0, 240.0)),
    ]


def test_corner_order_does_not_matter():
    assert survey_lanes((0, 700), (-320, 300), 80, 60) == survey_lanes((-320, 300), (0, 700), 80, 60)


def test_wide_zone_runs_east_west_with_even_spread():
    # 1000 m x 100 m, spacing 30: ceil(100/30) = 4 lanes, step 25, y = 12.5 .. 87.5
    lanes = survey_lanes((0, 0), (1000, 100), 30, 10)
    assert [lane.start[1] for lane in lanes] == [12.5, 37.5, 62.5, 87.5]
    assert lanes[0].start == (-10.0, 12.5) and lanes[0].end == (1010.0, 12.5)
    assert lanes[1].start == (1010.0, 37.5) and lanes[1].end == (-10.0, 37.5)


def test_lane_count_is_ceiling_without_float_noise():
    assert len(survey_lanes((0, 0), (1000, 300), 75, 0)) == 4    # exactly 4
    assert len(survey_lanes((0, 0), (1000, 301), 75, 0)) == 5    # just over
    assert len(survey_lanes((0, 0), (1000, 0.3), 0.1, 0)) == 3   # 0.3/0.1 in floats
    assert len(survey_lanes((0, 0), (1000, 50), 80, 0)) == 1     # narrower than spacing
    [lane] = survey_lanes((0, 0), (1000, 50), 80, 0)
    assert lane.start[1] == 25.0


def test_square_zone_lanes_run_east_west():
    lanes = survey_lanes((0, 0), (100, 100), 50, 0)
    assert all(l.start[1] == l.end[1] for l in lanes)


def test_start_near_picks_the_nearest_of_four_starts():
    c1, c2 = (-320, 300), (0, 700)
    # north-east of the zone: first lane is the east one, flown southwards
    ne = survey_lanes(c1, c2, 80, 60, start_near=(100, 900))
    assert ne[0].start == (-40.0, 760.0) and ne[0].end == (-40.0, 240.0)
    assert [l.start[0] for l in ne] == [-40.0, -120.0, -200.0, -280.0]
    # south-east: east lane flown northwards
    se = survey_lanes(c1, c2, 80, 60, start_near=(100, 100))
    assert se[0].start == (-40.0, 240.0) and se[0].end == (-40.0, 760.0)
    # north-west: west lane flown southwards
    nw = survey_lanes(c1, c2, 80, 60, start_near=(-500, 900))
    assert nw[0].start == (-280.0, 760.0)
    # red's standby STDBY1 (-200, 120) is south, nearer the west lane's south end
    red = survey_lanes(c1, c2, 80, 60, start_near=(-200, 120))
    assert red[0].start == (-280.0, 240.0)
    for lanes in (ne, se, nw, red):
        assert [l.index for l in lanes] == [0, 1, 2, 3]


def test_boustrophedon_alternates_and_overshoots():
    lanes = survey_lanes((0, 0), (300, 1000), 80, 45, start_near=(300, 1000))
    step = 300 / 4
    xs = sorted(l.start[0] for l in lanes)
    assert xs == pytest.approx([step / 2, 1.5 * step, 2.5 * step, 3.5 * step])
    for a, b in zip(lanes, lanes[1:]):
        # consecutive lanes are neighbours, flown in opposite directions,
        # and the next starts where the previous ended (same end of the zone)
        assert abs(a.start[0] - b.start[0]) == pytest.approx(step)
        assert (a.end[1] - a.start[1]) * (b.end[1] - b.start[1]) < 0
        assert a.end[1] == b.start[1]
    for lane in lanes:
        assert sorted((lane.start[1], lane.end[1])) == [-45.0, 1045.0]


def test_every_point_of_the_zone_is_within_half_spacing_of_a_lane():
    spacing = 70.0
    lanes = survey_lanes((10, -50), (510, 260), spacing, 20)
    ys = [l.start[1] for l in lanes]  # 500 x 310: lanes run east-west
    for i in range(101):
        y = -50 + 310 * i / 100
        assert min(abs(y - ly) for ly in ys) <= spacing / 2 + 1e-9


def test_lanes_length_by_hand():
    # 4 lanes of 400 + 2*60 m, plus 3 hops of 80 m
    lanes = survey_lanes((-320, 300), (0, 700), 80, 60)
    assert lanes_length(lanes) == pytest.approx(4 * 520 + 3 * 80)
    assert lanes_length([]) == 0.0
    assert lanes_length(lanes[:1]) == pytest.approx(520)


@pytest.mark.parametrize("c1,c2,spacing,overshoot", [
    ((0, 0), (0, 100), 10, 0),      # zero width
    ((0, 0), (100, 0), 10, 0),      # zero height
    ((0, 0), (100, 100), 0, 0),     # zero spacing
    ((0, 0), (100, 100), -5, 0),
    ((0, 0), (100, 100), 10, -1),
    ((0, math.nan), (100, 100), 10, 0),
    ((0, 0), (100, 100), math.inf, 0),
])
def test_survey_lanes_rejects_bad_input(c1, c2, spacing, overshoot):
    with pytest.raises(ValueError):
        survey_lanes(c1, c2, spacing, overshoot)


# --- convex polygons, footprints, alternate lanes, splitting -----------------


# Trapezoid: bottom 0..400 at y=0, top 100..300 at y=100. Its minimum width
# (100 m) is across the two parallel edges; the legs give 400/sqrt(2) = 283 m.
# The tie between bottom and top goes to the longer edge: lanes run east-west.
TRAPEZOID = [(0, 0), (400, 0), (300, 100), (100, 100)]


def _segment_distance(p, a, b):
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)))
    return math.dist(p, (ax + t * dx, ay + t * dy))


def _inside(p, poly):
    signs = set()
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        if abs(c) > 1e-9:
            signs.add(c > 0)
    return len(signs) <= 1


def test_trapezoid_lanes_by_hand():
    # 100 m / 25 m -> 4 lanes at y = 12.5 .. 87.5. Lane k's strip is
    # y in [25k, 25k + 25]; there the trapezoid spans x in [y, 400 - y], so
    # the strip's extent is [25k, 400 - 25k] (its lower edge is the widest).
    lanes = polygon_lanes(TRAPEZOID, 25, 0)
    assert lanes == [
        Lane(0, (0.0, 12.5), (400.0, 12.5)),
        Lane(1, (375.0, 37.5), (25.0, 37.5)),
        Lane(2, (50.0, 62.5), (350.0, 62.5)),
        Lane(3, (325.0, 87.5), (75.0, 87.5)),
    ]
    # the winding and the first vertex do not matter
    assert polygon_lanes(TRAPEZOID[::-1], 25, 0) == lanes
    assert polygon_lanes(TRAPEZOID[2:] + TRAPEZOID[:2], 25, 0) == lanes


def test_fixed_wing_lanes_overshoot_both_ends():
    lanes = polygon_lanes(TRAPEZOID, 25, 30, turn_radius=10)  # 25 >= 2*10: no alternation
    assert [l.index for l in lanes] == [0, 1, 2, 3]
    assert lanes[0] == Lane(0, (-30.0, 12.5), (430.0, 12.5))
    assert lanes[3] == Lane(3, (355.0, 87.5), (45.0, 87.5))


def test_multirotor_lanes_stop_at_the_boundary_and_never_alternate():
    lanes = polygon_lanes(TRAPEZOID, 5, 0, turn_radius=0.0)
    assert len(lanes) == 20
    ys = [l.start[1] for l in lanes]
    assert ys == sorted(ys)  # neighbours in order: turn in place, no skipping
    assert min_lane_gap(lanes) == pytest.approx(5.0)
    for lane in lanes:
        y = lane.start[1]
        lo = y - 2.5  # the strip's widest (lower) edge
        assert sorted((lane.start[0], lane.end[0])) == pytest.approx([lo, 400 - lo])


def test_polygon_lanes_reproduce_survey_lanes_on_rectangles():
    cases = [((-320, 300), (0, 700), 80, 60, None), ((0, 0), (1000, 100), 30, 10, None),
             ((0, 0), (100, 100), 50, 0, None), ((-320, 300), (0, 700), 80, 60, (100, 900)),
             ((-320, 300), (0, 700), 80, 60, (-200, 120)), ((10, -50), (510, 260), 70, 20, (600, 0))]
    for c1, c2, spacing, overshoot, near in cases:
        expected = survey_lanes(c1, c2, spacing, overshoot, start_near=near)
        got = polygon_lanes(rectangle_vertices(c1, c2), spacing, overshoot, start_near=near)
        assert [(l.index, l.start, l.end) for l in got] == [
            (l.index, pytest.approx(l.start), pytest.approx(l.end)) for l in expected]


def test_alternate_lanes_keep_every_u_turn_2r_wide():
    # 1000 x 300 m, spacing 50: 6 lanes at y = 25, 75, ... 275; R = 40 m so
    # 2R = 80 > 50: every other lane, consecutive lanes >= 2 steps apart.
    rect = rectangle_vertices((0, 0), (1000, 300))
    lanes = polygon_lanes(rect, 50, 40, turn_radius=40)
    ys = [l.start[1] for l in lanes]
    assert sorted(ys) == [25, 75, 125, 175, 225, 275]
    assert ys == [25, 125, 225, 75, 175, 275]
    assert min_lane_gap(lanes) >= 80
    for a, b in itertools.pairwise(lanes):  # still alternating directions, turning at the same end
        assert (a.end[0] - a.start[0]) * (b.end[0] - b.start[0]) < 0
        assert a.end[0] == b.start[0]
    # R = 60: 2R = 120 needs 3 steps between consecutive lanes
    wide = polygon_lanes(rect, 50, 60, turn_radius=60)
    assert min_lane_gap(wide) >= 120
    assert sorted(l.start[1] for l in wide) == sorted(ys)
    # forced off, or spacing already >= 2R: neighbours in order
    plain = polygon_lanes(rect, 50, 40, turn_radius=40, alternate=False)
    assert [l.start[1] for l in plain] == [25, 75, 125, 175, 225, 275]
    assert [l.start[1] for l in polygon_lanes(rect, 50, 20, turn_radius=25)] == [
        25, 75, 125, 175, 225, 275]


@pytest.mark.parametrize("count", range(1, 41))
@pytest.mark.parametrize("skip", [1, 2, 3, 4])
def test_alternate_order_is_a_permutation_with_wide_jumps(count, skip):
    order = alternate_order(count, skip)
    assert sorted(order) == list(range(count))
    jumps = [abs(a - b) for a, b in itertools.pairwise(order)]
    # possible exactly when count >= 2*skip (else the middle lane has no
    # partner far enough on either side)
    if count >= 2 * skip or skip == 1:
        assert all(j >= skip for j in jumps), order
    else:
        assert count == 1 or min(jumps) < skip


def test_alternate_order_small_cases():
    assert alternate_order(5, 2) == [0, 2, 4, 1, 3]
    assert alternate_order(4, 2) in ([1, 3, 0, 2], [2, 0, 3, 1])
    assert alternate_order(3, 2) == [0, 1, 2]  # impossible: plain order


def test_start_near_on_a_polygon():
    lanes = polygon_lanes(TRAPEZOID, 25, 0, start_near=(400, 120))
    assert lanes[0].start == (325.0, 87.5) and lanes[0].end == (75.0, 87.5)
    assert [l.index for l in lanes] == [0, 1, 2, 3]


@pytest.mark.parametrize("poly", [
    [(0, 0), (400, 0), (300, 100), (100, 100)],
    [(0, -100), (100, 0), (0, 100), (-100, 0)],                 # diamond
    [(10, 5), (200, 40), (260, 200), (90, 310), (-40, 150)],    # pentagon
    [(0, 0), (300, 10), (20, 90)],                              # thin triangle
])
def test_every_point_of_a_polygon_is_within_half_a_step_of_a_lane(poly):
    spacing = 30.0
    lanes = polygon_lanes(poly, spacing, 0)
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    for i in range(41):
        for j in range(41):
            p = (min(xs) + (max(xs) - min(xs)) * i / 40, min(ys) + (max(ys) - min(ys)) * j / 40)
            if _inside(p, poly):
                assert min(_segment_distance(p, l.start, l.end) for l in lanes) <= spacing / 2 + 1e-6


def test_lanes_follow_the_minimum_width_edge():
    # a long thin parallelogram leaning north-east: lanes parallel to its long edges
    para = [(0, 0), (300, 300), (330, 300), (30, 0)]
    lanes = polygon_lanes(para, 10, 0)
    for lane in lanes:
        dx, dy = lane.end[0] - lane.start[0], lane.end[1] - lane.start[1]
        assert abs(abs(dx) - abs(dy)) < 1e-6
    assert len(lanes) == math.ceil(30 / math.sqrt(2) / 10)  # width 21.2 m -> 3 lanes


def test_convexity_checks():
    assert convexity_problem(TRAPEZOID) is None
    assert convexity_problem(TRAPEZOID[::-1]) is None
    assert "at least 3" in convexity_problem([(0, 0), (1, 1)])
    assert "not convex" in convexity_problem([(0, 0), (100, 0), (50, 20), (50, 100)])
    assert "collinear" in convexity_problem([(0, 0), (50, 0), (100, 0), (50, 50)])
    assert "same point" in convexity_problem([(0, 0), (0, 0), (100, 0), (50, 50)])
    star = [(math.cos(math.radians(90 + 144 * k)), math.sin(math.radians(90 + 144 * k))) for k in range(5)]
    assert "cross" in convexity_problem(star)
    with pytest.raises(ValueError, match="not convex"):
        polygon_lanes([(0, 0), (100, 0), (50, 20), (50, 100)], 10, 0)
    with pytest.raises(ValueError):
        polygon_lanes(TRAPEZOID, 0, 0)
    with pytest.raises(ValueError):
        polygon_lanes(TRAPEZOID, 10, 0, turn_radius=-1)


def test_spacing_from_footprint_formula():
    # hfov 90 deg: footprint 2*alt; 50 % overlap keeps half
    assert spacing_from_footprint(100, 90, 0.5) == pytest.approx(100.0)
    # QGC default overlap 70 %: 2*100*tan(30 deg)*0.3 = 34.64 m
    assert QGC_SIDE_OVERLAP == 0.7
    assert spacing_from_footprint(100, 60) == pytest.approx(200 * math.tan(math.radians(30)) * 0.3)
    assert spacing_from_footprint(50, 60, 0.0) == pytest.approx(100 * math.tan(math.radians(30)))
    for bad in [(0, 60, 0.5), (100, 0, 0.5), (100, 180, 0.5), (100, 60, 1.0), (100, 60, -0.1),
                (math.nan, 60, 0.5)]:
        with pytest.raises(ValueError):
            spacing_from_footprint(*bad)


def test_split_lanes_balances_path_lengths():
    lanes = [Lane(0, (0, 0), (100, 0)), Lane(1, (100, 10), (0, 10)),
             Lane(2, (0, 20), (100, 20)), Lane(3, (100, 30), (-200, 30))]
    # [0,1,2] | [3]: 100+10+100+10+100 = 320 vs 300; [0,1] | [2,3]: 210 vs 410
    first, second = split_lanes(lanes, 2)
    assert [l.start for l in first] == [(0, 0), (100, 10), (0, 20)]
    assert second == [Lane(0, (100, 30), (-200, 30))]  # re-indexed from 0
    assert [l.index for l in first] == [0, 1, 2]
    assert split_lanes(lanes, 1) == [lanes]
    assert len(split_lanes(lanes, 9)) == 4
    assert split_lanes([], 3) == []
    # equal lanes split evenly
    even = survey_lanes((0, 0), (1000, 400), 50, 0)
    groups = split_lanes(even, 4)
    assert [len(g) for g in groups] == [2, 2, 2, 2]
    with pytest.raises(ValueError):
        split_lanes(lanes, 0)


def test_survey_time_and_should_split():
    lanes = survey_lanes((0, 0), (2000, 400), 50, 0)  # 8 lanes of 2000 m + 7 hops of 50 m
    assert survey_time(lanes, 20.0) == pytest.approx((8 * 2000 + 7 * 50) / 20)
    assert survey_time(lanes, 10.0, start=(0, -75)) == pytest.approx((100 + 16350) / 10)
    # two aircraft, one at each side: sharing halves the work
    starts, speeds = [(0, -100), (0, 500)], [20.0, 20.0]
    single = plan_split(lanes, starts, speeds, 1)
    double = plan_split(lanes, starts, speeds, 2)
    assert double.finish < single.finish * 0.6
    assert sorted(double.aircraft) == [0, 1]
    # each group starts at the end nearer its aircraft
    for group, who in zip(double.groups, double.aircraft):
        assert math.dist(group[0].start, starts[who]) <= math.dist(group[-1].end, starts[who])
    assert should_split(lanes, starts, speeds) == 2
    # a small zone and a helper 20 km away: not worth it
    small = survey_lanes((0, 0), (200, 100), 50, 0)
    assert should_split(small, [(0, -100), (20000, 0)], [20.0, 20.0]) == 1
    # a gain threshold larger than the saving keeps one aircraft
    saving = single.finish - double.finish
    assert should_split(lanes, starts, speeds, min_gain=saving + 1) == 1
