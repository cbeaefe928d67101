"""Local ENU metres (x east, y north, z up from home) <-> lat/lon/alt.

Equirectangular projection about a home point: exact enough over the few km a
mission covers, and vectorises trivially with numpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EARTH_RADIUS = 6378137.0


@dataclass(frozen=True)
class Geo:
    lat0: float
    lon0: float
    alt0: float  # AMSL metres of the origin (ground level everywhere: flat world)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_k_lat", math.radians(1.0) * EARTH_RADIUS)
        object.__setattr__(self, "_k_lon", math.radians(1.0) * EARTH_RADIUS * math.cos(math.radians(self.lat0)))

    def to_latlon(self, x, y):
        """ENU metres -> (lat deg, lon deg); works on scalars and arrays."""
        return self.lat0 + np.asarray(y) / self._k_lat, self.lon0 + np.asarray(x) / self._k_lon

    def to_enu(self, lat, lon):
        """(lat deg, lon deg) -> (x east m, y north m)."""
        return (np.asarray(lon) - self.lon0) * self._k_lon, (np.asarray(lat) - self.lat0) * self._k_lat

    def to_e7(self, x: float, y: float) -> tuple[int, int]:
        """Scalar fast path (telemetry runs this for every position message)."""
        return (int(round((self.lat0 + y / self._k_lat) * 1e7)), int(round((self.lon0 + x / self._k_lon) * 1e7)))

    def from_e7(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        x, y = self.to_enu(lat_e7 * 1e-7, lon_e7 * 1e-7)
        return float(x), float(y)
