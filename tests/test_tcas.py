"""The TCAS core: detection, complementary senses, release (no sockets).

Besides single cycles, a small closed loop flies point aircraft that obey
their advisories (as the autopilots do, at a bounded vertical rate) so the
properties the issue asks for are checked over whole encounters: no loss of
separation, never both climbing or both descending, no reversal, one
resolution per encounter, back to the planned altitude afterwards."""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field

import pytest
from hypothesis import assume, example, given, settings, strategies as st

from planner.mission.model import TcasSettings
from planner.tcas import Tcas, Threat, Track

S = TcasSettings()


def track(sysid, x, y, z, vx=0.0, vy=0.0, vz=0.0, age=0.1, planned=80.0):
    return Track(sysid, (x, y, z), (vx, vy, vz), age, planned)


def head_on(range_m: float, dz: float = 0.0, ids=(1, 2), z: float = 80.0):
    a, b = ids
    return [track(a, -range_m / 2, 0, z, vx=15), track(b, range_m / 2, 0, z + dz, vx=-15)]


def senses(decision) -> dict[int, int]:
    return {k: v.sense for k, v in decision.advisories.items()}


# -- single cycles ------------------------------------------------------------------
def test_far_apart_no_advisory():
    d = Tcas(S).step(0.0, head_on(1000))   # tau 33 s
    assert d.advisories == {} and d.new_ra == [] and d.new_ta == []


def test_head_on_co_altitude_gives_complementary_senses_lower_sysid_descends():
    d = Tcas(S).step(0.0, head_on(120))    # closing 30 m/s: tau about 4 s < 5 s
    assert set(d.advisories) == {1, 2}
    assert d.advisories[1].sense == -1 and d.advisories[2].sense == +1
    assert d.advisories[2].target_altitude >= 80 + S.alim
    assert d.advisories[1].target_altitude <= 80 - S.alim


def test_tie_break_is_by_sysid_not_by_order_of_the_tracks():
    d = Tcas(S).step(0.0, list(reversed(head_on(120, ids=(7, 3)))))
    assert senses(d) == {3: -1, 7: +1}


def test_higher_aircraft_climbs():
    d = Tcas(S).step(0.0, head_on(120, dz=-10.0, ids=(1, 2)))   # 2 is 10 m lower than 1
    assert senses(d) == {1: +1, 2: -1}
    d = Tcas(S).step(0.0, head_on(120, dz=+2.0, ids=(1, 2)))    # 2 higher by 2 m: 2 climbs
    assert senses(d) == {1: -1, 2: +1}


def test_traffic_advisory_before_resolution_then_resolution():
    t = Tcas(S)
    d = t.step(0.0, head_on(240))   # tau about 8 s: TA only
    assert d.new_ta == [(1, 2, d.new_ta[0][2])] and not d.advisories
    assert t.pairs[(1, 2)].threat is Threat.TA
    d = t.step(0.5, head_on(120))
    assert d.new_ra and set(d.advisories) == {1, 2} and t.pairs[(1, 2)].threat is Threat.RA


def test_modified_tau_alerts_a_slow_closure_that_plain_tau_would_not():
    # 12 m apart closing at 1 m/s: range/rate = 12 s (> tau_ra), but the
    # modified tau (r^2 - DMOD^2) / (r rdot) = 3.7 s is within tau_ra.
    tr = [track(1, 0, 0, 80, vx=0.5), track(2, 12, 0, 80, vx=-0.5)]
    d = Tcas(S).step(0.0, tr)
    assert 12.0 / 1.0 > S.tau_ra
    assert set(d.advisories) == {1, 2}
    assert math.isclose(d.new_ra[0][2], (144 - S.dmod ** 2) / 12.0)


def test_vertical_threshold_and_time_to_co_altitude():
    # Head-on 40 m apart vertically: no alert (beyond zthr) ...
    assert Tcas(S).step(0.0, head_on(120, dz=40)).advisories == {}
    # ... unless one descends onto the other's altitude within tau_ra.
    tr = head_on(120, dz=40)
    tr[1] = track(2, 60, 0, 120, vx=-15, vz=-10)     # co-altitude in 4 s
    assert set(Tcas(S).step(0.0, tr).advisories) == {1, 2}
    # a tighter zthr in the mission file moves the threshold
    assert Tcas(TcasSettings(zthr=20)).step(0.0, head_on(120, dz=25)).advisories == {}
    assert Tcas(S).step(0.0, head_on(120, dz=25)).advisories != {}


def test_diverging_pair_gets_no_advisory_and_ra_clears_after_the_hysteresis():
    t = Tcas(S)
    t.step(0.0, head_on(120))
    assert t.in_resolution(1)
    apart = [track(1, 60, 0, 70, vx=15), track(2, -60, 0, 95, vx=-15)]   # passed each other
    d = t.step(0.5, apart)
    assert senses(d) == {1: -1, 2: +1} and d.returning == []   # one cycle is not enough
    d = t.step(1.0, apart)
    assert d.advisories == {} and sorted(d.returning) == [1, 2] and d.cleared == [(1, 2)]
    assert not t.in_resolution(1)
    assert Tcas(S).step(0.0, apart).advisories == {}


def hover(sysid, x, z, closing=0.0, vz=0.0, planned=80.0):
    """A multirotor stopped (PX4 LOITER, a reached position) at (x, 0, z),
    its velocity only the noise of its estimator: `closing` m/s toward 0."""
    return track(sysid, x, 0, z, vx=-closing if x > 0 else closing, vz=vz, planned=planned)


def test_a_hovering_pair_alim_apart_vertically_clears_and_does_not_start_again_on_its_way_back():
    t = Tcas(S)
    assert set(t.step(0.0, head_on(120)).advisories) == {1, 2}
    # both stopped 40 m apart, 1 descended to 62, 2 climbed to 98: still creeping
    # together at 0.05 m/s each (noise), so the pair never "diverges"
    stopped = [hover(1, -20, 62, 0.05), hover(2, 20, 98, 0.05)]
    d = t.step(0.5, stopped)
    assert set(d.advisories) == {1, 2} and d.cleared == []      # one cycle is not enough
    d = t.step(1.0, stopped)
    assert d.cleared == [(1, 2)] and d.returning == [1, 2] and d.advisories == {}
    # back toward the planned 80 m (1 climbs at 2 m/s, 2 descends at 1.5): no new RA
    z1, z2 = 62.0, 98.0
    for k in range(3, 40):
        z1, z2 = min(80.0, z1 + 2.0 * 0.5), max(80.0, z2 - 1.5 * 0.5)
        d = t.step(0.5 * k, [hover(1, -20, z1, 0.05, vz=2.0 if z1 < 80 else 0.0),
                             hover(2, 20, z2, 0.05, vz=-1.5 if z2 > 80 else 0.0)])
        assert d.new_ra == [] and d.advisories == {}, (k, z1, z2)
    assert z1 == z2 == 80.0


