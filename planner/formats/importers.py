"""Readers for what operators plan with: QGroundControl `.plan`, KML,
GeoJSON and `QGC WPL 110` waypoint files. Each returns the same `Imported` picture in WGS84 degrees
(polygons as (lat, lon), normalised at this boundary: KML and GeoJSON write
lon first, QGC lat first), or raises MissionFileError naming the place:
FILE:LINE for XML and JSON syntax, FILE: json.path for a bad JSON value.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lxml import etree

from ..errors import MissionFileError, Problem
from ..mission.model import AircraftType
from .qgcplan import FenceCircle, FencePolygon
from .wpl import parse_wpl

MAX_BYTES = 16 * 1024 * 1024

# MAV_CMD numbers of items that are a place to fly to.
_NAV_WITH_POSITION = {16: "waypoint", 17: "loiter", 18: "loiter", 19: "loiter", 21: "land",
                      22: "takeoff", 31: "loiter", 82: "waypoint"}
_FRAME_RELATIVE = {3, 6}
_FRAME_AMSL = {0, 5}
_FRAME_TERRAIN = {10, 11}
_MULTIROTOR_TYPES = {2, 3, 4, 13, 14, 15}   # MAV_TYPE quad, coax, heli, hexa, octo, tri


@dataclass(frozen=True)
class PathProblem(Problem):
    """A problem at a JSON path (JSON has no useful line for a value)."""

    path: str = ""

    def __str__(self) -> str:
        return f"{self.file}: {self.path}: {self.message}"


@dataclass(frozen=True)
class Zone:
    name: str
    polygon: tuple[tuple[float, float], ...]    # (lat, lon), not closed
    where: str                                  # for messages: "FILE:LINE" or "FILE: path"
    spacing: float | None = None
    altitude: float | None = None               # m above home


@dataclass(frozen=True)
class Point:
    name: str
    lat: float
    lon: float
    alt: float | None                           # m above home, None if not given
    where: str


@dataclass
class Imported:
    source: str
    home: tuple[float, float, float] | None = None
    zones: list[Zone] = field(default_factory=list)
    points: list[Point] = field(default_factory=list)
    fence: list[FencePolygon | FenceCircle] = field(default_factory=list)
    rally: list[tuple[float, float, float]] = field(default_factory=list)
    vehicle_kind: AircraftType | None = None
    cruise_speed: float | None = None
    hover_speed: float | None = None
    warnings: list[str] = field(default_factory=list)


def read_any(path: str | Path) -> Imported:
    """By extension: .plan, .kml, .geojson / .json."""
    p = Path(path)
    ext = p.suffix.lower()
    readers = {".plan": read_plan, ".kml": read_kml, ".geojson": read_geojson, ".json": read_geojson,
               ".waypoints": read_waypoints, ".txt": read_waypoints}
    if ext not in readers:
        raise MissionFileError([Problem(str(p), 0, f"unknown input type {ext or '(none)'!r}: "
                                                   "expected .plan, .kml, .geojson, .json, .waypoints "
                                                   "or .txt (QGC WPL 110)")])
    return readers[ext](p)


def _read_bytes(path: Path) -> bytes:
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise MissionFileError([Problem(str(path), 0, f"file is {size} bytes, more than "
                                                          f"{MAX_BYTES} allowed")])
        return path.read_bytes()
    except OSError as exc:
        raise MissionFileError([Problem(str(path), 0, f"cannot read: {exc.strerror}")]) from None


def _load_json(path: Path) -> Any:
    data = _read_bytes(path)
    try:
        return json.loads(data.decode("utf-8-sig"), parse_constant=_no_constant)
    except UnicodeDecodeError as exc:
        raise MissionFileError([Problem(str(path), 0, f"not UTF-8: {exc.reason}")]) from None
    except json.JSONDecodeError as exc:
        raise MissionFileError([Problem(str(path), exc.lineno, f"JSON syntax: {exc.msg}")]) from None
    except ValueError as exc:
        raise MissionFileError([Problem(str(path), 0, str(exc))]) from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"JSON constant {name} is not allowed (use null)")


class _Json:
    """Typed access to a JSON tree that records every problem with its path."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.problems: list[Problem] = []

    def bad(self, path: str, message: str) -> None:
        self.problems.append(PathProblem(self.file, 0, message, path=path))

    def get(self, obj: Any, key: str, path: str, kind: type | tuple, required: bool = True) -> Any:
        if not isinstance(obj, dict):
            return None
        if key not in obj or obj[key] is None:
            if required:
                self.bad(f"{path}.{key}" if path else key, "missing")
            return None
        value = obj[key]
        ok = isinstance(value, kind) and not (isinstance(value, bool) and kind in (int, float, (int, float)))
        if not ok:
            self.bad(f"{path}.{key}" if path else key, f"expected {_kind_name(kind)}, "
                                                        f"found {type(value).__name__}")
            return None
        return value

    def number(self, value: Any, path: str) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.bad(path, f"expected a number, found {json.dumps(value)}")
            return None
        return float(value)

    def latlon(self, value: Any, path: str, lon_first: bool = False) -> tuple[float, float] | None:
        if not isinstance(value, list) or len(value) < 2:
            self.bad(path, f"expected a coordinate [{'lon, lat' if lon_first else 'lat, lon'}], "
                           f"found {json.dumps(value)[:60]}")
            return None
        a, b = self.number(value[0], f"{path}[0]"), self.number(value[1], f"{path}[1]")
        if a is None or b is None:
            return None
        lat, lon = (b, a) if lon_first else (a, b)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            self.bad(path, f"latitude {lat} / longitude {lon} out of range"
                           + (" (GeoJSON is [lon, lat])" if lon_first else " (QGC is [lat, lon])"))
            return None
        return lat, lon


