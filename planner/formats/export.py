"""Missions out to the tools operators use: each aircraft's planned mission
as QGroundControl `.plan` and `QGC WPL 110`, and the whole mission file as
one `.plan` (zones as surveys with their lanes, waypoints, fence, rally) to
look at in QGroundControl.

`run --out DIR` writes DIR/<aircraft>.plan and DIR/<aircraft>.waypoints for
the last mission uploaded to each aircraft, and keeps every upload as
DIR/missions/<aircraft>-<n>-<what>.plan/.waypoints.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..coverage import polygon_lanes, turn_radius
from ..geo import GeoOrigin
from ..link.wire import MAV, MissionItem
from ..mission.model import AircraftSpec, AircraftType, InspectTask, Mission, SurveyTask
from .atomic import write_atomic
from .qgcplan import FenceCircle, FencePolygon, PlanExtras, SurveySpan, dumps, plan_document
from .wpl import format_wpl

MAV_TYPE = {AircraftType.FIXED_WING: MAV.MAV_TYPE_FIXED_WING,
            AircraftType.MULTIROTOR: MAV.MAV_TYPE_QUADROTOR}
BANK_LIMIT_DEG = 35.0


def extras(mission: Mission) -> PlanExtras:
    """The mission's geofence and rally points, in degrees."""
    o = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    out = PlanExtras()
    for z in mission.geofence:
        if z.vertices:
            out.fence.append(FencePolygon(tuple(o.to_global(*mission.waypoint(v).xy) for v in z.vertices),
                                          z.inclusion))
        else:
            out.fence.append(FenceCircle(o.to_global(*mission.waypoint(z.center).xy), z.radius, z.inclusion))
    for name in mission.rally:
        wp = mission.waypoint(name)
        out.rally.append((*o.to_global(wp.x, wp.y), wp.alt))
    return out


def _home(mission: Mission) -> tuple[float, float, float]:
    return (mission.home.lat, mission.home.lon, mission.home.alt)


def aircraft_plan(mission: Mission, spec: AircraftSpec, items: list[MissionItem], *,
                  home_at_seq0: bool, task: SurveyTask | InspectTask | None = None,
                  lane_end_seqs: dict[int, int] | None = None, altitude: float = 0.0) -> dict:
    """The .plan of one upload; a survey's lanes become a ComplexItem that
    carries them as its expanded Items."""
    spans = []
    if isinstance(task, SurveyTask) and lane_end_seqs:
        o = GeoOrigin(*_home(mission))
        polygon = tuple(o.to_global(x, y) for x, y in mission.zone(task))
        spans.append(SurveySpan(min(lane_end_seqs) - 1, max(lane_end_seqs), polygon,
                                task.spacing, altitude))
    firmware = MAV.MAV_AUTOPILOT_ARDUPILOTMEGA if home_at_seq0 else MAV.MAV_AUTOPILOT_PX4
    return plan_document(items, _home(mission), home_at_seq0=home_at_seq0, firmware_type=firmware,
                         vehicle_type=MAV_TYPE[spec.type], cruise_speed=spec.cruise_speed,
                         hover_speed=spec.cruise_speed, surveys=spans, extras=extras(mission))


def wpl_text(mission: Mission, items: list[MissionItem], home_at_seq0: bool) -> str:
    return format_wpl(items, _home(mission) if home_at_seq0 else None)


@dataclass
class MissionExporter:
    """Writes every mission uploaded during a run (see the module doc)."""

    mission: Mission
    out_dir: Path
    counts: dict[str, int] = field(default_factory=dict)
    written: list[Path] = field(default_factory=list)

    def write(self, spec: AircraftSpec, items: list[MissionItem], *, home_at_seq0: bool,
              task: SurveyTask | InspectTask | None, lane_end_seqs: dict[int, int],
              altitude: float) -> list[Path]:
        n = self.counts.get(spec.name, 0) + 1
        self.counts[spec.name] = n
        doc = dumps(aircraft_plan(self.mission, spec, items, home_at_seq0=home_at_seq0, task=task,
                                  lane_end_seqs=lane_end_seqs, altitude=altitude))
        wpl = wpl_text(self.mission, items, home_at_seq0)
        what = task.name if task is not None else "standby"
        history = self.out_dir / "missions" / f"{spec.name}-{n:02d}-{what}"
        paths = [write_atomic(history.with_suffix(".plan"), doc),
                 write_atomic(history.with_suffix(".waypoints"), wpl),
                 write_atomic(self.out_dir / f"{spec.name}.plan", doc),
                 write_atomic(self.out_dir / f"{spec.name}.waypoints", wpl)]
        self.written += paths
        return paths


def mission_overview(mission: Mission) -> dict:
    """The whole mission file as one .plan: waypoints (not zone vertices,
    fence or rally points) as SimpleItems, each survey as a ComplexItem with
    lanes laid from its zone, the geofence and the rally points."""
    o = GeoOrigin(*_home(mission))
    special = {"HOME", *mission.rally}
    for t in mission.surveys:
        special |= set(t.zone_waypoints)
    for z in mission.geofence:
        special |= set(z.vertices) | ({z.center} if z.center else set())
    items = [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT)]     # home, seq 0
    for wp in mission.waypoints.values():
        if wp.name not in special:
            lat, lon = o.to_int(wp.x, wp.y)
            items.append(MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=wp.alt))
    spans = []
    for t in mission.surveys:
        fixed = t.aircraft_type is AircraftType.FIXED_WING
        speed = max((a.cruise_speed for a in mission.aircraft if a.type is t.aircraft_type), default=15.0)
        radius = turn_radius(speed, BANK_LIMIT_DEG) if fixed else 0.0
        alt = t.altitude if t.altitude is not None else mission.cruise_altitude
        first = len(items)
        for lane in polygon_lanes(mission.zone(t), t.spacing, radius, turn_radius=radius):
            for x, y in (lane.start, lane.end):
                lat, lon = o.to_int(x, y)
                items.append(MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=alt))
        polygon = tuple(o.to_global(x, y) for x, y in mission.zone(t))
        spans.append(SurveySpan(first, len(items) - 1, polygon, t.spacing, alt))
    kinds = {a.type for a in mission.aircraft}
    kind = AircraftType.FIXED_WING if AircraftType.FIXED_WING in kinds else AircraftType.MULTIROTOR
    speeds = {k: max((a.cruise_speed for a in mission.aircraft if a.type is k), default=0.0)
              for k in AircraftType}
    return plan_document(items, _home(mission), home_at_seq0=True,
                         firmware_type=MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, vehicle_type=MAV_TYPE[kind],
                         cruise_speed=speeds[AircraftType.FIXED_WING] or 15.0,
                         hover_speed=speeds[AircraftType.MULTIROTOR] or 5.0,
                         surveys=spans, extras=extras(mission))