def test_a_stopped_pair_stays_in_resolution_while_it_is_not_clear():
    def held(tracks, cycles=8):
        t = Tcas(S)
        t.step(0.0, head_on(120))
        return [t.step(0.5 * k, tracks) for k in range(1, cycles + 1)]
    # not yet ALIM apart vertically
    assert all(d.cleared == [] and set(d.advisories) == {1, 2}
               for d in held([hover(1, -20, 74, 0.05), hover(2, 20, 86, 0.05)]))
    # ALIM apart but one still sinking toward the other
    assert all(d.cleared == [] for d in held([hover(1, -20, 64, 0.05), hover(2, 20, 96, 0.05, vz=-1.0)]))
    # one right above the other (within DMOD), less than 2 x ALIM apart: still
    # inside in Paparazzi's sense (2 x ALIM apart ends it: tests/test_tcas_clearing.py)
    assert all(d.cleared == [] for d in held([hover(1, -2, 67), hover(2, 2, 93)]))
    # ALIM apart but still closing fast horizontally (tau within tau_ta): not clear yet
    assert all(d.cleared == [] for d in held([hover(1, -60, 64, 8.0), hover(2, 60, 96, 8.0)], cycles=2))


def test_no_sense_reversal_while_resolving():
    t = Tcas(S)
    first = t.step(0.0, head_on(120))
    # Next cycle the descender is momentarily higher (noise): senses must hold.
    flipped = [track(1, -50, 0, 84, vx=15), track(2, 50, 0, 82, vx=-15)]
    second = t.step(0.5, flipped)
    assert senses(second) == senses(first)
    assert [a.target_altitude for a in second.advisories.values()] == [
        a.target_altitude for a in first.advisories.values()]


def test_one_aircraft_against_two_never_both_same_sense_per_pair():
    # 2 sits between 1 (west) and 3 (east), all co-altitude, both closing on it.
    tr = [track(1, -70, 0, 80, vx=15), track(2, 0, 0, 80), track(3, 70, 0, 80, vx=-15)]
    d = Tcas(S).step(0.0, tr)
    sn = senses(d)
    assert set(sn) == {1, 2, 3}
    for a, b in ((1, 2), (2, 3), (1, 3)):   # never both climbing or both descending
        assert sn[a] * sn[b] <= 0 and (sn[a], sn[b]) != (0, 0)


def test_stacked_three_the_middle_one_holds():
    # Three head-on at 70, 80, 90 m: top climbs, bottom descends, middle holds.
    tr = [track(1, -50, 0, 70, vx=15), track(2, 50, 0, 80, vx=-15), track(3, -50, 5, 90, vx=15)]
    tr.append(track(4, 50, 5, 80.2, vx=-15))
    d = Tcas(S).step(0.0, tr[:3])
    assert senses(d) == {1: -1, 2: 0, 3: +1}
    assert d.advisories[2].target_altitude == 80.0


def test_a_new_threat_above_a_climber_makes_it_hold_not_reverse():
    t = Tcas(S)
    t.step(0.0, [track(1, -60, 0, 80, vx=15), track(2, 60, 0, 70, vx=-15)])
    assert senses(t.step(0.5, [track(1, -52, 0, 81, vx=15), track(2, 52, 0, 69, vx=-15)])) == {1: +1, 2: -1}
    # a third aircraft arrives above 1, closing fast
    d = t.step(1.0, [track(1, -45, 0, 82, vx=15), track(2, 45, 0, 68, vx=-15),
                     track(3, 0, 45, 90, vy=-15)])   # meets 1 (and 2) in 3 s
    assert senses(d) == {1: 0, 2: -1, 3: +1}


def test_stale_tracks_are_not_trusted_and_are_reported():
    tr = head_on(120)
    tr[1] = Track(2, tr[1].position, tr[1].velocity, S.max_age + 1, 80.0)
    d = Tcas(S).step(0.0, tr)
    assert d.stale == [2] and d.advisories == {}


def test_an_intruder_going_stale_during_resolution_keeps_the_advisory_then_drops_it():
    t = Tcas(S)
    t.step(0.0, head_on(120))
    one = head_on(100)
    silent = Track(2, one[1].position, one[1].velocity, S.max_age * 2, 80.0)
    d = t.step(0.5, [one[0], silent])
    assert d.stale == [2] and senses(d) == {1: -1, 2: +1}    # still out there: keep clear
    gone = Track(2, one[1].position, one[1].velocity, S.max_age * 3 + 0.1, 80.0)
    d = t.step(1.0, [one[0], gone])
    assert d.cleared == [(1, 2)] and d.returning == [1, 2] and d.advisories == {}


def test_targets_respect_floor_and_ceiling():
    low = TcasSettings(min_altitude=70.0, max_altitude=90.0)
    d = Tcas(low).step(0.0, head_on(120))
    assert 70.0 <= d.advisories[1].target_altitude and d.advisories[2].target_altitude <= 90.0


def test_at_the_ceiling_the_higher_holds_and_the_lower_takes_the_manoeuvre():
    band = TcasSettings(min_altitude=20.0, max_altitude=100.0)
    d = Tcas(band).step(0.0, head_on(120, dz=-5, z=100))   # 1 at the ceiling, 2 five metres below
    assert senses(d) == {1: 0, 2: -1}
    assert d.advisories[2].target_altitude <= 95 - band.alim


def test_at_the_floor_the_lower_holds_and_the_higher_climbs():
    band = TcasSettings(min_altitude=20.0, max_altitude=150.0)
    d = Tcas(band).step(0.0, head_on(120, z=21))   # co-altitude just above the floor
    assert senses(d) == {1: 0, 2: +1}
    assert d.advisories[2].target_altitude >= 21 + band.alim


def test_reversal_when_the_intruder_keeps_going_the_wrong_way():
    t = Tcas(S)
    d = t.step(0.0, head_on(150, dz=-4))   # 1 higher: 1 climbs, 2 descends
    assert senses(d) == {1: +1, 2: -1}
    # 2 does not comply: it climbs at 4 m/s toward 1, which climbs at 1 m/s
    reversed_at = None
    for k in range(1, 10):
        x = 75 - 15 * 0.5 * k
        tr = [track(1, -x, 0, 80 + 0.5 * k, vx=15, vz=1.0), track(2, x, 0, 76 + 2 * k, vx=-15, vz=4.0)]
        d = t.step(0.5 * k, tr)
        if d.reversals:
            reversed_at = k
            break
        assert senses(d) == {1: +1, 2: -1}
    assert reversed_at == S.reversal_cycles
    assert d.reversals == [(1, 2)] and d.noncompliant and d.noncompliant[0][0] == 2
    assert senses(d) == {1: -1, 2: +1}
    # one reversal only: 2 now complies; nothing flips back
    k = reversed_at + 1
    d = t.step(0.5 * k, [track(1, -10, 0, 82, vx=15, vz=-2), track(2, 10, 0, 86, vx=-15, vz=3)])
    assert senses(d) == {1: -1, 2: +1} and not d.reversals


def test_an_aircraft_that_does_not_move_is_reported_but_not_reversed():
    t = Tcas(S)
    t.step(0.0, head_on(150))
    reports = []
    for k in range(1, 6):
        x = 75 - 7.5 * k
        d = t.step(0.5 * k, [track(1, -x, 0, 80 - 1.5 * k, vx=15, vz=-3), track(2, x, 0, 80, vx=-15)])
        reports += d.noncompliant
        assert not d.reversals
    assert [sid for sid, _ in reports] == [2] and "has not climbed" in reports[0][1]



