"""From an imported plan (QGC .plan, KML, GeoJSON, QGC WPL 110) and a fleet to a mission
XML that `python -m planner validate` accepts.

What becomes what:
- the origin (`<home>`): `--origin`, else the plan's plannedHomePosition,
  else the home of the `--fleet` mission;
- survey polygons -> `<survey vertices=...>` tasks (waypoints NAME_1..n),
  lanes `spacing` from the plan (QGC's AdjustedFootprintSide), else
  `--spacing`; altitude from the plan (DistanceToSurface) when given;
- positioned SimpleItems (waypoint, loiter, land, takeoff) -> waypoints
  WP1..n; DO_ commands are dropped (they are per-flight, not per-mission);
- geofence -> `<geofence>` (polygon vertices FENCEi_j, circle centre FENCEi);
- rally points -> waypoints RALLY1..n in `<rally>`, and the standby points
  of `--aircraft` aircraft, in order (an aircraft waits where the operator
  said a vehicle may go safely); when there are fewer rally points than
  aircraft, the rest wait on a ring 250 m around home;
- the fleet: `--fleet MISSION.xml` copies that mission's aircraft, their
  standby waypoints (the same places on the ground), its settings, TCAS and
  landing; `--aircraft NAME:SYSID:TYPE[:SPEED]` adds aircraft.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from lxml import etree

from ..coverage import convexity_problem
from ..errors import MavcoopError, MissionFileError, Problem
from ..geo import GeoOrigin
from ..mission.model import AircraftType, Mission
from ..mission.xmlio import parse_mission
from .importers import Imported
from .qgcplan import FenceCircle, FencePolygon

DEFAULT_SPEED = {AircraftType.FIXED_WING: 15.0, AircraftType.MULTIROTOR: 8.0}
STANDBY_RING = 250.0          # m from home for standby points not given by rally points
MAX_FLEET_DISTANCE = 20_000.0  # m: a --fleet mission farther than this is another site
MAX_ZONE_DISTANCE = 50_000.0   # m from home: farther is a mistake (swapped lat/lon, wrong origin)
_NAME = re.compile(r"[^A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class AircraftOption:
    name: str
    sysid: int
    type: AircraftType
    speed: float | None = None


def parse_aircraft(text: str) -> AircraftOption:
    """`NAME:SYSID:TYPE[:SPEED]`, e.g. `red:1:fixedwing:15`."""
    parts = text.split(":")
    if len(parts) not in (3, 4):
        raise MavcoopError(f"--aircraft {text!r}: expected NAME:SYSID:TYPE[:SPEED], e.g. red:1:fixedwing")
    name, sysid, kind = parts[:3]
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}", name):
        raise MavcoopError(f"--aircraft {text!r}: name {name!r} must be letters, digits, _ . -")
    if not sysid.isdigit() or not 1 <= int(sysid) <= 254:
        raise MavcoopError(f"--aircraft {text!r}: sysid {sysid!r} must be 1..254")
    try:
        atype = AircraftType(kind)
    except ValueError:
        raise MavcoopError(f"--aircraft {text!r}: type {kind!r} must be fixedwing or multirotor") from None
    speed = None
    if len(parts) == 4:
        try:
            speed = float(parts[3])
        except ValueError:
            speed = -1.0
        if not (math.isfinite(speed) and speed > 0):
            raise MavcoopError(f"--aircraft {text!r}: speed {parts[3]!r} must be a number > 0")
    return AircraftOption(name, int(sysid), atype, speed)


@dataclass
class ConvertOptions:
    name: str
    origin: tuple[float, float, float] | None = None
    fleet: Mission | None = None
    aircraft: list[AircraftOption] = field(default_factory=list)
    spacing: float = 60.0
    priority: float = 1.0
    task_type: AircraftType | None = None


def _fmt(v: float) -> str:
    return f"{round(v, 3):.3f}".rstrip("0").rstrip(".") if v != 0 else "0"


def _safe(name: str, used: set[str]) -> str:
    base = _NAME.sub("_", name).strip("_.-")[:56] or "Z"
    if not re.match(r"[A-Za-z0-9_]", base):
        base = "_" + base
    out, k = base, 2
    while out in used:
        out, k = f"{base}_{k}", k + 1
    used.add(out)
    return out


def build_mission_xml(imp: Imported, opt: ConvertOptions) -> tuple[bytes, Mission]:
    """The XML and the Mission it validates to; raises MissionFileError
    (located in the input) or MavcoopError (options) and writes nothing."""
    origin_t = opt.origin or imp.home or (
        (opt.fleet.home.lat, opt.fleet.home.lon, opt.fleet.home.alt) if opt.fleet else None)
    if origin_t is None:
        raise MavcoopError(f"{imp.source}: no home position in the file: give --origin LAT,LON,ALT "
                           "(or --fleet MISSION.xml to use its home)")
    origin = GeoOrigin(*origin_t)
    if not opt.fleet and not opt.aircraft:
        raise MavcoopError("no fleet: give --fleet MISSION.xml (its aircraft) or "
                           "--aircraft NAME:SYSID:TYPE[:SPEED], repeated")
    used: set[str] = set()
    waypoints: list[tuple[str, float, float, float]] = [("HOME", 0.0, 0.0, 0.0)]
    used.add("HOME")
    cruise = opt.fleet.cruise_altitude if opt.fleet else 80.0

    def add_wp(name: str, lat: float, lon: float, alt: float) -> str:
        x, y = origin.to_local(lat, lon)
        n = _safe(name, used)
        waypoints.append((n, x, y, alt))
        return n

    problems: list[Problem] = []
    # the fleet
    fleet_el: list[dict[str, str]] = []
    sysids: dict[int, str] = {}
    landing: tuple[str, str] | None = None
    if opt.fleet is not None:
        f = opt.fleet
        fo = GeoOrigin(f.home.lat, f.home.lon, f.home.alt)
        if math.hypot(*origin.to_local(f.home.lat, f.home.lon)) > MAX_FLEET_DISTANCE:
            raise MavcoopError(f"--fleet {f.source}: its home is more than "
                               f"{MAX_FLEET_DISTANCE / 1000:.0f} km from {imp.source}'s; its standby "
                               "points would be elsewhere (give --aircraft instead)")
        copied: dict[str, str] = {}
        wanted = {a.standby for a in f.aircraft}
        if f.landing_approach:
            wanted |= {f.landing_approach, f.landing_touchdown or ""}
        for wp in f.waypoints.values():
            if wp.name in wanted and wp.name not in copied:
                lat, lon = fo.to_global(wp.x, wp.y)
                copied[wp.name] = add_wp(wp.name, lat, lon, wp.alt + f.home.alt - origin.alt)
        for a in f.aircraft:
            el = {"name": _safe(a.name, set()), "sysid": str(a.sysid), "type": a.type.value,
                  "standby": copied[a.standby], "cruise_speed": _fmt(a.cruise_speed), "color": a.color}
            if a.capabilities:
                el["capabilities"] = " ".join(sorted(a.capabilities))
            if a.endurance is not None:
                el["endurance"] = _fmt(a.endurance)
            el["reserve"] = _fmt(a.reserve)
            fleet_el.append(el)
            sysids[a.sysid] = a.name
        if f.landing_approach and f.landing_touchdown:
            landing = (copied[f.landing_approach], copied[f.landing_touchdown])
    rally_names = [add_wp(f"RALLY{i + 1}", lat, lon, alt) for i, (lat, lon, alt) in enumerate(imp.rally)]
    free_rally = list(rally_names)
    for k, a in enumerate(opt.aircraft):
        if a.sysid in sysids:
            raise MavcoopError(f"--aircraft {a.name}: sysid {a.sysid} is already {sysids[a.sysid]}")
        if any(e["name"] == a.name for e in fleet_el):
            raise MavcoopError(f"--aircraft {a.name}: that name is already in the fleet")
        sysids[a.sysid] = a.name
        if free_rally:
            standby = free_rally.pop(0)
        else:
            angle = 2 * math.pi * k / max(1, len(opt.aircraft)) - math.pi / 2
            lat, lon = origin.to_global(STANDBY_RING * math.cos(angle), STANDBY_RING * math.sin(angle))
            standby = add_wp(f"SB_{a.name}", lat, lon, cruise)
        speed = a.speed or (imp.cruise_speed if a.type is AircraftType.FIXED_WING else imp.hover_speed) \
            or DEFAULT_SPEED[a.type]
        fleet_el.append({"name": a.name, "sysid": str(a.sysid), "type": a.type.value,
                         "standby": standby, "cruise_speed": _fmt(speed)})
    kinds = [AircraftType(e["type"]) for e in fleet_el]
    task_type = opt.task_type or (imp.vehicle_kind if imp.vehicle_kind in kinds else kinds[0])
    if task_type not in kinds:
        raise MavcoopError(f"--task-type {task_type.value}: the fleet has no {task_type.value}")
    # zones and points
    for p in imp.points:
        add_wp(p.name, p.lat, p.lon, p.alt if p.alt is not None else cruise)
    tasks: list[dict[str, str]] = []
    for z in imp.zones:
        tname = _safe(z.name, {t["name"] for t in tasks})
        local = [origin.to_local(lat, lon) for lat, lon in z.polygon]
        far = max(math.hypot(x, y) for x, y in local)
        if far > MAX_ZONE_DISTANCE:
            problems.append(_at(z.where, f"zone {z.name!r} is {far / 1000:.0f} km from home "
                                         f"({origin.lat:.5f}, {origin.lon:.5f}): wrong origin, or "
                                         "latitude and longitude swapped?"))
            continue
        why = convexity_problem(local)
        if why is not None:
            problems.append(_at(z.where, f"survey zone {z.name!r}: {why}; the planner sweeps convex "
                                         "zones only (split it into convex parts)"))
            continue
        names = [add_wp(f"{tname}_{k + 1}", lat, lon, z.altitude or cruise)
                 for k, (lat, lon) in enumerate(z.polygon)]
        task = {"name": tname, "vertices": " ".join(names), "spacing": _fmt(z.spacing or opt.spacing),
                "priority": _fmt(opt.priority), "aircraft_type": task_type.value}
        if z.altitude is not None:
            task["altitude"] = _fmt(z.altitude)
        tasks.append(task)
    fences: list[tuple[str, dict[str, str]]] = []
    for i, fz in enumerate(imp.fence):
        incl = "true" if fz.inclusion else "false"
        if isinstance(fz, FencePolygon):
            names = [add_wp(f"FENCE{i + 1}_{k + 1}", lat, lon, 0.0) for k, (lat, lon) in enumerate(fz.polygon)]
            fences.append(("polygon", {"vertices": " ".join(names), "inclusion": incl}))
        elif isinstance(fz, FenceCircle):
            c = add_wp(f"FENCE{i + 1}", fz.center[0], fz.center[1], 0.0)
            fences.append(("circle", {"center": c, "radius": _fmt(fz.radius), "inclusion": incl}))
    if problems:
        raise MissionFileError(problems)
    root = _tree(imp, opt, origin_t, waypoints, fleet_el, tasks, fences, rally_names, landing)
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    mission = parse_mission(data, source=f"{opt.name} (converted from {imp.source})")
    return data, mission


def _at(where: str, message: str) -> Problem:
    """A problem located by an importer's `where` ("FILE:LINE" or "FILE: path")."""
    from .importers import PathProblem
    m = re.fullmatch(r"(.*):(\d+)", where)
    if m:
        return Problem(m.group(1), int(m.group(2)), message)
    file, _, path = where.partition(": ")
    return PathProblem(file, 0, message, path=path)


