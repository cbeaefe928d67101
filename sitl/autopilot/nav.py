"""Navigation targets and guidance laws.

The autopilot of each vehicle decides *what* to fly (a NavTarget); guidance turns
the targets of all vehicles of a type into physics commands at once (numpy).
Fixed wing: lateral track controller on the leg prev->next (L1-like: course =
leg bearing - atan(xtrack/L1)), loiter circles with radius/direction and a bank
feed-forward, altitude by a rate-limited P loop, glide slope for landing.
Multirotor: sqrt-controller position hold/goto, vertical take-off and landing.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


def _clip(a, lo, hi):
    """np.clip is slow on small arrays; this is the same for lo <= hi."""
    return np.minimum(np.maximum(a, lo), hi)

from ..physics.fixedwing import G, FWCommand, FWParams, FWState
from ..physics.multirotor import MRCommand, MRParams, MRState


class Kind(IntEnum):
    IDLE = 0      # on the ground, motors idle / braking
    LEG = 1       # fly the line a->b (copter: go to b), hold `alt`
    LOITER = 2    # circle centre b, radius, direction (copter: hover at b)
    TAKEOFF = 3   # plane: climb along `course`; copter: climb vertically at b
    LAND = 4      # plane: glide a->b from alt_a to 0; copter: descend at b


@dataclass
class NavTarget:
    kind: Kind = Kind.IDLE
    ax: float = 0.0
    ay: float = 0.0
    bx: float = 0.0
    by: float = 0.0
    alt: float = 0.0        # m above home
    alt_a: float = 0.0      # land: altitude at the approach fix a
    radius: float = 60.0
    direction: float = 1.0  # +1 clockwise, -1 counter-clockwise
    speed: float = 15.0     # airspeed (plane) / ground speed (copter) m/s
    course: float = 0.0     # takeoff course, rad
    throttle: bool = True   # False: disarmed / motors stopped


_FIELDS = ("kind", "ax", "ay", "bx", "by", "alt", "alt_a", "radius", "direction", "speed", "course", "throttle")


def pack(targets: list[NavTarget]) -> dict[str, np.ndarray]:
    """Column arrays from per-vehicle targets."""
    a = np.array([(t.kind, t.ax, t.ay, t.bx, t.by, t.alt, t.alt_a, t.radius, t.direction, t.speed,
                   t.course, t.throttle) for t in targets], dtype=float).reshape(-1, len(_FIELDS))
    out = {f: a[:, i] for i, f in enumerate(_FIELDS)}
    out["kind"] = out["kind"].astype(int)
    out["throttle"] = out["throttle"] > 0.5
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def wind_vector(speed: float, from_deg: float) -> tuple[float, float]:
    """(east, north) m/s of a wind of `speed` blowing FROM `from_deg` (meteorological)."""
    r = np.radians(from_deg)
    return (-speed * float(np.sin(r)), -speed * float(np.cos(r)))


def fixedwing(s: FWState, t: dict[str, np.ndarray], p: FWParams, wind: tuple[float, float] = (0.0, 0.0)) -> FWCommand:
    """Guidance for all planes. With wind the course error uses the ground track, so the
    plane crabs along its legs as an L1 controller does."""
    kind = t["kind"]
    v = np.maximum(s.airspeed, p.v_min)
    l1 = np.maximum(2.5 * v, 30.0)

    # --- leg tracking (LEG and LAND) ---
    dx, dy = t["bx"] - t["ax"], t["by"] - t["ay"]
    L = np.hypot(dx, dy)
    ok = L > 1.0
    ux = np.where(ok, dx / np.maximum(L, 1e-9), 0.0)
    uy = np.where(ok, dy / np.maximum(L, 1e-9), 1.0)
    ex, ey = s.x - t["ax"], s.y - t["ay"]
    along = ex * ux + ey * uy
    xtrack = ex * uy - ey * ux            # > 0: right of track
    leg_course = np.arctan2(ux, uy) - np.arctan(xtrack / l1)
    direct = np.arctan2(t["bx"] - s.x, t["by"] - s.y)
    course_leg = np.where(ok, leg_course, direct)

    # --- loiter circle ---
    rx, ry = s.x - t["bx"], s.y - t["by"]
    r = np.hypot(rx, ry)
    R = np.maximum(t["radius"], 1.0)
    theta = np.arctan2(rx, ry)
    dirn = np.where(t["direction"] >= 0, 1.0, -1.0)
    course_loiter = theta + dirn * (np.pi / 2 + np.arctan((r - R) / (0.5 * l1)))
    ff_rate = np.where(r < 2 * R, dirn * v / R, 0.0)

    is_leg = (kind == Kind.LEG) | (kind == Kind.LAND)
    is_loiter = kind == Kind.LOITER
    course = np.where(is_leg, course_leg, np.where(is_loiter, course_loiter, t["course"]))
    track = s.heading
    if wind[0] or wind[1]:
        vh0 = np.sqrt(np.maximum(s.airspeed ** 2 - s.vz ** 2, 0.0))
        wx, wy = np.where(s.airborne, wind[0], 0.0), np.where(s.airborne, wind[1], 0.0)
        gx, gy = vh0 * np.sin(s.heading) + wx, vh0 * np.cos(s.heading) + wy
        track = np.where(np.hypot(gx, gy) > 1.0, np.arctan2(gx, gy), s.heading)
    rate = 0.6 * _wrap(course - track) + np.where(is_loiter, ff_rate, 0.0)
    bank = np.arctan(rate * v / G)

    # --- vertical ---
    vz = 0.4 * (t["alt"] - s.z)
    s_frac = _clip(along / np.maximum(L, 1.0), 0.0, 1.0)
    glide_alt = t["alt_a"] * (1.0 - s_frac)
    vz_ff = -v * t["alt_a"] / np.maximum(L, 1.0)
    vz_land = np.where(s.z < 3.0, -0.6, vz_ff + 0.4 * (glide_alt - s.z))
    is_land = kind == Kind.LAND
    is_to = kind == Kind.TAKEOFF
    vz = np.where(is_land, vz_land, np.where(is_to, np.minimum(p.climb_max, 0.5 * (t["alt"] - s.z) + 1.0), vz))
    vz = np.where(is_to & ~s.airborne, 1.0, vz)
    bank = np.where(is_to & (s.z < 10.0), 0.0, bank)   # wings level on the climb-out

    idle = kind == Kind.IDLE
    on_ground_land = is_land & ~s.airborne
    speed = np.where(idle | on_ground_land, 0.0, t["speed"])
    throttle = t["throttle"] & ~idle & ~on_ground_land
    return FWCommand(bank=np.where(idle, 0.0, bank), airspeed=speed, vz=np.where(idle, 0.0, vz),
                     throttle=throttle)


def multirotor(s: MRState, t: dict[str, np.ndarray], p: MRParams, land_speed: np.ndarray,
               wind: tuple[float, float] = (0.0, 0.0)) -> MRCommand:
    """Guidance for all copters: a ground-velocity demand, flown as air velocity = demand - wind
    (the position controller's wind compensation), so upwind legs are slower at speed_max."""
    kind = t["kind"]
    dx, dy = t["bx"] - s.x, t["by"] - s.y
    d = np.hypot(dx, dy)
    spd = np.minimum(np.minimum(t["speed"], p.speed_max), np.minimum(np.sqrt(2 * 0.8 * p.accel * d), 1.0 * d))
    vx = np.where(d > 1e-6, dx / np.maximum(d, 1e-9) * spd, 0.0)
    vy = np.where(d > 1e-6, dy / np.maximum(d, 1e-9) * spd, 0.0)
    vz = _clip(1.0 * (t["alt"] - s.z), -p.down_max, p.up_max)
    # land: fast down high up, LAND_SPEED in the last 10 m; only once over the spot
    vz_land = np.where(s.z > 10.0, -p.down_max, -land_speed)
    vz_land = np.where(d > 2.0, 0.0, vz_land)
    is_land = kind == Kind.LAND
    vz = np.where(is_land, vz_land, vz)
    idle = (kind == Kind.IDLE) | ~t["throttle"]
    # yaw toward travel when moving, otherwise hold
    moving = spd > 1.0
    yaw = np.where(moving, np.arctan2(vx, vy), s.yaw)
    if wind[0] or wind[1]:
        vx = vx - np.where(s.airborne, wind[0], 0.0)
        vy = vy - np.where(s.airborne, wind[1], 0.0)
    return MRCommand(vx=np.where(idle, 0.0, vx), vy=np.where(idle, 0.0, vy),
                     vz=np.where(idle, -1.0, vz), yaw=yaw, motors=~idle)
