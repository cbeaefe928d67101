"""Scalar twins of the vectorised guidance and physics, for small fleets.

numpy pays ~1 us per operation whatever the array size, and one substep of
guidance + physics is ~150 operations: for one vehicle at 100x (2000 substeps
per wall second) that alone is a core. These functions compute the same thing
for one vehicle with plain floats and `math` (bit-for-bit up to libm vs numpy
rounding of sin/atan/...), and the fleet uses them below SCALAR_MAX vehicles of
a type. Keep them line for line with nav.fixedwing / fixedwing.step /
nav.multirotor / multirotor.step: tests/test_sitl_scalar.py checks they agree.

State tuples: plane (x, y, z, heading, airspeed, bank, vz, airborne), copter
(x, y, z, vx, vy, vz, yaw, airborne), in FWState / MRState field order.
"""
from __future__ import annotations

from math import atan, atan2, cos, hypot, pi, sin, sqrt, tan

from .physics.fixedwing import G

SCALAR_MAX = 16         # vehicles of one type up to which the scalar path is cheaper (crossover ~25)
IDLE, LEG, LOITER, TAKEOFF, LAND = 0, 1, 2, 3, 4     # nav.Kind as plain ints
TWO_PI = 2 * pi


def _clip(a: float, lo: float, hi: float) -> float:
    return min(max(a, lo), hi)


def fw_guidance(s: tuple, t, p: tuple) -> tuple:
    """nav.fixedwing for one plane: s state tuple, t NavTarget, p (v_min, v_max,
    bank_max, roll_rate, climb_max, sink_max) -> (bank, airspeed, vz, throttle)."""
    x, y, z, heading, airspeed, _bank, _vz, airborne = s
    v_min, climb_max = p[0], p[4]
    kind = int(t.kind)
    v = max(airspeed, v_min)
    l1 = max(2.5 * v, 30.0)

    # --- leg tracking (LEG and LAND) ---
    dx, dy = t.bx - t.ax, t.by - t.ay
    L = hypot(dx, dy)
    ok = L > 1.0
    ux = dx / max(L, 1e-9) if ok else 0.0
    uy = dy / max(L, 1e-9) if ok else 1.0
    ex, ey = x - t.ax, y - t.ay
    along = ex * ux + ey * uy
    xtrack = ex * uy - ey * ux
    if ok:
        course_leg = atan2(ux, uy) - atan(xtrack / l1)
    else:
        course_leg = atan2(t.bx - x, t.by - y)

    is_leg = kind == LEG or kind == LAND
    is_loiter = kind == LOITER
    ff = 0.0
    if is_leg:
        course = course_leg
    elif is_loiter:
        # --- loiter circle ---
        rx, ry = x - t.bx, y - t.by
        r = hypot(rx, ry)
        R = max(t.radius, 1.0)
        dirn = 1.0 if t.direction >= 0 else -1.0
        course = atan2(rx, ry) + dirn * (pi / 2 + atan((r - R) / (0.5 * l1)))
        ff = dirn * v / R if r < 2 * R else 0.0
    else:
        course = t.course
    rate = 0.6 * ((course - heading + pi) % TWO_PI - pi) + ff
    bank = atan(rate * v / G)

    # --- vertical ---
    is_land = kind == LAND
    is_to = kind == TAKEOFF
    if is_land:
        if z < 3.0:
            vz = -0.6
        else:
            Lg = max(L, 1.0)
            s_frac = _clip(along / Lg, 0.0, 1.0)
            vz = -v * t.alt_a / Lg + 0.4 * (t.alt_a * (1.0 - s_frac) - z)
    elif is_to:
        vz = min(climb_max, 0.5 * (t.alt - z) + 1.0)
    else:
        vz = 0.4 * (t.alt - z)
    if is_to and not airborne:
        vz = 1.0
    if is_to and z < 10.0:
        bank = 0.0

    idle = kind == IDLE
    stopped = idle or (is_land and not airborne)
    throttle = float(t.throttle) > 0.5 and not stopped
    return (0.0 if idle else bank, 0.0 if stopped else float(t.speed), 0.0 if idle else vz, throttle)