def test_a_copter_turning_its_climb_round_on_a_lossy_link_is_not_reversed_as_non_compliant():
    """Soak seed 100095: a copter just relaunched in the air climbs toward its
    standby point at 2.5 m/s and is told to descend; its DO_REPOSITION is
    lost twice (resent each period) and reaches it 1.3 s later, then it needs
    about a second at 2.5 m/s^2 to turn round. The checks counted all that
    against it ("has not descended after 4 checks" at 2 s, and wrong-way
    checks toward a reversal); the time the senses are chosen with (delay,
    acceleration from its vertical speed) is not counted."""
    rates = dict(climb_rate=2.5, sink_rate=1.5)
    t = Tcas(S)
    d = t.step(0.0, [track(1, -60, 0, 62, vx=15),
                     Track(2, (40, 0, 55.0), (-10, 0, 2.5), 0.1, 80.0, **rates)])
    assert senses(d) == {1: +1, 2: -1}
    z1, z2 = 62.0, 55.0
    for k in range(1, 9):
        now = 0.5 * k
        vz2 = min(2.5, max(-1.5, 2.5 - 2.5 * (now - 1.3)))      # the command took hold at 1.3 s
        z1, z2 = z1 + 0.5 * 2.0, z2 + 0.5 * vz2
        d = t.step(now, [track(1, -60 + 15 * now, 0, z1, vx=15, vz=2.0),
                         Track(2, (40 - 10 * now, 0, z2), (-10, 0, vz2), 0.1, 80.0, **rates)])
        assert not d.reversals and not d.noncompliant, (now, d.reversals, d.noncompliant)
        assert senses(d) == {1: +1, 2: -1}

# -- closed loop ----------------------------------------------------------------------
@dataclass
class Flyer:
    sysid: int
    x: float
    y: float
    z: float
    vx: float
    vy: float
    planned: float
    vrate: float = 0.0          # its own climb/descent toward `planned`, m/s
    comply: bool = True
    target: float | None = None
    vz: float = 0.0
    log: list = field(default_factory=list)
    climb_max: float = 5.0      # its rates under an advisory (the SITL's fixed wing; multirotor 2.5, 1.5)
    sink_max: float = 5.0
    vz_accel: float = 3.0       # m/s^2 (multirotor 2.5) and altitude loop gain /s (multirotor 1.0)
    alt_gain: float = 0.4
    takeoff: float | None = None   # climbing out to this altitude: deaf to advisories until there
    steered: bool = True        # False: TCAS cannot command it (its failsafe's landing): its own path


EXAMPLES = int(os.environ.get("MAVCOOP_FUZZ_EXAMPLES", "30"))
AVOID_RATE = 5.0     # m/s: ArduPlane TECS_CLMB_MAX and TECS_SINK_MAX defaults (the SITL too)
# The built-in fixed wing's altitude loop (sitl/autopilot/nav.py, sitl/physics/fixedwing.py):
# climb rate 0.4/s x the altitude error, within +-AVOID_RATE, changed at most 3 m/s^2;
# an advisory reaches it LATENCY s after the cycle (the command over the wire, the next tick).
ALT_GAIN, VZ_ACCEL, LATENCY = 0.4, 3.0, 0.2


def vstep(f: Flyer, dt: float) -> None:
    """One step of a flyer: toward its advisory's target at its advisory
    rates, else its own climb or descent toward its planned altitude."""
    if f.takeoff is not None and f.z >= f.takeoff - 0.5:
        f.takeoff = None
    if f.takeoff is not None:
        want = min(f.climb_max, 0.5 * (f.takeoff - f.z) + 1.0)    # the SITL's NAV_TAKEOFF climb
    elif f.target is not None:
        want = f.alt_gain * (f.target - f.z)
        want = max(-f.sink_max, min(f.climb_max, want))
    else:
        rate = max(f.vrate, 1.0)     # its own altitude loop, at the rate it climbs or descends
        want = max(-rate, min(rate, f.alt_gain * (f.planned - f.z)))
    f.vz += max(-f.vz_accel * dt, min(f.vz_accel * dt, want - f.vz))
    f.x, f.y, f.z = f.x + f.vx * dt, f.y + f.vy * dt, f.z + f.vz * dt


def fly(flyers: list[Flyer], seconds: float, settings: TcasSettings = S, dt: float = 0.1,
        avoid: bool = True):
    """Step the point aircraft and the TCAS every `period`; returns the
    losses of separation (time, a, b) and, per cycle, the decision with the
    pairs then in resolution. Vertically each flies like the SITL's fixed
    wing: a P loop on the altitude error, rate and acceleration limited."""
    tcas = Tcas(settings)
    decisions = []
    losses = []
    every = round(settings.period / dt)
    delay = round(LATENCY / dt)
    orders: list[tuple[int, Flyer, float | None]] = []
    for step in range(int(seconds / dt)):
        now = step * dt
        if avoid and step % every == 0:
            # (one TCAS cannot steer is reported as the avoidance does: planned where it is, deaf)
            tracks = [Track(f.sysid, (f.x, f.y, f.z), (f.vx, f.vy, f.vz), 0.1, f.planned if f.steered else f.z,
                            f.climb_max, f.sink_max, follows=f.takeoff is None and f.steered,
                            takeoff_altitude=f.takeoff) for f in flyers]
            d = tcas.step(now, tracks)
            decisions.append((d, [(p.upper, k[0] + k[1] - p.upper) for k, p in tcas.pairs.items()
                                  if p.threat is Threat.RA]))
            for f in flyers:
                if not f.steered:
                    continue
                if f.sysid in d.advisories and f.comply:
                    orders.append((step + delay, f, d.advisories[f.sysid].target_altitude))
                elif f.sysid in d.returning:
                    orders.append((step + delay, f, None))
        while orders and orders[0][0] <= step:
            _, f, f.target = orders.pop(0)
        for f in flyers:
            vstep(f, dt)
            f.log.append((f.x, f.y, f.z))
        for i, a in enumerate(flyers):
            for b in flyers[i + 1:]:
                if math.hypot(a.x - b.x, a.y - b.y) < settings.dmod and abs(a.z - b.z) < settings.alim:
                    losses.append((now, a.sysid, b.sysid))
    return losses, decisions


def encounter(angle_deg, speed_a, speed_b, miss, dz0, climb_b, t_cpa=20.0):
    """Two aircraft whose straight paths meet `miss` m apart after t_cpa s;
    b starts dz0 above a's 80 m and climbs (or descends) at climb_b to its
    planned altitude 80 - dz0 (through a's level) when climb_b is not 0."""
    th = math.radians(angle_deg)
    va = (speed_a, 0.0)
    vb = (speed_b * math.cos(th), speed_b * math.sin(th))
    a = Flyer(1, -va[0] * t_cpa, -va[1] * t_cpa, 80.0, *va, planned=80.0)
    nx, ny = -math.sin(th), math.cos(th)
    b_planned = 80.0 + dz0 if climb_b == 0 else 80.0 - dz0
    b = Flyer(2, -vb[0] * t_cpa + nx * miss, -vb[1] * t_cpa + ny * miss, 80.0 + dz0, *vb,
              planned=b_planned, vrate=abs(climb_b))
    return a, b


