"""The TCAS core: detection, complementary senses, release (no sockets)."""
from __future__ import annotations

from planner.mission.model import TcasSettings
from planner.tcas import Tcas, Track

S = TcasSettings()


def track(sysid, x, y, z, vx=0.0, vy=0.0, vz=0.0, age=0.1, planned=80.0):
    return Track(sysid, (x, y, z), (vx, vy, vz), age, planned)


def head_on(range_m: float, dz: float = 0.0, ids=(1, 2)):
    a, b = ids
    return [track(a, -range_m / 2, 0, 80, vx=15), track(b, range_m / 2, 0, 80 + dz, vx=-15)]


def test_far_apart_no_advisory():
    d = Tcas(S).step(0.0, head_on(1000))   # tau 33 s
    assert d.advisories == {} and d.new_ra == []


def test_head_on_co_altitude_gives_complementary_senses_lower_sysid_descends():
    d = Tcas(S).step(0.0, head_on(120))    # closing 30 m/s: tau about 4 s < 5 s
    assert set(d.advisories) == {1, 2}
    assert d.advisories[1].sense == -1 and d.advisories[2].sense == +1
    assert d.advisories[2].target_altitude >= 80 + S.alim
    assert d.advisories[1].target_altitude <= 80 - S.alim


def test_higher_aircraft_climbs():
    d = Tcas(S).step(0.0, head_on(120, dz=-10.0, ids=(1, 2)))   # 2 is 10 m lower than 1
    assert d.advisories[1].sense == +1 and d.advisories[2].sense == -1


def test_traffic_advisory_before_resolution():
    d = Tcas(S).step(0.0, head_on(240))   # tau about 8 s: TA only
    assert d.new_ta and not d.advisories


def test_diverging_pair_gets_no_advisory_and_ra_clears_when_diverging():
    t = Tcas(S)
    t.step(0.0, head_on(120))
    assert t.in_resolution(1)
    apart = [track(1, 60, 0, 70, vx=15), track(2, -60, 0, 95, vx=-15)]   # passed each other
    d = t.step(0.5, apart)
    assert d.advisories == {} and sorted(d.returning) == [1, 2] and d.cleared == [(1, 2)]
    assert not t.in_resolution(1)


def test_no_sense_reversal_while_resolving():
    t = Tcas(S)
    first = t.step(0.0, head_on(120))
    # Next cycle the descender is momentarily higher (noise): senses must hold.
    flipped = [track(1, -50, 0, 84, vx=15), track(2, 50, 0, 82, vx=-15)]
    second = t.step(0.5, flipped)
    assert {k: v.sense for k, v in second.advisories.items()} == {
        k: v.sense for k, v in first.advisories.items()}


def test_one_aircraft_against_two_never_both_same_sense_per_pair():
    # 2 sits between 1 (west) and 3 (east), all co-altitude, both closing on it.
    tr = [track(1, -70, 0, 80, vx=15), track(2, 0, 0, 80), track(3, 70, 0, 80, vx=-15)]
    d = Tcas(S).step(0.0, tr)
    senses = {k: v.sense for k, v in d.advisories.items()}
    assert set(senses) == {1, 2, 3}
    for a, b in ((1, 2), (2, 3), (1, 3)):   # never both climbing or both descending
        assert senses[a] * senses[b] <= 0 and (senses[a], senses[b]) != (0, 0)


def test_stale_tracks_are_not_trusted():
    tr = head_on(120)
    tr[1] = Track(2, tr[1].position, tr[1].velocity, S.max_age + 1, 80.0)
    d = Tcas(S).step(0.0, tr)
    assert d.stale == [2] and d.advisories == {}


def test_targets_respect_floor_and_ceiling():
    low = TcasSettings(min_altitude=70.0, max_altitude=90.0)
    d = Tcas(low).step(0.0, head_on(120))
    assert d.advisories[1].target_altitude >= 70.0
    assert d.advisories[2].target_altitude <= 90.0
