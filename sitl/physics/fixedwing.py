"""Point-mass fixed-wing model, vectorised over all planes of a fleet.

Coordinated turns (heading rate = g*tan(bank)/V), bank and roll-rate limits,
airspeed kept inside [min, max] whenever airborne (a plane cannot hover),
climb/sink limits, and a ground state for take-off roll and roll-out.
`step` is pure: it returns a new state and never mutates its inputs.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


def _clip(a, lo, hi):
    """np.clip is slow on small arrays; this is the same for lo <= hi."""
    return np.minimum(np.maximum(a, lo), hi)

G = 9.80665


def _arr(n: int, v: float = 0.0) -> np.ndarray:
    return np.full(n, v, dtype=float)


@dataclass(frozen=True)
class FWParams:
    """Per-vehicle limits (arrays so a param change on one plane affects only it)."""
    v_min: np.ndarray
    v_max: np.ndarray
    bank_max: np.ndarray      # rad
    roll_rate: np.ndarray     # rad/s
    climb_max: np.ndarray     # m/s
    sink_max: np.ndarray      # m/s (positive number)
    accel: float = 2.0        # m/s^2 airspeed change
    ground_decel: float = 3.0 # m/s^2 braking on roll-out
    vz_accel: float = 3.0     # m/s^2

    @staticmethod
    def default(n: int) -> "FWParams":
        return FWParams(_arr(n, 10.0), _arr(n, 25.0), _arr(n, np.radians(45.0)),
                        _arr(n, np.radians(60.0)), _arr(n, 5.0), _arr(n, 5.0))


@dataclass(frozen=True)
class FWState:
    x: np.ndarray         # east m
    y: np.ndarray         # north m
    z: np.ndarray         # up m above home ground
    heading: np.ndarray   # rad, clockwise from north (course; no wind)
    airspeed: np.ndarray  # m/s
    bank: np.ndarray      # rad, positive = right wing down (turning right)
    vz: np.ndarray        # m/s up
    airborne: np.ndarray  # bool

    @staticmethod
    def on_ground(x, y, heading=None) -> "FWState":
        x = np.asarray(x, dtype=float)
        n = x.size
        return FWState(x.copy(), np.asarray(y, dtype=float).copy(), _arr(n),
                       _arr(n) if heading is None else np.asarray(heading, dtype=float).copy(),
                       _arr(n), _arr(n), _arr(n), np.zeros(n, dtype=bool))

    @property
    def heading_rate(self) -> np.ndarray:
        return np.where(self.airborne, G * np.tan(self.bank) / np.maximum(self.airspeed, 1.0), 0.0)

    @property
    def pitch(self) -> np.ndarray:
        return np.arctan2(self.vz, np.maximum(self.airspeed, 1.0))


@dataclass(frozen=True)
class FWCommand:
    bank: np.ndarray      # desired bank rad
    airspeed: np.ndarray  # desired airspeed m/s (0 on the ground to stop)
    vz: np.ndarray        # desired climb rate m/s
    throttle: np.ndarray  # bool: engine running (False = idle on ground, glide in air)


def step(s: FWState, c: FWCommand, p: FWParams, dt: float, wind: tuple[float, float] = (0.0, 0.0)) -> FWState:
    """Advance all planes by dt seconds (dt <= ~0.05 s for good turn fidelity).
    `wind` (east, north m/s, the direction it blows to) drifts planes that are airborne:
    heading and airspeed are air-relative, position moves with air velocity + wind."""
    air = s.airborne
    bank_cmd = _clip(c.bank, -p.bank_max, p.bank_max)
    dbank = _clip(bank_cmd - s.bank, -p.roll_rate * dt, p.roll_rate * dt)
    bank = np.where(air, _clip(s.bank + dbank, -p.bank_max, p.bank_max), 0.0)

    v_tgt = np.where(c.throttle | air, c.airspeed, 0.0)
    dv = _clip(v_tgt - s.airspeed, -np.where(air, p.accel, p.ground_decel) * dt, p.accel * dt)
    v = s.airspeed + dv
    v = np.where(air, _clip(v, p.v_min, p.v_max), _clip(v, 0.0, p.v_max))

    # lift-off once fast enough and asked to climb
    liftoff = (~air) & (v >= p.v_min) & (c.vz > 0.0) & c.throttle
    air2 = air | liftoff

    vz_cmd = _clip(c.vz, -p.sink_max, p.climb_max)
    dvz = _clip(vz_cmd - s.vz, -p.vz_accel * dt, p.vz_accel * dt)
    vz = np.where(air2, s.vz + dvz, 0.0)

    hdg_rate = np.where(air2, G * np.tan(bank) / np.maximum(v, 1.0), 0.0)
    heading = np.mod(s.heading + hdg_rate * dt, 2 * np.pi)
    vh = np.sqrt(np.maximum(v * v - vz * vz, 0.0))
    x = s.x + (vh * np.sin(heading) + np.where(air2, wind[0], 0.0)) * dt
    y = s.y + (vh * np.cos(heading) + np.where(air2, wind[1], 0.0)) * dt
    z = s.z + vz * dt

    touchdown = air2 & (z <= 0.0) & (vz <= 0.0)
    z = np.maximum(z, 0.0)
    air3 = air2 & ~touchdown
    vz = np.where(air3, vz, 0.0)
    bank = np.where(air3, bank, 0.0)
    return FWState(x, y, z, heading, v, bank, vz, air3)


def turn_radius(v: float, bank: float) -> float:
    """Steady coordinated-turn radius V^2/(g tan phi), for guidance and tests."""
    return v * v / (G * np.tan(bank))