def _tree(imp: Imported, opt: ConvertOptions, origin: tuple[float, float, float],
          waypoints: list[tuple[str, float, float, float]], fleet_el: list[dict[str, str]],
          tasks: list[dict[str, str]], fences: list[tuple[str, dict[str, str]]],
          rally: list[str], landing: tuple[str, str] | None) -> etree._Element:
    root = etree.Element("mission", name=opt.name)
    root.append(etree.Comment(f" converted by `python -m planner convert` from {imp.source}; "
                              "local metres, x east, y north, alt relative to HOME; "
                              "format: docs/mission-format.md "))
    etree.SubElement(root, "home", lat=repr(origin[0]), lon=repr(origin[1]), alt=_fmt(origin[2]))
    f = opt.fleet
    if f is not None:
        etree.SubElement(root, "settings", cruise_altitude=_fmt(f.cruise_altitude),
                         loiter_radius=_fmt(f.loiter_radius), launch_interval=_fmt(f.launch_interval),
                         heartbeat_timeout=_fmt(f.heartbeat_timeout),
                         priority_weight=_fmt(f.priority_weight), objective=f.objective.value)
        t = f.tcas
        etree.SubElement(root, "tcas", period=_fmt(t.period), tau_ta=_fmt(t.tau_ta),
                         tau_ra=_fmt(t.tau_ra), dmod=_fmt(t.dmod), alim=_fmt(t.alim),
                         max_age=_fmt(t.max_age), min_altitude=_fmt(t.min_altitude),
                         max_altitude=_fmt(t.max_altitude))
    wps = etree.SubElement(root, "waypoints")
    for name, x, y, alt in waypoints:
        etree.SubElement(wps, "waypoint", name=name, x=_fmt(x), y=_fmt(y), alt=_fmt(alt))
    fleet = etree.SubElement(root, "fleet")
    for a in fleet_el:
        etree.SubElement(fleet, "aircraft", **a)
    if landing is not None:
        etree.SubElement(root, "landing", approach=landing[0], touchdown=landing[1])
    tasks_el = etree.SubElement(root, "tasks")
    for t in tasks:
        etree.SubElement(tasks_el, "survey", **t)
    if fences:
        gf = etree.SubElement(root, "geofence")
        for kind, attrs in fences:
            etree.SubElement(gf, kind, **attrs)
    if rally:
        etree.SubElement(root, "rally", points=" ".join(rally))
    return root