def _kind_name(kind: type | tuple) -> str:
    names = {dict: "an object", list: "an array", str: "a string", bool: "true/false",
             int: "a number", float: "a number"}
    if isinstance(kind, tuple):
        return names.get(kind[0], "a number")
    return names.get(kind, kind.__name__)


def _ring(points: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """An open ring: a closing vertex equal to the first is dropped."""
    if len(points) > 1 and points[0] == points[-1]:
        points = points[:-1]
    return tuple(points)


def _json_file(path: str | Path, what: str) -> tuple[Path, dict, _Json, Imported]:
    """Read a JSON file whose root must be an object."""
    p = Path(path)
    root = _load_json(p)
    if not isinstance(root, dict):
        raise MissionFileError([PathProblem(str(p), 0, f"expected {what} object", path="(root)")])
    return p, root, _Json(str(p)), Imported(str(p))


# -- QGroundControl .plan ---------------------------------------------------------
def read_plan(path: str | Path) -> Imported:
    p, root, j, out = _json_file(path, "a JSON (.plan)")
    if root.get("fileType") != "Plan":
        j.bad("fileType", f"is {json.dumps(root.get('fileType'))}, expected \"Plan\"")
    if root.get("version") != 1:
        j.bad("version", f"is {json.dumps(root.get('version'))}, only version 1 is known")
    mission = j.get(root, "mission", "", dict)
    if mission is not None:
        if mission.get("version") != 2:
            j.bad("mission.version", f"is {json.dumps(mission.get('version'))}, only version 2 is known")
        home = mission.get("plannedHomePosition")
        if home is not None:
            h = j.latlon(home, "mission.plannedHomePosition")
            alt = j.number(home[2], "mission.plannedHomePosition[2]") if isinstance(home, list) \
                and len(home) >= 3 else None
            if isinstance(home, list) and len(home) < 3:
                j.bad("mission.plannedHomePosition", "expected [lat, lon, alt AMSL]")
            if h is not None and alt is not None:
                out.home = (h[0], h[1], alt)
        vtype = j.get(mission, "vehicleType", "mission", int, required=False)
        if vtype == 1:
            out.vehicle_kind = AircraftType.FIXED_WING
        elif vtype in _MULTIROTOR_TYPES:
            out.vehicle_kind = AircraftType.MULTIROTOR
        for key, attr in (("cruiseSpeed", "cruise_speed"), ("hoverSpeed", "hover_speed")):
            v = j.get(mission, key, "mission", (int, float), required=False)
            if v is not None and v > 0:
                setattr(out, attr, float(v))
        items = j.get(mission, "items", "mission", list)
        for i, item in enumerate(items or []):
            _plan_item(j, out, item, f"mission.items[{i}]")
    fence = j.get(root, "geoFence", "", dict, required=False)
    if fence is not None:
        for i, poly in enumerate(j.get(fence, "polygons", "geoFence", list, required=False) or []):
            where = f"geoFence.polygons[{i}]"
            pts = j.get(poly, "polygon", where, list)
            ring = [j.latlon(v, f"{where}.polygon[{k}]") for k, v in enumerate(pts or [])]
            if pts is not None and None not in ring:
                if len(_ring(ring)) < 3:  # type: ignore[arg-type]
                    j.bad(f"{where}.polygon", "a fence polygon needs 3 or more vertices")
                else:
                    incl = j.get(poly, "inclusion", where, bool, required=False)
                    out.fence.append(FencePolygon(_ring(ring), True if incl is None else incl))  # type: ignore[arg-type]
        for i, circ in enumerate(j.get(fence, "circles", "geoFence", list, required=False) or []):
            where = f"geoFence.circles[{i}]"
            c = j.get(circ, "circle", where, dict)
            center = j.latlon(c.get("center"), f"{where}.circle.center") if c is not None else None
            radius = j.get(c, "radius", f"{where}.circle", (int, float)) if c is not None else None
            if radius is not None and not radius > 0:
                j.bad(f"{where}.circle.radius", f"must be > 0, is {radius}")
                radius = None
            incl = j.get(circ, "inclusion", where, bool, required=False)
            if center is not None and radius is not None:
                out.fence.append(FenceCircle(center, float(radius), True if incl is None else incl))
    rally = j.get(root, "rallyPoints", "", dict, required=False)
    if rally is not None:
        for i, pt in enumerate(j.get(rally, "points", "rallyPoints", list, required=False) or []):
            where = f"rallyPoints.points[{i}]"
            ll = j.latlon(pt, where)
            alt = j.number(pt[2], f"{where}[2]") if isinstance(pt, list) and len(pt) >= 3 else None
            if isinstance(pt, list) and len(pt) < 3:
                j.bad(where, "expected [lat, lon, alt]")
            if ll is not None and alt is not None:
                out.rally.append((ll[0], ll[1], alt))
    if j.problems:
        raise MissionFileError(j.problems)
    return out


def _plan_item(j: _Json, out: Imported, item: Any, where: str) -> None:
    kind = j.get(item, "type", where, str)
    if kind == "SimpleItem":
        command = j.get(item, "command", where, int)
        frame = j.get(item, "frame", where, int)
        params = j.get(item, "params", where, list)
        if command is None or frame is None or params is None:
            return
        if len(params) != 7:
            j.bad(f"{where}.params", f"expected 7 values [p1, p2, p3, p4, lat, lon, alt], found {len(params)}")
            return
        if command not in _NAV_WITH_POSITION:
            return   # DO_ and CONDITION_ commands, RTL: no place to keep
        if params[4] is None or params[5] is None or (params[4] == 0 and params[5] == 0):
            return   # e.g. a TAKEOFF "here" with no coordinate
        ll = j.latlon(params[4:6], f"{where}.params[4:6]")
        alt = j.number(params[6], f"{where}.params[6]") if params[6] is not None else None
        if ll is None:
            return
        if frame in _FRAME_AMSL and alt is not None:
            if out.home is None:
                j.bad(f"{where}.frame", "an AMSL altitude (frame 0) needs plannedHomePosition")
                return
            alt -= out.home[2]
        elif frame in _FRAME_TERRAIN:
            out.warnings.append(f"{out.source}: {where}: terrain-relative altitude read as "
                                "relative to home")
        elif frame not in _FRAME_RELATIVE and frame not in _FRAME_AMSL:
            j.bad(f"{where}.frame", f"frame {frame} has no geographic position")
            return
        name = f"WP{sum(1 for p in out.points if p.name.startswith('WP')) + 1}"
        out.points.append(Point(name, ll[0], ll[1], alt, f"{out.source}: {where}"))
    elif kind == "ComplexItem":
        ctype = j.get(item, "complexItemType", where, str)
        if ctype != "survey":
            if ctype is not None:
                out.warnings.append(f"{out.source}: {where}: complexItemType {ctype!r} skipped "
                                    "(only surveys become tasks)")
            return
        pts = j.get(item, "polygon", where, list)
        ring = [j.latlon(v, f"{where}.polygon[{k}]") for k, v in enumerate(pts or [])]
        if pts is None or None in ring:
            return
        ring = list(_ring(ring))  # type: ignore[arg-type]
        if len(ring) < 3:
            j.bad(f"{where}.polygon", f"a survey polygon needs 3 or more vertices, found {len(ring)}")
            return
        tsc = j.get(item, "TransectStyleComplexItem", where, dict, required=False) or {}
        calc = tsc.get("CameraCalc") if isinstance(tsc.get("CameraCalc"), dict) else {}
        spacing = calc.get("AdjustedFootprintSide")
        altitude = calc.get("DistanceToSurface")
        spacing = float(spacing) if isinstance(spacing, (int, float)) and spacing > 0 else None
        altitude = float(altitude) if isinstance(altitude, (int, float)) and altitude > 0 else None
        name = f"survey{sum(1 for z in out.zones) + 1}"
        out.zones.append(Zone(name, tuple(ring), f"{out.source}: {where}", spacing, altitude))  # type: ignore[arg-type]
    elif kind is not None:
        j.bad(f"{where}.type", f"is {kind!r}, expected \"SimpleItem\" or \"ComplexItem\"")


# -- QGC WPL 110 (Mission Planner, MAVProxy) --------------------------------------------
def read_waypoints(path: str | Path) -> Imported:
    """Line 0 is home (ArduPilot); positioned items become waypoints."""
    p = Path(path)
    try:
        text = _read_bytes(p).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError([Problem(str(p), 0, f"not UTF-8: {exc.reason}")]) from None
    items = parse_wpl(text, str(p))
    out = Imported(str(p))
    if items and items[0].frame in _FRAME_AMSL:
        out.home = (items[0].lat, items[0].lon, items[0].alt)
    for it in items[1:]:
        if it.command not in _NAV_WITH_POSITION or (it.lat == 0 and it.lon == 0):
            continue
        line = it.index + 2          # the header is line 1, item 0 line 2
        alt: float | None = it.alt
        if it.frame in _FRAME_AMSL:
            if out.home is None:
                raise MissionFileError([Problem(str(p), line, "an AMSL altitude (frame 0) needs a home "
                                                              "on line 0")])
            alt = it.alt - out.home[2]
        elif it.frame not in _FRAME_RELATIVE and it.frame not in _FRAME_TERRAIN:
            raise MissionFileError([Problem(str(p), line, f"frame {it.frame} has no geographic position")])
        out.points.append(Point(f"WP{len(out.points) + 1}", it.lat, it.lon, alt, f"{p}:{line}"))
    if not out.points:
        raise MissionFileError([Problem(str(p), 0, "no positioned item (waypoint, loiter, land) after home")])
    return out


# -- GeoJSON ------------------------------------------------------------------------
def read_geojson(path: str | Path) -> Imported:
    p, root, j, out = _json_file(path, "a GeoJSON")
    kind = root.get("type")
    if kind == "FeatureCollection":
        features = j.get(root, "features", "", list) or []
        for i, f in enumerate(features):
            _geo_feature(j, out, f, f"features[{i}]")
    elif kind == "Feature":
        _geo_feature(j, out, root, "(root)")
    elif kind in ("Polygon", "MultiPolygon", "Point"):
        _geo_geometry(j, out, root, "(root)", {})
    else:
        j.bad("type", f"is {json.dumps(kind)}, expected FeatureCollection, Feature or a geometry")
    if j.problems:
        raise MissionFileError(j.problems)
    if not out.zones and not out.points:
        raise MissionFileError([Problem(str(p), 0, "no Polygon, MultiPolygon or Point found")])
    return out


def _geo_feature(j: _Json, out: Imported, feature: Any, where: str) -> None:
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        j.bad(where, "expected a Feature")
        return
    props = feature.get("properties") if isinstance(feature.get("properties"), dict) else {}
    geometry = feature.get("geometry")
    if geometry is None:
        return
    _geo_geometry(j, out, geometry, f"{where}.geometry", props)


def _geo_geometry(j: _Json, out: Imported, geom: Any, where: str, props: dict) -> None:
    kind = j.get(geom, "type", where, str)
    coords = geom.get("coordinates") if isinstance(geom, dict) else None
    name = props.get("name") if isinstance(props.get("name"), str) else None
    spacing = props.get("spacing") if isinstance(props.get("spacing"), (int, float)) else None
    altitude = props.get("altitude") if isinstance(props.get("altitude"), (int, float)) else None
    if kind == "Point":
        ll = j.latlon(coords, f"{where}.coordinates", lon_first=True)
        if ll is not None:
            alt = float(coords[2]) if len(coords) > 2 and isinstance(coords[2], (int, float)) else None
            out.points.append(Point(name or f"P{len(out.points) + 1}", ll[0], ll[1], alt,
                                    f"{out.source}: {where}"))
    elif kind == "Polygon":
        _geo_polygon(j, out, coords, f"{where}.coordinates", name, spacing, altitude)
    elif kind == "MultiPolygon":
        if not isinstance(coords, list):
            j.bad(f"{where}.coordinates", "expected an array of polygons")
            return
        for k, poly in enumerate(coords):
            _geo_polygon(j, out, poly, f"{where}.coordinates[{k}]",
                         f"{name}-{k + 1}" if name else None, spacing, altitude)
    elif kind is not None:
        out.warnings.append(f"{out.source}: {where}: {kind} skipped (Polygon, MultiPolygon, Point only)")


def _geo_polygon(j: _Json, out: Imported, coords: Any, where: str, name: str | None,
                 spacing: Any, altitude: Any) -> None:
    if not isinstance(coords, list) or not coords or not isinstance(coords[0], list):
        j.bad(where, "expected [exterior ring, holes...]")
        return
    if len(coords) > 1:
        j.bad(where, f"a polygon with {len(coords) - 1} hole(s): a survey zone cannot have holes")
        return
    ring = [j.latlon(v, f"{where}[0][{k}]", lon_first=True) for k, v in enumerate(coords[0])]
    if None in ring:
        return
    ring = list(_ring(ring))  # type: ignore[arg-type]
    if len(ring) < 3:
        j.bad(f"{where}[0]", f"a polygon needs 3 or more distinct vertices, found {len(ring)}")
        return
    out.zones.append(Zone(name or f"zone{len(out.zones) + 1}", tuple(ring), f"{out.source}: {where}",  # type: ignore[arg-type]
                          float(spacing) if spacing and spacing > 0 else None,
                          float(altitude) if altitude and altitude > 0 else None))


# -- KML ------------------------------------------------------------------------------
_KML_NUM = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


def read_kml(path: str | Path) -> Imported:
    p = Path(path)
    data = _read_bytes(p)
    if b"<!DOCTYPE" in data[:4096]:
        raise MissionFileError([Problem(str(p), 1, "a DOCTYPE is not accepted (no entities are expanded)")])
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise MissionFileError([Problem(str(p), exc.lineno or 0, f"XML syntax: {exc.msg}")]) from None
    out = Imported(str(p))
    problems: list[Problem] = []

    def local(el: etree._Element) -> str:
        return etree.QName(el).localname if isinstance(el.tag, str) else ""

    def child(el: etree._Element, name: str) -> list[etree._Element]:
        return [c for c in el.iter() if local(c) == name]

    def coords(el: etree._Element) -> list[tuple[float, float, float | None]] | None:
        text = (el.text or "").split()
        pts = []
        for k, tup in enumerate(text):
            parts = tup.split(",")
            if len(parts) not in (2, 3) or not all(_KML_NUM.match(x) for x in parts):
                problems.append(Problem(str(p), el.sourceline or 0,
                                        f"<coordinates>: tuple {k + 1} {tup!r} is not lon,lat[,alt]"))
                return None
            lon, lat = float(parts[0]), float(parts[1])
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                problems.append(Problem(str(p), el.sourceline or 0,
                                        f"<coordinates>: tuple {k + 1} {tup!r}: latitude {lat} / "
                                        f"longitude {lon} out of range (KML is lon,lat)"))
                return None
            pts.append((lat, lon, float(parts[2]) if len(parts) == 3 else None))
        return pts

    for pm in child(root, "Placemark"):
        names = [c for c in pm if local(c) == "name"]
        name = (names[0].text or "").strip() if names else None
        for poly in child(pm, "Polygon"):
            if child(poly, "innerBoundaryIs"):
                problems.append(Problem(str(p), poly.sourceline or 0,
                                        "<Polygon> with an inner boundary: a survey zone cannot have holes"))
                continue
            rings = [c for b in child(poly, "outerBoundaryIs") for c in child(b, "coordinates")]
            if not rings:
                problems.append(Problem(str(p), poly.sourceline or 0, "<Polygon> without outerBoundaryIs coordinates"))
                continue
            pts = coords(rings[0])
            if pts is None:
                continue
            ring = _ring([(a, b) for a, b, _ in pts])
            if len(ring) < 3:
                problems.append(Problem(str(p), rings[0].sourceline or 0,
                                        f"a polygon needs 3 or more distinct vertices, found {len(ring)}"))
                continue
            zname = name or f"zone{len(out.zones) + 1}"
            if any(z.name == zname for z in out.zones):
                zname = f"{zname}-{len(out.zones) + 1}"
            out.zones.append(Zone(zname, ring, f"{p}:{poly.sourceline}"))
        for point in child(pm, "Point"):
            cs = child(point, "coordinates")
            pts = coords(cs[0]) if cs else None
            if pts is None or len(pts) != 1:
                if pts is not None:
                    problems.append(Problem(str(p), point.sourceline or 0, "<Point> needs one coordinate"))
                continue
            lat, lon, alt = pts[0]
            out.points.append(Point(name or f"P{len(out.points) + 1}", lat, lon, alt,
                                    f"{p}:{point.sourceline}"))
    if problems:
        raise MissionFileError(problems)
    if not out.zones and not out.points:
        raise MissionFileError([Problem(str(p), 0, "no Placemark with a Polygon or Point found")])
    return out
