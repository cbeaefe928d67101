"""Pure physics cores: fixed-wing turns/limits, multirotor hover/limits, battery."""
import math

import numpy as np
import pytest

from sitl.physics import battery as B
from sitl.physics import fixedwing as fw
from sitl.physics import multirotor as mr


def _fly_fw(n, bank, airspeed, vz, seconds, dt=0.05, z0=100.0, v0=15.0):
    p = fw.FWParams.default(n)
    s = fw.FWState.on_ground(np.zeros(n), np.zeros(n))
    s = fw.FWState(s.x, s.y, np.full(n, z0), s.heading, np.full(n, v0), s.bank, s.vz, np.ones(n, bool))
    c = fw.FWCommand(np.full(n, bank), np.full(n, airspeed), np.full(n, vz), np.ones(n, bool))
    track = []
    for _ in range(int(seconds / dt)):
        s = fw.step(s, c, p, dt)
        track.append((s.x.copy(), s.y.copy()))
    return s, track, p


def test_turn_radius_matches_coordinated_turn():
    bank = math.radians(30)
    s, track, _ = _fly_fw(2, bank, 15.0, 0.0, 120)
    xs = np.array([t[0][0] for t in track[-600:]])
    ys = np.array([t[1][0] for t in track[-600:]])
    # least-squares circle fit
    A = np.c_[2 * xs, 2 * ys, np.ones_like(xs)]
    cx, cy, c = np.linalg.lstsq(A, xs ** 2 + ys ** 2, rcond=None)[0]
    r = math.sqrt(c + cx ** 2 + cy ** 2)
    expected = fw.turn_radius(15.0, bank)
    assert r == pytest.approx(expected, rel=0.03)


def test_bank_limit_caps_turn_radius():
    s, track, p = _fly_fw(1, math.radians(80), 15.0, 0.0, 5)
    assert abs(s.bank[0]) <= p.bank_max[0] + 1e-9


def test_never_below_min_airspeed_in_air_and_climb_limits():
    s, _, p = _fly_fw(3, 0.0, 0.0, 50.0, 20)
    assert np.all(s.airspeed >= p.v_min - 1e-9)
    assert np.all(s.vz <= p.climb_max + 1e-9)
    s, _, p = _fly_fw(3, 0.0, 99.0, -50.0, 10, z0=500)
    assert np.all(s.airspeed <= p.v_max + 1e-9)
    assert np.all(s.vz >= -p.sink_max - 1e-9)


def test_plane_takes_off_only_above_min_airspeed_and_touches_down():
    n = 1
    p = fw.FWParams.default(n)
    s = fw.FWState.on_ground([0.0], [0.0])
    c = fw.FWCommand(np.zeros(n), np.full(n, 15.0), np.full(n, 2.0), np.ones(n, bool))
    airborne_at = None
    for i in range(400):
        s = fw.step(s, c, p, 0.05)
        if s.airborne[0] and airborne_at is None:
            airborne_at = s.airspeed[0]
    assert airborne_at is not None and airborne_at >= p.v_min[0]
    c = fw.FWCommand(np.zeros(n), np.full(n, 12.0), np.full(n, -2.0), np.ones(n, bool))
    for _ in range(2000):
        s = fw.step(s, c, p, 0.05)
    assert not s.airborne[0] and s.z[0] == 0.0


def test_multirotor_hover_and_speed_limits():
    n = 2
    p = mr.MRParams.default(n)
    s = mr.MRState.on_ground(np.zeros(n), np.zeros(n))
    up = mr.MRCommand(np.zeros(n), np.zeros(n), np.full(n, 10.0), np.zeros(n), np.ones(n, bool))
    for _ in range(200):
        s = mr.step(s, up, p, 0.05)
        assert np.all(s.vz <= p.up_max + 1e-9)
    assert np.all(s.airborne) and np.all(s.z > 20)
    hover = mr.MRCommand(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n, bool))
    for _ in range(100):
        s = mr.step(s, hover, p, 0.05)
    z = s.z.copy()
    for _ in range(100):
        s = mr.step(s, hover, p, 0.05)
    assert np.allclose(s.z, z) and np.allclose(s.groundspeed, 0)
    fast = mr.MRCommand(np.full(n, 50.0), np.full(n, 50.0), np.zeros(n), np.zeros(n), np.ones(n, bool))
    s1 = mr.step(s, fast, p, 0.05)
    assert np.all(s1.groundspeed <= p.accel * 0.05 + 1e-9)     # acceleration limited
    for _ in range(200):
        s = mr.step(s, fast, p, 0.05)
    assert np.all(s.groundspeed <= p.speed_max + 1e-9)
    assert np.allclose(s.groundspeed, p.speed_max)


def test_battery_drain_and_phase_currents():
    b = B.BatteryState()
    cruise = B.phase_current("plane", True, True, 0.0)
    assert B.phase_current("plane", True, True, 3.0) > cruise > B.phase_current("plane", True, True, -3.0)
    assert B.phase_current("plane", False, False, 0.0) < 1.0
    minutes = b.capacity_mah / 1000 / cruise * 60
    assert 20 <= minutes <= 30
    v0 = b.voltage
    for _ in range(600):
        b = B.step(b, cruise, 1.0)
    assert b.remaining_pct == pytest.approx(100 - 600 * cruise / 3.6 / 50, abs=1)
    assert b.voltage < v0
    assert 0 < b.time_remaining_s < 30 * 60


def test_battery_monitor_thresholds_need_timer():
    b = B.BatteryState(consumed_mah=4700)   # ~6 %: below both voltage thresholds
    m = B.BatteryMonitor()
    m = B.monitor(m, b, 0.0, 14.4, 14.0)
    assert m.level == B.CHARGE_OK
    m = B.monitor(m, b, 5.0, 14.4, 14.0)
    assert m.level == B.CHARGE_OK
    m = B.monitor(m, b, 10.5, 14.4, 14.0)
    assert m.level == B.CHARGE_CRITICAL
    b2 = B.BatteryState(consumed_mah=4550)  # ~9 %: low only
    m2 = B.monitor(B.BatteryMonitor(), b2, 0.0, 14.4, 14.0)
    m2 = B.monitor(m2, b2, 11.0, 14.4, 14.0)
    assert m2.level == B.CHARGE_LOW
    failed = B.BatteryState(failed=True)
    assert B.monitor(m2, failed, 12.0, 14.4, 14.0).level == B.CHARGE_FAILED
    assert failed.remaining_pct == 0