def check_properties(flyers, losses, decisions, two: bool, stacks: bool = False):
    """The issue's rules over a whole run (decisions from `fly`)."""
    if two:
        assert losses == [], f"separation lost: {losses[:3]}"
    last: dict[int, int] = {}
    episodes: dict[tuple[int, int], int] = {}
    for d, ra_pairs in decisions:
        sn = senses(d)
        for up, low in ra_pairs:
            # the upper of every pair moves up relative to the lower: complementary
            # (never both climbing or descending, never both level) or, in stacks
            # of four or more, the same way to targets at least ALIM apart
            if {up, low} & set(d.climbing_out):
                continue     # its sense is its own climb: see takeoff_stack_senses
            assert sn[up] >= sn[low] and (sn[up], sn[low]) != (0, 0), (up, low, sn)
            if sn[up] == sn[low]:
                assert stacks, (up, low, sn)
                gap = d.advisories[up].target_altitude - d.advisories[low].target_altitude
                assert gap >= S.alim - 1e-6 or d.no_room, (up, low, gap)
        for x, s_ in sn.items():
            if x in last:
                assert s_ * last[x] >= 0, f"sysid {x} reversed {last[x]} -> {s_}"
            if s_ != 0:
                last[x] = s_      # -1, 0, +1 over cycles is a reversal too
        for x in d.returning:
            last.pop(x, None)
        for a, b, _ in d.new_ra:
            episodes[(a, b)] = episodes.get((a, b), 0) + 1
        assert not d.reversals
    assert all(n == 1 for n in episodes.values()), episodes
    assert decisions[-1][0].advisories == {}
    for f in flyers:
        assert abs(f.z - f.planned) < 0.5, f"sysid {f.sysid} at {f.z:.1f}, planned {f.planned}"


@settings(max_examples=2 * EXAMPLES, deadline=None)
# cleared 2 x ALIM apart while still within DMOD, opening slowly: its way back must not start a second RA
@example(angle=22.0, speed_a=8.0, speed_b=8.0, miss=0.0, dz0=2.0, climb=0.0)
@given(angle=st.floats(0, 180), speed_a=st.floats(8, 22), speed_b=st.floats(8, 22),
       miss=st.floats(0, 8), dz0=st.floats(-12, 12), climb=st.sampled_from([0.0, 0.0, 1.5, -1.5]))
def test_two_aircraft_encounters_are_resolved_without_loss_reversal_or_oscillation(
        angle, speed_a, speed_b, miss, dz0, climb):
    a, b = encounter(angle, speed_a, speed_b, miss, dz0, climb)
    if math.hypot(a.vx - b.vx, a.vy - b.vy) < 3.0:
        return   # barely closing (overtaking at equal speed): no encounter in 20 s
    losses, decisions = fly([a, b], 80.0)
    check_properties([a, b], losses, decisions, two=True)
    assert any(d.new_ra for d, _ in decisions) or abs(dz0) >= S.alim or miss >= S.dmod


def test_the_closed_loop_encounter_is_real_without_tcas():
    a, b = encounter(180, 15, 15, 0.0, 0.0, 0.0)
    assert fly([a, b], 40.0, avoid=False)[0]
    a, b = encounter(180, 15, 15, 0.0, 0.0, 0.0)
    assert fly([a, b], 40.0)[0] == []


@settings(max_examples=EXAMPLES, deadline=None)
# found by CI: the lowest of a descending pair met the floor 12.5 m under the other
@example(n=5, radius=222.0, alts=[70.0] * 5, speeds=[10.0, 10.0, 12.0, 12.0, 16.0], spin=0.0)
# found exploring: a descender weakened to hold above the middle of its stack, both holding
@example(n=5, radius=200.0, alts=[70.0] * 5, speeds=[10.0, 10.0, 10.0, 11.0, 10.0], spin=0.0)
# found exploring: a late pair (4, 5) crossing each other's level, 4 already climbing and 5
# descending for other conflicts, was oriented the other way round; neither may reverse, both held
@example(n=5, radius=355.0, alts=[70.0, 72.0, 72.0, 70.0, 71.0], speeds=[15.5, 11.0, 14.0, 10.0, 12.5], spin=0.0)
@given(n=st.integers(3, 5), radius=st.floats(200, 400), alts=st.lists(st.floats(70, 90), min_size=5, max_size=5),
       speeds=st.lists(st.floats(10, 20), min_size=5, max_size=5), spin=st.floats(0, 360))
def test_converging_fleets_keep_complementary_senses_and_return(n, radius, alts, speeds, spin):
    flyers = []
    for k in range(n):
        th = math.radians(spin + 360 * k / n)
        sp = speeds[k]
        t = radius / sp   # all reach the centre at different times but close to each other
        x, y = -math.cos(th) * sp * t, -math.sin(th) * sp * t
        flyers.append(Flyer(k + 1, x, y, alts[k], math.cos(th) * sp, math.sin(th) * sp, planned=alts[k]))
    losses, decisions = fly(flyers, 2 * radius / 10 + 40)
    # Losses are asserted for stacks that converge at once (the test below, the
    # encounter script's classes); here the aircraft arrive seconds apart, and
    # one that joins a stack late can leave its partners more to climb than
    # the time left allows (the fuzzer found n=4, radius 200, speeds 10, 10,
    # 11, 14: 14.4 m; since the stack ordering about 1 in 300 random draws), so
    # only the senses and the return are asserted.
    check_properties(flyers, losses, decisions, two=False, stacks=n > 3)


def test_large_fleet_screening_by_kd_tree_finds_the_same_conflicts_as_all_pairs(monkeypatch):
    import numpy as np

    import planner.tcas as core
    rng = np.random.default_rng(3)
    n = 300
    pos = np.column_stack([rng.uniform(0, 2500, n), rng.uniform(0, 2500, n), rng.uniform(60, 100, n)])
    hd = rng.uniform(0, 2 * np.pi, n)
    vel = np.column_stack([15 * np.sin(hd), 15 * np.cos(hd), np.zeros(n)])
    runs = []
    for dense_max in (10 ** 6, 10):
        monkeypatch.setattr(core, "DENSE_MAX", dense_max)
        t, p, seen = Tcas(S), pos.copy(), []
        for k in range(12):
            d = t.step(0.5 * k, [Track(i + 1, tuple(p[i]), tuple(vel[i]), 0.1, 80.0) for i in range(n)])
            seen.append((sorted((x, a.sense, a.target_altitude) for x, a in d.advisories.items()),
                         sorted(d.new_ta)))
            p = p + vel * 0.5
        runs.append(seen)
    assert runs[0] == runs[1]
    assert sum(len(a) for a, _ in runs[0]) > 0   # the sky is crowded enough to resolve something


def test_horizontal_miss_distance_filter_when_the_file_sets_one():
    # head-on on parallel tracks 40 m apart, co-altitude, 4 s to closest approach
    tr = [track(1, -60, 0, 80, vx=15), track(2, 60, 40, 80, vx=-15)]
    assert set(Tcas(S).step(0.0, tr).advisories) == {1, 2}          # default: no filter
    assert Tcas(TcasSettings(hmd=20.0)).step(0.0, tr).advisories == {}
    near = [track(1, -60, 0, 80, vx=15), track(2, 60, 8, 80, vx=-15)]   # 8 m miss: resolved
    assert set(Tcas(TcasSettings(hmd=20.0)).step(0.0, near).advisories) == {1, 2}


