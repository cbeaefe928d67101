"""The scalar twins (sitl.scalar, used for small fleets) compute what the
vectorised guidance and physics compute: on random inputs, and over a whole
flight of a fleet stepped one way and the other."""
import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl import scalar as S
from sitl.autopilot import nav
from sitl.fleet import Fleet
from sitl.geo import Geo
from sitl.physics import fixedwing as fw
from sitl.physics import multirotor as mr
from sitl.testing import FakeGCS

N = 400


def _targets(rng, n):
    return [nav.NavTarget(nav.Kind(int(rng.integers(0, 5))), *rng.uniform(-500, 500, 4),
                          float(rng.choice([0.0, 2.0, 30.0, 120.0])), float(rng.uniform(0, 60)),
                          float(rng.uniform(-5, 150)), float(rng.choice([-1.0, 1.0])), float(rng.uniform(0, 25)),
                          float(rng.uniform(-4, 4)), bool(rng.random() < 0.8)) for _ in range(n)]


def _close(a, b):
    assert np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-9, atol=1e-9)


def test_fixedwing_guidance_and_step_match_numpy():
    rng = np.random.default_rng(7)
    s = fw.FWState(rng.uniform(-600, 600, N), rng.uniform(-600, 600, N), rng.choice([0.0, 2.0, 8.0, 80.0], N),
                   rng.uniform(0, 2 * np.pi, N), rng.uniform(0, 26, N), rng.uniform(-0.8, 0.8, N),
                   rng.uniform(-5, 5, N), rng.random(N) < 0.6)
    p = fw.FWParams(rng.uniform(8, 12, N), rng.uniform(20, 30, N), rng.uniform(0.5, 0.9, N), rng.uniform(0.5, 1.5, N),
                    rng.uniform(3, 6, N), rng.uniform(3, 6, N))
    tg = _targets(rng, N)
    cmd = nav.fixedwing(s, nav.pack(tg), p)
    out = fw.step(s, cmd, p, 0.05)
    cols = [a.tolist() for a in (s.x, s.y, s.z, s.heading, s.airspeed, s.bank, s.vz, s.airborne)]
    pcols = [a.tolist() for a in (p.v_min, p.v_max, p.bank_max, p.roll_rate, p.climb_max, p.sink_max)]
    for i in range(N):
        st, pr = tuple(c[i] for c in cols), tuple(c[i] for c in pcols)
        c = S.fw_guidance(st, tg[i], pr)
        _close(c[:3], (cmd.bank[i], cmd.airspeed[i], cmd.vz[i]))
        assert c[3] == bool(cmd.throttle[i])
        nxt = S.fw_step(st, (float(cmd.bank[i]), float(cmd.airspeed[i]), float(cmd.vz[i]), bool(cmd.throttle[i])),
                        pr, p.accel, p.ground_decel, p.vz_accel, 0.05)
        _close(nxt[:7], [a[i] for a in (out.x, out.y, out.z, out.heading, out.airspeed, out.bank, out.vz)])
        assert nxt[7] == bool(out.airborne[i])


def test_multirotor_guidance_and_step_match_numpy():
    rng = np.random.default_rng(11)
    s = mr.MRState(rng.uniform(-600, 600, N), rng.uniform(-600, 600, N), rng.choice([0.0, 5.0, 40.0], N),
                   rng.uniform(-12, 12, N), rng.uniform(-12, 12, N), rng.uniform(-3, 3, N),
                   rng.uniform(0, 2 * np.pi, N), rng.random(N) < 0.6)
    p = mr.MRParams(rng.uniform(5, 12, N), rng.uniform(1, 3, N), rng.uniform(1, 3, N), rng.uniform(1, 4, N))
    land = rng.uniform(0.3, 1.0, N)
    tg = _targets(rng, N)
    for t in tg[::7]:                        # near the target too (d <= 2, d ~ 0)
        t.bx, t.by = 0.0, 0.0
    for i in range(0, N, 7):
        s.x[i], s.y[i] = rng.uniform(-1, 1, 2) * (10.0 ** -rng.integers(0, 8))
    cmd = nav.multirotor(s, nav.pack(tg), p, land)
    out = mr.step(s, cmd, p, 0.05)
    cols = [a.tolist() for a in (s.x, s.y, s.z, s.vx, s.vy, s.vz, s.yaw, s.airborne)]
    pcols = [a.tolist() for a in (p.speed_max, p.up_max, p.down_max, p.accel)]
    for i in range(N):
        st, pr = tuple(c[i] for c in cols), tuple(c[i] for c in pcols)
        c = S.mr_guidance(st, tg[i], pr, float(land[i]))
        _close(c[:4], (cmd.vx[i], cmd.vy[i], cmd.vz[i], cmd.yaw[i]))
        assert c[4] == bool(cmd.motors[i])
        nxt = S.mr_step(st, (float(cmd.vx[i]), float(cmd.vy[i]), float(cmd.vz[i]), float(cmd.yaw[i]),
                             bool(cmd.motors[i])), pr, p.accel_z, p.yaw_rate, 0.05)
        _close(nxt[:7], [a[i] for a in (out.x, out.y, out.z, out.vx, out.vy, out.vz, out.yaw)])
        assert nxt[7] == bool(out.airborne[i])


def _fly(scalar_max):
    fleet = Fleet(Geo(43.5645, 1.4790, 150.0), ["fixedwing", "multirotor", "fixedwing", "multirotor"])
    fleet.scalar_max = scalar_max
    g = FakeGCS()
    for v in fleet.vehicles:
        mode = 13 if v.is_plane else 4                         # TAKEOFF / GUIDED
        for m in (mav.MAVLink_set_mode_message(v.sysid, 1, mode),
                  mav.MAVLink_command_long_message(v.sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                  mav.MAVLink_command_long_message(v.sysid, 1, 22, 0, 0, 0, 0, 0, 0, 0, 25.0)):
            v.handle(g.wire(m), fleet.t)
    track = []
    for t in range(1, 61):
        fleet.advance_to(float(t))
        track.append([tuple(v.ap.kin.__dict__.values()) for v in fleet.vehicles])
    return track


@pytest.mark.parametrize("small", [2])
def test_fleet_flies_the_same_with_either_path(small):
    vec, sca = _fly(0), _fly(small)
    assert any(k[8] for k in vec[-1]), "nobody took off: the scenario is broken"
    for a, b in zip(vec, sca):
        _close([x for row in a for x in row], [x for row in b for x in row])
