"""Point-mass multirotor model, vectorised over all copters of a fleet.

Velocity tracking with horizontal/vertical acceleration and speed limits, yaw
rate limit, hover by commanding zero velocity, ground contact. Pure `step`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _clip(a, lo, hi):
    """np.clip is slow on small arrays; this is the same for lo <= hi."""
    return np.minimum(np.maximum(a, lo), hi)


def _arr(n: int, v: float = 0.0) -> np.ndarray:
    return np.full(n, v, dtype=float)


@dataclass(frozen=True)
class MRParams:
    speed_max: np.ndarray   # horizontal m/s (WPNAV_SPEED)
    up_max: np.ndarray      # m/s (WPNAV_SPEED_UP)
    down_max: np.ndarray    # m/s positive (WPNAV_SPEED_DN)
    accel: np.ndarray       # horizontal m/s^2 (WPNAV_ACCEL)
    accel_z: float = 2.5
    yaw_rate: float = np.radians(90.0)

    @staticmethod
    def default(n: int) -> "MRParams":
        return MRParams(_arr(n, 10.0), _arr(n, 2.5), _arr(n, 1.5), _arr(n, 2.5))


@dataclass(frozen=True)
class MRState:
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    yaw: np.ndarray        # rad clockwise from north
    airborne: np.ndarray   # bool

    @staticmethod
    def on_ground(x, y, yaw=None) -> "MRState":
        x = np.asarray(x, dtype=float)
        n = x.size
        return MRState(x.copy(), np.asarray(y, dtype=float).copy(), _arr(n), _arr(n), _arr(n), _arr(n),
                       _arr(n) if yaw is None else np.asarray(yaw, dtype=float).copy(),
                       np.zeros(n, dtype=bool))

    @property
    def groundspeed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)


@dataclass(frozen=True)
class MRCommand:
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    yaw: np.ndarray
    motors: np.ndarray  # bool: armed and spinning


def step(s: MRState, c: MRCommand, p: MRParams, dt: float, wind: tuple[float, float] = (0.0, 0.0)) -> MRState:
    """Advance all copters by dt seconds. vx/vy are air-relative (speed_max limits airspeed);
    airborne copters move with air velocity + `wind` (east, north m/s)."""
    # clamp commanded horizontal speed, then accel-limit the change (as a vector)
    cs = np.hypot(c.vx, c.vy)
    k = np.where(cs > p.speed_max, p.speed_max / np.maximum(cs, 1e-9), 1.0)
    cvx, cvy = c.vx * k, c.vy * k
    dvx, dvy = cvx - s.vx, cvy - s.vy
    dmag = np.hypot(dvx, dvy)
    lim = p.accel * dt
    kk = np.where(dmag > lim, lim / np.maximum(dmag, 1e-9), 1.0)
    vx, vy = s.vx + dvx * kk, s.vy + dvy * kk

    vz_cmd = np.where(c.motors, _clip(c.vz, -p.down_max, p.up_max), -p.down_max)
    vz = s.vz + _clip(vz_cmd - s.vz, -p.accel_z * dt, p.accel_z * dt)

    air = s.airborne | (c.motors & (vz > 0.0))
    vx = np.where(air, vx, 0.0)
    vy = np.where(air, vy, 0.0)
    vz = np.where(air, vz, 0.0)

    dyaw = np.mod(c.yaw - s.yaw + np.pi, 2 * np.pi) - np.pi
    yaw = np.mod(s.yaw + _clip(dyaw, -p.yaw_rate * dt, p.yaw_rate * dt), 2 * np.pi)
    x = s.x + (vx + np.where(air, wind[0], 0.0)) * dt
    y = s.y + (vy + np.where(air, wind[1], 0.0)) * dt
    z = s.z + vz * dt
    touchdown = air & (z <= 0.0) & (vz <= 0.0)
    air2 = air & ~touchdown
    z = np.maximum(z, 0.0)
    return MRState(x, y, z, np.where(air2, vx, 0.0), np.where(air2, vy, 0.0),
                   np.where(air2, vz, 0.0), yaw, air2)