def test_a_climber_too_close_below_to_level_off_in_time_crosses_and_the_other_descends():
    # 2 is 2 m below 1 and climbs at 5 m/s, 4 s from the closest approach:
    # levelling off under 1 (which climbs) would leave about 12 m, keeping
    # its climb while 1 descends about 31 m: TCAS II then takes the crossing sense
    tr = [track(1, -60, 0, 44, vx=15), track(2, 60, 0, 42, vx=-15, vz=5.0, planned=100.0)]
    assert senses(Tcas(S).step(0.0, tr)) == {1: -1, 2: +1}
    # level, the same 2 m below: the higher one climbs
    tr[1] = track(2, 60, 0, 42, vx=-15)
    assert senses(Tcas(S).step(0.0, tr)) == {1: +1, 2: -1}


def converging(n: int, speed: float, headings: list[float], dzs: list[float], miss: float,
               base: float = 60.0, t_cpa: float = 40.0) -> list[Flyer]:
    """`n` aircraft on headings 360 k / n (+ the jitter in `headings`) that
    reach one point together after t_cpa s, as scripts/tcas_encounters flies
    its converging classes: the first two `miss` m either side of it, each
    level at base + its offset."""
    flyers = []
    for k in range(n):
        th = math.radians(360 * k / n + headings[k])
        ux, uy = math.cos(th), math.sin(th)
        side = miss / 2 if k == 0 else -miss / 2 if k == 1 else 0.0
        flyers.append(Flyer(k + 1, -ux * speed * t_cpa - uy * side, -uy * speed * t_cpa + ux * side,
                            base + dzs[k], ux * speed, uy * speed, planned=base + dzs[k]))
    return flyers


@settings(max_examples=EXAMPLES, deadline=None)
@given(n=st.integers(3, 5), headings=st.lists(st.floats(-10, 10), min_size=5, max_size=5),
       dzs=st.lists(st.floats(-3, 3), min_size=5, max_size=5), miss=st.floats(0, 5))
def test_stacks_converging_at_once_keep_alim_as_the_encounter_script_flies_them(n, headings, dzs, miss):
    flyers = converging(n, 15.0, headings, dzs, miss)
    losses, decisions = fly(flyers, 90.0)
    check_properties(flyers, losses, decisions, two=True, stacks=n > 3)



@settings(max_examples=EXAMPLES, deadline=None)
# scripts/tcas_encounters --seed 2, encounter 38 (converging-4 at the lowest base, 50 m): the
# lower two descended to the 20 m floor and 35 m, ALIM apart at their targets; the altitude
# loop had not closed the last metres to the floor when they met (11.8 m within DMOD)
@example(n=4, base=50.0, headings=[-0.38, 5.19, 5.64, 8.74, 0.0], dzs=[-2.03, -2.8, -2.36, 1.03, 0.0],
         miss=3.88, ceiling=False)
@given(n=st.integers(3, 4), base=st.floats(44, 52), headings=st.lists(st.floats(-10, 10), min_size=5, max_size=5),
       dzs=st.lists(st.floats(-3, 3), min_size=5, max_size=5), miss=st.floats(0, 5), ceiling=st.booleans())
def test_stacks_converging_at_once_near_the_floor_or_ceiling_keep_alim(n, base, headings, dzs, miss, ceiling):
    if ceiling:   # the same height under the ceiling (150 m): the upper half climbs into it
        base, dzs = S.max_altitude - (base - S.min_altitude), [-dz for dz in dzs]
    flyers = converging(n, 15.0, headings, dzs, miss, base=base)
    # short of room: the outermost of the stack cannot go two steps of ALIM and a third
    room = S.max_altitude - max(f.z for f in flyers) if ceiling else min(f.z for f in flyers) - S.min_altitude
    assert room < 2 * S.alim * (1 + 1 / 3)
    losses, decisions = fly(flyers, 90.0)
    check_properties(flyers, losses, decisions, two=True, stacks=n > 3)

# -- one climbing or descending through the other's level -------------------------------
# The built-in vehicles (sitl/physics, sitl/autopilot/nav.py): fixed wing 15 m/s,
# climb and sink 5 m/s, 3 m/s^2, altitude loop 0.4/s; multirotor 10 m/s, up 2.5 m/s,
# down 1.5 m/s, 2.5 m/s^2, loop 1.0/s.
KINDS = {"fixedwing": dict(speed=15.0, climb_max=5.0, sink_max=5.0, vz_accel=3.0, alt_gain=0.4),
         "multirotor": dict(speed=10.0, climb_max=2.5, sink_max=1.5, vz_accel=2.5, alt_gain=1.0)}


def through(level_kind: str, mover_kind: str, angle: float, climbing: bool, late: float, miss: float,
            level: float = 60.0, t_cpa: float = 30.0) -> tuple[Flyer, Flyer]:
    """a flies level at `level`; b, on a track `angle` degrees from a's, climbs
    (or descends) at its full rate through a's level, reaching it `late` s
    after the two meet (miss m apart), toward a planned altitude 40 m beyond."""
    ka, kb = KINDS[level_kind], KINDS[mover_kind]
    rate = kb["climb_max"] if climbing else kb["sink_max"]
    sign = 1.0 if climbing else -1.0
    th = math.radians(angle)
    va, vb = ka["speed"], kb["speed"]
    a = Flyer(1, -va * t_cpa, 0.0, level, va, 0.0, planned=level,
              **{k: v for k, v in ka.items() if k != "speed"})
    bx, by = vb * math.cos(th), vb * math.sin(th)
    b = Flyer(2, -bx * t_cpa - math.sin(th) * miss, -by * t_cpa + math.cos(th) * miss,
              level - sign * rate * (t_cpa + late), bx, by, planned=level + sign * 40.0, vrate=rate,
              vz=sign * rate, **{k: v for k, v in kb.items() if k != "speed"})
    return a, b


def separation_if(flyers: tuple[Flyer, Flyer], upper: int, seconds: float) -> float:
    """The test's own prediction (not the core's): the least vertical
    separation within DMOD if, from now, `upper` were sent far up and the
    other far down, flown with fly()'s dynamics and latency."""
    a, b = (copy_of(f) for f in flyers)
    least, dt = math.inf, 0.1
    for k in range(int(seconds / dt)):
        if k == round(LATENCY / dt):
            for f in (a, b):
                f.target = f.z + (500.0 if f.sysid == upper else -500.0)
        for f in (a, b):
            vstep(f, dt)
        if math.hypot(a.x - b.x, a.y - b.y) < S.dmod:
            up, low = (a, b) if a.sysid == upper else (b, a)
            least = min(least, up.z - low.z)
    return least


@settings(max_examples=2 * EXAMPLES, deadline=None)
# the straight-line projection's senses: a descender 1 s early told to keep descending, the
# level one to climb over it: lost at 30 degrees; at 36 a crossing where not crossing kept 37 m
@example(level_kind="fixedwing", mover_kind="fixedwing", angle=30.0, climbing=False, late=-1.0, miss=0.0)
@example(level_kind="fixedwing", mover_kind="fixedwing", angle=36.0, climbing=False, late=-1.0, miss=0.0)
@given(level_kind=st.sampled_from(sorted(KINDS)), mover_kind=st.sampled_from(sorted(KINDS)),
       angle=st.floats(30, 180), climbing=st.booleans(), late=st.floats(-4, 4), miss=st.floats(0, 8))
