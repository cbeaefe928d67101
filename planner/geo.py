"""Local tangent-plane metres (x east, y north) about the mission's HOME, to and
from WGS84 degrees. Equirectangular: exact enough over the few kilometres a
mission spans (error well under a metre at 5 km)."""
from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass

EARTH_RADIUS = 6_378_137.0


@dataclass(frozen=True)
class GeoOrigin:
    lat: float
    lon: float
    alt: float  # AMSL metres

    def to_global(self, x: float, y: float) -> tuple[float, float]:
        """Local metres -> (lat, lon) degrees."""
        lat = self.lat + math.degrees(y / EARTH_RADIUS)
        lon = self.lon + math.degrees(x / self._east_radius)
        return lat, lon

    @functools.cached_property
    def _east_radius(self) -> float:
        """Metres per radian of longitude at the origin's latitude."""
        return EARTH_RADIUS * math.cos(math.radians(self.lat))

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        """(lat, lon) degrees -> local metres (x east, y north)."""
        y = math.radians(lat - self.lat) * EARTH_RADIUS
        x = math.radians(lon - self.lon) * EARTH_RADIUS * math.cos(math.radians(self.lat))
        return x, y

    def to_int(self, x: float, y: float) -> tuple[int, int]:
        """Local metres -> (lat, lon) in degE7, as MISSION_ITEM_INT carries them."""
        lat, lon = self.to_global(x, y)
        return round(lat * 1e7), round(lon * 1e7)

    def to_int_many(self, points: Iterable[tuple[float, float]]) -> list[tuple[int, int]]:
        """to_int of each point, the same arithmetic in one loop (a survey's
        items are most of the work of planning its mission)."""
        lat0, lon0, east, degrees = self.lat, self.lon, self._east_radius, math.degrees
        return [(round((lat0 + degrees(y / EARTH_RADIUS)) * 1e7), round((lon0 + degrees(x / east)) * 1e7))
                for x, y in points]
