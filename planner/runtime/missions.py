"""Turns plans into MAVLink missions: the standby circle (Algorithm 3 step 2),
survey lanes (from the first lane not yet flown), and the landing sequence
through the paper's AF and TD points, which every mission carries after a
DO_LAND_START so that a failing aircraft can land itself."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..coverage import Lane
from ..geo import GeoOrigin
from ..link.wire import MAV, MissionItem
from ..mission.model import AircraftSpec, AircraftType, Mission
from ..profiles import AutopilotProfile

TAKEOFF_ALTITUDE = 40.0


@dataclass(frozen=True)
class PlannedMission:
    items: tuple[MissionItem, ...]
    loiter_seq: int                    # the standby circle
    lane_end_seq: dict[int, int] = field(default_factory=dict)   # seq -> lane index
    first_seq: int = 1
    altitude: float = 0.0              # a task's flight altitude (TCAS brings it back there)

    def __len__(self) -> int:
        return len(self.items)


class MissionBuilder:
    def __init__(self, mission: Mission, origin: GeoOrigin) -> None:
        self.mission = mission
        self.origin = origin
        # Every mission of an aircraft ends with the same standby circle and
        # landing (items are immutable): built once, with its first mission.
        self._tails: dict[str, tuple[MissionItem, ...]] = {}
        self._home: MissionItem | None = None

    def _at(self, command: int, x: float, y: float, alt: float, **params: float) -> MissionItem:
        lat, lon = self.origin.to_int(x, y)
        return MissionItem.quick(command, x=lat, y=lon, z=alt, **params)

    def home_item(self) -> MissionItem:
        if self._home is None:
            self._home = self._at(MAV.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0)
        return self._home

    def _standby_and_landing(self, spec: AircraftSpec) -> list[MissionItem]:
        tail = self._tails.get(spec.name)
        if tail is None:
            tail = self._tails[spec.name] = tuple(self._build_standby_and_landing(spec))
        return list(tail)

    def _build_standby_and_landing(self, spec: AircraftSpec) -> list[MissionItem]:
        m = self.mission
        wp = m.waypoint(spec.standby)
        alt = wp.alt if wp.alt > 0 else m.cruise_altitude
        items = [self._at(MAV.MAV_CMD_NAV_LOITER_UNLIM, wp.x, wp.y, alt, param3=m.loiter_radius)]
        if spec.type is AircraftType.FIXED_WING and m.landing_touchdown:
            td = m.waypoint(m.landing_touchdown)
            items.append(self._at(MAV.MAV_CMD_DO_LAND_START, td.x, td.y, 0.0))
            if m.landing_approach:
                af = m.waypoint(m.landing_approach)
                items.append(self._at(MAV.MAV_CMD_NAV_WAYPOINT, af.x, af.y, af.alt))
            items.append(self._at(MAV.MAV_CMD_NAV_LAND, td.x, td.y, 0.0))
        return items

    def _wrap(self, profile: AutopilotProfile, body: list[MissionItem],
              loiter_index: int, lane_ends: dict[int, int], altitude: float = 0.0) -> PlannedMission:
        items = profile.wrap_mission(self.home_item(), body)
        offset = profile.first_item()
        return PlannedMission(tuple(items), loiter_index + offset,
                              {i + offset: lane for i, lane in lane_ends.items()}, offset, altitude)

    def standby(self, spec: AircraftSpec, profile: AutopilotProfile,
                takeoff: bool) -> PlannedMission:
        body: list[MissionItem] = []
        if takeoff:
            body.append(MissionItem(MAV.MAV_CMD_NAV_TAKEOFF, param1=15.0, z=TAKEOFF_ALTITUDE))
        loiter_index = len(body)
        body += self._standby_and_landing(spec)
        return self._wrap(profile, body, loiter_index, {})

    def inspect(self, spec: AircraftSpec, profile: AutopilotProfile, point: tuple[float, float],
                altitude: float, duration: float) -> PlannedMission:
        """Fly to the point and hover (or circle) there for `duration` s; the
        hover item's MISSION_ITEM_REACHED is the task's one "lane" done."""
        body = [self._at(MAV.MAV_CMD_NAV_WAYPOINT, *point, altitude),
                self._at(MAV.MAV_CMD_NAV_LOITER_TIME, *point, altitude, param1=duration)]
        lane_ends = {1: 0}
        loiter_index = len(body)
        body += self._standby_and_landing(spec)
        return self._wrap(profile, body, loiter_index, lane_ends, altitude)

    def survey(self, spec: AircraftSpec, profile: AutopilotProfile, lanes: list[Lane],
               from_lane: int, altitude: float) -> PlannedMission:
        flown = lanes[from_lane:]
        ends = self.origin.to_int_many([p for lane in flown for p in (lane.start, lane.end)])
        body = MissionItem.at_each(MAV.MAV_CMD_NAV_WAYPOINT, ends, altitude)
        lane_ends = {2 * k + 1: lane.index for k, lane in enumerate(flown)}   # item -> lane it ends
        loiter_index = len(body)
        body += self._standby_and_landing(spec)
        return self._wrap(profile, body, loiter_index, lane_ends, altitude)