def test_climbing_or_descending_through_a_level_aircraft_keeps_alim_and_crosses_only_when_it_must(
        level_kind, mover_kind, angle, climbing, late, miss):
    a, b = through(level_kind, mover_kind, angle, climbing, late, miss)
    if math.hypot(a.vx - b.vx, a.vy - b.vy) < 3.0:
        return   # barely closing: no encounter in the time flown
    if level_kind == mover_kind == "multirotor":
        # Not resolvable in tau_ra: two multirotors (up 2.5, down 1.5 m/s,
        # 2.5 m/s^2) make at most 1.25 + 2.5 x 3.8 + 0.45 + 1.5 x 4.2 = 17.3 m
        # in 5 s after 0.2 s of latency, and less by the time a slow closure
        # (the modified tau) is within DMOD; see the multirotor pair below.
        return
    # the first RA: who was higher then, and what the non-crossing sense would have given
    probe = Tcas(S)
    dt, start, picked = 0.1, None, None
    pa, pb = copy_of(a), copy_of(b)
    for step in range(int(60 / dt)):
        if step % round(S.period / dt) == 0:
            d = probe.step(step * dt, [Track(f.sysid, (f.x, f.y, f.z), (f.vx, f.vy, f.vz), 0.1, f.planned,
                                             f.climb_max, f.sink_max) for f in (pa, pb)])
            if d.new_ra:
                start, picked = (copy_of(pa), copy_of(pb)), probe.pairs[(1, 2)].upper
                break
        for f in (pa, pb):
            vstep(f, dt)
    losses, decisions = fly([a, b], 90.0)
    check_properties([a, b], losses, decisions, two=True)
    if start is not None:
        higher = 1 if start[0].z > start[1].z else 2
        kept = separation_if(start, higher, 20.0)
        if kept >= S.alim + MODEL_MARGIN:
            assert picked == higher, f"crossing RA although not crossing keeps {kept:.1f} m"


# m: the core predicts a response more cautiously (0.3 s, 2.5 m/s^2) than this
# test flies it (0.2 s, 3 m/s^2) and at the closest approach, not over DMOD
MODEL_MARGIN = 3.0


def copy_of(f: Flyer) -> Flyer:
    return copy.copy(f)


def test_a_climber_well_below_levels_off_under_the_other_instead_of_crossing_it():
    # 2 is 20 m below 1 and climbs at 5 m/s toward 100 m; the closest approach
    # is about 4.9 s away. Keeping its climb puts it 5 m above 1 then (a
    # straight-line projection says "cross"), but 1 climbing and 2 levelling
    # off keeps them more than ALIM apart without crossing (TCAS II's choice).
    tr = [track(1, -73.5, 0, 64, vx=15), track(2, 73.5, 0, 44, vx=-15, vz=5.0, planned=120.0)]
    d = Tcas(S).step(0.0, tr)
    assert senses(d) == {1: +1, 2: -1}
    a, b = through("fixedwing", "fixedwing", 180.0, True, late=-1.0, miss=0.0, level=70.0)
    losses, decisions = fly([a, b], 80.0)
    check_properties([a, b], losses, decisions, two=True)
    first = next(d for d, _ in decisions if d.new_ra)
    assert senses(first) == {1: +1, 2: -1}


def climb_out(level: float, angle: float, late: float, miss: float, gap: float,
              takeoff: float = 40.0) -> list[Flyer]:
    """scripts/tcas_encounters' "climbing through" as the SITL flies it: a
    climbs out (NAV_TAKEOFF to `takeoff`, deaf to advisories) and levels at
    `level`; b, launched `gap` s later on a track `angle` degrees off, climbs
    out the same way on its way to 100 m and passes a's level `late` s after
    the two meet (miss m apart)."""
    def alone(planned: float) -> list[float]:
        f = Flyer(0, 0, 0, 0.5, 0, 0, planned=planned, vrate=5.0, takeoff=takeoff)
        zs = []
        for _ in range(600):
            vstep(f, 0.1)
            zs.append(f.z)
        return zs
    za, zb = alone(level), alone(100.0)
    t_level = 0.1 * next(k for k in range(len(za)) if all(abs(z - level) < 1.0 for z in za[k:]))
    t_pass = gap + 0.1 * next(k for k, z in enumerate(zb) if z >= level)
    cpa = t_pass + late
    assume(cpa >= t_level + 0.5)     # a is level when they meet (the generator's rule)
    th = math.radians(angle)
    a = Flyer(1, -15.0 * cpa, 0.0, 0.5, 15.0, 0.0, planned=level, vrate=5.0, takeoff=takeoff)
    bx, by = 15.0 * math.cos(th), 15.0 * math.sin(th)
    b = Flyer(2, -bx * (cpa - gap) - math.sin(th) * miss, -by * (cpa - gap) + math.cos(th) * miss, 0.5,
              bx, by, planned=100.0, vrate=5.0, takeoff=takeoff)
    return [a, b]


@settings(max_examples=EXAMPLES, deadline=None)
# The resolvable edge. Earlier than late -1.2 s at the shortest gap (4.3 s, the encounter
# script's 4 s launch interval and 0.3 s latency), lowest level (42 m) and 90 degrees, the
# climber is still in its takeoff climb (deaf) at the closest approach and the level one's
# own takeoff ends 3.5 s before it: even told at once to climb, and climbing at full rate
# from the end of its takeoff, the best either orientation gives within DMOD is 15.0 m
# (late -1.5, miss 2.5) to 15.3 m (-1.4): no margin over ALIM for any altitude loop (the
# core keeps 14.7 to 14.9 m there, 0.4 m short of that best); at late -1.2 the best is
# 15.9 m and the core keeps 15.5 m.
@example(level=42.0, angle=90.0, late=-1.2, miss=2.5, gap=4.3)
@given(level=st.floats(42, 46), angle=st.floats(90, 180), late=st.floats(-1.2, 1.5), miss=st.floats(0, 5),
       gap=st.floats(4.3, 6.0))
def test_climbing_out_through_the_level_of_one_just_levelled_keeps_alim(level, angle, late, miss, gap):
    a, b = climb_out(level, angle, late, miss, gap)
    # b launched gap s after a: fly a alone, then both
    pre = fly([a], gap)
    assert pre[0] == []
    losses, decisions = fly([a, b], 60.0)
    check_properties([a, b], losses, decisions, two=True)


def test_the_target_over_one_climbing_out_at_the_floor_clears_its_climb():
    # 2 is in its takeoff climb (deaf) at 5 m/s just above the 20 m floor
    # (it had no room to descend and was told to hold; now its sense is its
    # climb); 1, level 14.5 m above, climbs over it. 2 keeps climbing whatever it is told: 1's target must
    # clear where 2's climb puts it at the closest approach, not where it is.
    tr = [Track(1, (-60, 0, 35.0), (15, 0, 0), 0.1, 35.0),
          Track(2, (60, 0, 20.5), (-15, 0, 5.0), 0.1, 100.0, follows=False)]
    d = Tcas(S).step(0.0, tr)
    assert senses(d) == {1: +1, 2: +1} and d.climbing_out == [2]    # its sense is its own climb
    tau = (120 ** 2 - S.dmod ** 2) / (120 * 30)       # modified tau, head-on at 30 m/s
    assert d.advisories[1].target_altitude >= 20.5 + 5.0 * tau + S.alim

