"""Survey lanes: expectations worked out by hand on the paper's zones."""

from __future__ import annotations

import math

import pytest

from planner.coverage import Lane, lanes_length, survey_lanes, turn_radius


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