def fw_step(s: tuple, c: tuple, p: tuple, accel: float, ground_decel: float, vz_accel: float,
            dt: float) -> tuple:
    """fixedwing.step for one plane: c = (bank, airspeed, vz, throttle)."""
    x, y, z, heading, airspeed, bank0, vz0, air = s
    c_bank, c_airspeed, c_vz, c_throttle = c
    v_min, v_max, bank_max, roll_rate, climb_max, sink_max = p
    bank_cmd = _clip(c_bank, -bank_max, bank_max)
    dbank = _clip(bank_cmd - bank0, -roll_rate * dt, roll_rate * dt)
    bank = _clip(bank0 + dbank, -bank_max, bank_max) if air else 0.0

    v_tgt = c_airspeed if (c_throttle or air) else 0.0
    dv = _clip(v_tgt - airspeed, -(accel if air else ground_decel) * dt, accel * dt)
    v = airspeed + dv
    v = _clip(v, v_min, v_max) if air else _clip(v, 0.0, v_max)

    air2 = air or (v >= v_min and c_vz > 0.0 and c_throttle)

    vz_cmd = _clip(c_vz, -sink_max, climb_max)
    dvz = _clip(vz_cmd - vz0, -vz_accel * dt, vz_accel * dt)
    vz = vz0 + dvz if air2 else 0.0

    hdg_rate = G * tan(bank) / max(v, 1.0) if air2 else 0.0
    heading = (heading + hdg_rate * dt) % TWO_PI
    vh = sqrt(max(v * v - vz * vz, 0.0))
    x = x + vh * sin(heading) * dt
    y = y + vh * cos(heading) * dt
    z = z + vz * dt

    touchdown = air2 and z <= 0.0 and vz <= 0.0
    z = max(z, 0.0)
    air3 = air2 and not touchdown
    return (x, y, z, heading, v, bank if air3 else 0.0, vz if air3 else 0.0, air3)


def fw_kin(s: tuple) -> tuple:
    """Fleet._kin_planes for one plane: the Kin fields."""
    x, y, z, heading, airspeed, bank, vz, air = s
    vh = sqrt(max(airspeed * airspeed - vz * vz, 0.0))
    rate = G * tan(bank) / max(airspeed, 1.0) if air else 0.0
    return (x, y, z, vh * sin(heading), vh * cos(heading), vz, heading, airspeed, air, bank,
            atan2(vz, max(airspeed, 1.0)), rate)


def mr_guidance(s: tuple, t, p: tuple, land_speed: float) -> tuple:
    """nav.multirotor for one copter: p (speed_max, up_max, down_max, accel)
    -> (vx, vy, vz, yaw, motors)."""
    x, y, z, _vx, _vy, _vz, yaw0, _air = s
    speed_max, up_max, down_max, accel = p
    kind = int(t.kind)
    dx, dy = t.bx - x, t.by - y
    d = hypot(dx, dy)
    spd = min(min(t.speed, speed_max), min(sqrt(2 * 0.8 * accel * d), 1.0 * d))
    if d > 1e-6:
        dd = max(d, 1e-9)
        vx, vy = dx / dd * spd, dy / dd * spd
    else:
        vx = vy = 0.0
    if kind == LAND:
        vz = 0.0 if d > 2.0 else (-down_max if z > 10.0 else -land_speed)
    else:
        vz = _clip(1.0 * (t.alt - z), -down_max, up_max)
    idle = kind == IDLE or not float(t.throttle) > 0.5
    yaw = atan2(vx, vy) if spd > 1.0 else yaw0
    if idle:
        return (0.0, 0.0, -1.0, yaw, False)
    return (vx, vy, vz, yaw, True)


def mr_step(s: tuple, c: tuple, p: tuple, accel_z: float, yaw_rate: float, dt: float) -> tuple:
    """multirotor.step for one copter: c = (vx, vy, vz, yaw, motors)."""
    x, y, z, vx0, vy0, vz0, yaw0, airborne = s
    c_vx, c_vy, c_vz, c_yaw, motors = c
    speed_max, up_max, down_max, accel = p
    cs = hypot(c_vx, c_vy)
    k = speed_max / max(cs, 1e-9) if cs > speed_max else 1.0
    dvx, dvy = c_vx * k - vx0, c_vy * k - vy0
    dmag = hypot(dvx, dvy)
    lim = accel * dt
    kk = lim / max(dmag, 1e-9) if dmag > lim else 1.0
    vx, vy = vx0 + dvx * kk, vy0 + dvy * kk

    vz_cmd = _clip(c_vz, -down_max, up_max) if motors else -down_max
    vz = vz0 + _clip(vz_cmd - vz0, -accel_z * dt, accel_z * dt)

    air = airborne or (motors and vz > 0.0)
    if not air:
        vx = vy = vz = 0.0

    dyaw = (c_yaw - yaw0 + pi) % TWO_PI - pi
    yaw = (yaw0 + _clip(dyaw, -yaw_rate * dt, yaw_rate * dt)) % TWO_PI
    x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
    touchdown = air and z <= 0.0 and vz <= 0.0
    air2 = air and not touchdown
    z = max(z, 0.0)
    if not air2:
        return (x, y, z, 0.0, 0.0, 0.0, yaw, False)
    return (x, y, z, vx, vy, vz, yaw, True)


def mr_kin(s: tuple) -> tuple:
    """Fleet._kin_copters for one copter: the Kin fields."""
    x, y, z, vx, vy, vz, yaw, air = s
    return (x, y, z, vx, vy, vz, yaw, hypot(vx, vy), air, _clip(vx * 0.02, -0.3, 0.3), 0.0, 0.0)