def test_a_late_joiner_holds_between_two_that_meet_sooner_and_they_part_around_it():
    # 1 and 3 (19 and 18.3 m/s) meet 4.6 s after the first RA, 0.2 m apart in
    # altitude; 2 (10.6 m/s, 2 m below both) joins them 5 s later. Stacked by
    # altitude, 2 went under and 3 held in the middle, leaving 1 alone to make
    # ALIM from 3 in 4.6 s (lost at 14 m); 2 holds now, 1 and 3 part around it.
    flyers = []
    for k, (alt, sp) in enumerate(zip([74.93, 72.97, 75.13], [19.03, 10.58, 18.34])):
        th = math.radians(97.32 + 120 * k)
        t = 301.6 / sp
        flyers.append(Flyer(k + 1, -math.cos(th) * sp * t, -math.sin(th) * sp * t, alt,
                            math.cos(th) * sp, math.sin(th) * sp, planned=alt))
    losses, decisions = fly(flyers, 100.0)
    check_properties(flyers, losses, decisions, two=True)
    first = next(d for d, _ in decisions if d.new_ra)
    assert senses(first)[2] == 0 and {senses(first)[1], senses(first)[3]} == {-1, +1}


def test_the_middle_of_a_stack_keeps_holding_when_a_fourth_joins_below():
    # 3 (19.5 m/s) meets 1 first, 2.9 m above it; 2 below them: 1 holds in
    # the middle. Half a second later 4 joins, the lowest: splitting the four
    # into an upper half that climbs would send 1 up after 3 (14 m at the
    # closest approach); 1 holds and 4 goes beyond 2, on the free side.
    flyers = []
    for k, (alt, sp) in enumerate(zip([85.16, 80.32, 88.04, 79.31], [12.16, 12.63, 19.47, 12.05])):
        th = math.radians(0.54 + 90 * k)
        t = 259.73 / sp
        flyers.append(Flyer(k + 1, -math.cos(th) * sp * t, -math.sin(th) * sp * t, alt,
                            math.cos(th) * sp, math.sin(th) * sp, planned=alt))
    losses, decisions = fly(flyers, 100.0)
    check_properties(flyers, losses, decisions, two=True, stacks=True)
    assert all(senses(d)[1] == 0 for d, _ in decisions if {1, 3, 4} <= set(senses(d)))
    assert any({1, 3, 4} <= set(senses(d)) for d, _ in decisions)


@pytest.mark.parametrize("sink, along", [(2.9, 0.0), (2.9, -20.0), (2.0, 0.0)])
def test_one_out_of_its_takeoff_under_one_gliding_down_unsteered_descends_clear(sink, along):
    """Soak seed 100080: a plane on its battery failsafe's forced landing
    (TCAS cannot steer it) glides down across another's takeoff climb. The
    climber, deaf until its takeoff ends at 40 m, had been told CLIMB (its
    own climb) and, out of it, was not let reverse that: level under the
    glider, "no room", 3.4 m at the closest approach. Against a partner
    with no sense of its own, it turns to the side with room: down."""
    dead = Flyer(1, 206.3, 264.7, 62.9 + 6 * sink, -10.7, -8.6, planned=0.0, vrate=sink, vz=-sink,
                 steered=False)
    climber = Flyer(2, 92.0, 20.0 + along, 0.5, 0.0, 15.0, planned=110.0, vz=3.6, takeoff=TAKEOFF)
    losses, decisions = fly([dead, climber], 20.0)
    assert any(d.new_ra for d, _ in decisions)
    assert not any(d.no_room for d, _ in decisions)
    out = [d for d, _ in decisions if 2 in d.advisories and 2 not in d.climbing_out]
    assert out and all(d.advisories[2].sense < 0 for d in out), [senses(d) for d in out]
    # within DMOD: 9.5, 7.5 and 13.7 m before; the soak counts a loss under 5 m
    closest = min(abs(a[2] - b[2]) for a, b in zip(dead.log, climber.log)
                  if math.hypot(a[0] - b[0], a[1] - b[1]) < S.dmod)
    assert closest >= 10.0 + (sink < 2.5) * 4.0, closest


# -- stacks with aircraft in their takeoff climbs ---------------------------------------
TAKEOFF = 40.0     # m: planner/runtime/missions.py TAKEOFF_ALTITUDE, every launch's NAV_TAKEOFF


def takeoff_stack(kinds: list[str], climbers: int, heights: list[float], levels: list[float],
                  headings: list[float], t_cpa: float, miss: float) -> list[Flyer]:
    """The soak's launch phase (seed 100104): the first `climbers` of
    `kinds` are in their takeoff climbs to TAKEOFF (deaf to advisories; a
    plane flies on as it climbs, a multirotor goes straight up) and would be
    at `heights` (up to TAKEOFF) when they meet; the others fly level at
    `levels`; all meet at one point after t_cpa s, the first two `miss` m
    either side of it. A climber then flies on to `levels`."""
    flyers = []
    n = len(kinds)
    for k, kind in enumerate(kinds):
        spec = {key: v for key, v in KINDS[kind].items() if key != "speed"}
        th = math.radians(360 * k / n + headings[k])
        ux, uy = math.cos(th), math.sin(th)
        side = miss / 2 if k == 0 else -miss / 2 if k == 1 else 0.0
        speed = 0.0 if k < climbers and kind == "multirotor" else KINDS[kind]["speed"]
        x, y = -ux * speed * t_cpa - uy * side, -uy * speed * t_cpa + ux * side
        if k < climbers:
            start = max(0.5, min(heights[k], TAKEOFF - 1.0) - spec["climb_max"] * t_cpa)
            flyers.append(Flyer(k + 1, x, y, start, ux * speed, uy * speed, planned=levels[k],
                                vrate=spec["climb_max"], vz=spec["climb_max"], takeoff=TAKEOFF, **spec))
        else:
            flyers.append(Flyer(k + 1, x, y, levels[k], ux * speed, uy * speed, planned=levels[k], **spec))
    return flyers


def takeoff_stack_senses(decisions, bound: set[int]) -> None:
    """Never a sense that brings an aircraft toward a climber it cannot
    stop: the climber's own sense is its climb (not a descent it would not
    fly, and be reversed for once out of its takeoff), the upper of a pair
    over a climber does not descend, the lower of a pair under one does not
    climb (unless it climbs ahead of another climber, and the one above
    is then set to clear it); no reversal."""
    for d, ra_pairs in decisions:
        sn = senses(d)
        assert not d.reversals, f"reversal {d.reversals}"
        for c in bound & set(sn):
            assert sn[c] >= 0, f"climber {c} told {sn[c]}"
        for up, low in ra_pairs:
            if d.no_room or up in bound and low in bound:
                continue
            if low in bound:
                assert sn[up] >= 0, f"{up} told {sn[up]} above climber {low}: {sn}"
            if up in bound and sn[low] > 0:
                # only between two climbers, ahead of the lower one's climb, and
                # with the upper one's advisory (taken after its takeoff) beyond it
                squeezed = any(u == low and l_ in bound for u, l_ in ra_pairs)
                gap = d.advisories[up].target_altitude - d.advisories[low].target_altitude
                assert squeezed and gap >= S.alim - 1e-6, f"{low} told {sn[low]} under climber {up}: {sn}"


@settings(max_examples=2 * EXAMPLES, deadline=None)
# found exploring: one descending for a stack of three planes, onto a copter climbing out under it
@example(kinds=["multirotor", "fixedwing", "fixedwing", "fixedwing"], n=4, climbers=1, heights=[20.0] * 4,
         levels=[30.0, 42.0, 42.0, 42.0], headings=[0.0] * 4, t_cpa=8.0, miss=0.0)
# found exploring: a copter between two planes climbing out climbs ahead of the lower one
@example(kinds=["fixedwing", "fixedwing", "multirotor", "fixedwing"], n=3, climbers=2, heights=[20.0] * 4,
         levels=[30.0, 54.0, 30.0, 30.0], headings=[0.0] * 4, t_cpa=13.0, miss=0.0)
@given(kinds=st.lists(st.sampled_from(sorted(KINDS)), min_size=4, max_size=4), n=st.integers(3, 4),
       climbers=st.integers(1, 2), heights=st.lists(st.floats(20, 45), min_size=4, max_size=4),
       levels=st.lists(st.floats(30, 55), min_size=4, max_size=4),
       headings=st.lists(st.floats(-10, 10), min_size=4, max_size=4), t_cpa=st.floats(8, 14),
       miss=st.floats(0, 5))
def test_a_stack_with_aircraft_in_their_takeoff_climbs_never_sends_one_toward_a_climber(
        kinds, n, climbers, heights, levels, headings, t_cpa, miss):
    flyers = takeoff_stack(kinds[:n], climbers, heights, levels, headings, t_cpa, miss)
    bound = {f.sysid for f in flyers[:climbers]}
    losses, decisions = fly(flyers, 70.0)
    takeoff_stack_senses(decisions, bound)


@settings(max_examples=2 * EXAMPLES, deadline=None)
# the soak's seed 100104 in the model: the lowest of three planes (in its takeoff climb) was the
# bottom of the stack, told to descend, and the middle one held where its climb came through
@example(climbers=1, heights=[39.6, 32.8, 36.0], levels=[38.4, 35.2, 54.5], headings=[1.3, -7.3, 7.9],
         t_cpa=10.5, miss=0.8)
@example(climbers=2, heights=[21.8, 35.4, 36.4], levels=[37.8, 33.2, 32.0], headings=[-5.1, -8.3, -1.4],
         t_cpa=11.5, miss=1.2)
@given(climbers=st.integers(1, 2), heights=st.lists(st.floats(20, 40), min_size=3, max_size=3),
       levels=st.lists(st.floats(30, 55), min_size=3, max_size=3),
       headings=st.lists(st.floats(-10, 10), min_size=3, max_size=3), t_cpa=st.floats(8, 14),
       miss=st.floats(0, 5))
def test_three_planes_one_or_two_in_their_takeoff_climbs_keep_alim_from_the_climbers(
        climbers, heights, levels, headings, t_cpa, miss):
    flyers = takeoff_stack(["fixedwing"] * 3, climbers, heights, levels, headings, t_cpa, miss)
    bound = {f.sysid for f in flyers[:climbers]}
    losses, decisions = fly(flyers, 70.0)
    takeoff_stack_senses(decisions, bound)
    # (two climbers may meet each other: both deaf, nothing can part them; nor
    # a stack said not to fit ahead of a climber, see the next test)
    said = {key for d, _ in decisions for key in d.no_room}
    assert [x for x in losses if len({x[1], x[2]} & bound) == 1
            and (min(x[1:]), max(x[1:])) not in said] == [], losses[:3]


@settings(max_examples=2 * EXAMPLES, deadline=None)
# found exploring (MAVCOOP_FUZZ_RANDOM=1): two planes 4 m apart both made to climb ahead of one
# climbing out under them climbed side by side at 5 m/s, targets 20 m apart, and met 14 m apart
@example(climbers=1, heights=[36.6, 37.4, 35.6], levels=[45.6, 30.9, 35.0], headings=[-8.0, 1.5, 7.9],
         t_cpa=11.5, miss=2.5)
@example(climbers=1, heights=[36.2, 39.6, 33.6], levels=[47.9, 35.1, 31.7], headings=[1.4, 2.8, 7.1],
         t_cpa=12.8, miss=1.1)
@example(climbers=1, heights=[33.6, 20.8, 21.5], levels=[48.1, 32.6, 37.9], headings=[-4.6, -9.0, -9.4],
         t_cpa=8.8, miss=2.0)
@example(climbers=1, heights=[23.5, 24.3, 28.7], levels=[43.6, 36.3, 36.8], headings=[0.6, -0.5, -1.9],
         t_cpa=8.6, miss=1.9)
@given(climbers=st.integers(1, 2), heights=st.lists(st.floats(20, 40), min_size=3, max_size=3),
       levels=st.lists(st.floats(30, 55), min_size=3, max_size=3),
       headings=st.lists(st.floats(-10, 10), min_size=3, max_size=3), t_cpa=st.floats(8, 14),
       miss=st.floats(0, 5))
def test_three_planes_climbing_ahead_of_a_takeoff_keep_alim_between_every_pair(
        climbers, heights, levels, headings, t_cpa, miss):
    """The ones made to climb ahead of a climber (and of each other) keep
    ALIM between themselves too, not only from the climber: every pair but
    two climbers (both deaf), unless the run said the stack could not fit
    (no_room for that pair)."""
    flyers = takeoff_stack(["fixedwing"] * 3, climbers, heights, levels, headings, t_cpa, miss)
    bound = {f.sysid for f in flyers[:climbers]}
    losses, decisions = fly(flyers, 70.0)
    said = {key for d, _ in decisions for key in d.no_room}
    lost = [x for x in losses if not {x[1], x[2]} <= bound and (min(x[1:]), max(x[1:])) not in said]
    assert lost == [], lost[:3]


def test_a_stack_climbing_ahead_of_a_takeoff_under_a_low_ceiling_says_it_cannot_fit():
    """Under a 70 m ceiling two planes at 31-35 m cannot both climb 20 m a
    step above a climb out to 40 m: the targets stay within the band, the
    lower one is set halfway, and the pairs left short are said (no_room)
    rather than lost unsaid."""
    low = TcasSettings(max_altitude=70.0)
    flyers = takeoff_stack(["fixedwing"] * 3, 1, [36.6, 37.4, 35.6], [45.6, 30.9, 35.0], [-8.0, 1.5, 7.9], 11.5, 2.5)
    losses, decisions = fly(flyers, 70.0, settings=low)
    said = {key for d, _ in decisions for key in d.no_room}
    assert all(a.target_altitude <= 70.0 for d, _ in decisions for a in d.advisories.values())
    assert said and [x for x in losses if (min(x[1:]), max(x[1:])) not in said] == [], (losses[:3], said)
