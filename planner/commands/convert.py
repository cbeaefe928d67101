"""`python -m planner convert IN OUT.xml`: a QGroundControl .plan, KML,
GeoJSON or QGC WPL 110 file into a mission XML (rules in
planner/formats/convert.py)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import MavcoopError
from ..formats.atomic import write_atomic
from ..formats.convert import ConvertOptions, build_mission_xml, parse_aircraft
from ..formats.importers import read_any
from ..mission.model import AircraftType
from ..mission.xmlio import load_mission


def _origin(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LAT,LON,ALT (degrees, degrees, m AMSL)") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180) or alt != alt:
        raise argparse.ArgumentTypeError(f"{text!r}: latitude or longitude out of range")
    return lat, lon, alt


def _spacing(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not 0 < v < 1e5:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number of metres > 0")
    return v


def add_convert_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "convert", help="QGroundControl .plan, KML, GeoJSON or waypoint file -> mission XML",
        description="Import survey zones (polygons), waypoints, geofence and rally points into a "
                    "mission XML for `planner run`. The fleet comes from --fleet (an existing "
                    "mission's aircraft, standby points, settings and landing) and/or --aircraft. "
                    "OUT is written only when the whole result validates.")
    p.add_argument("input", metavar="IN", help=".plan, .kml, .geojson/.json or .waypoints/.txt file")
    p.add_argument("output", metavar="OUT.xml", help="mission XML to write")
    p.add_argument("--fleet", metavar="MISSION.xml", help="take the fleet from this mission file")
    p.add_argument("--aircraft", action="append", default=[], metavar="NAME:SYSID:TYPE[:SPEED]",
                   help="add an aircraft (type fixedwing or multirotor; speed m/s); its standby "
                        "point is the next rally point, else a point 250 m from home")
    p.add_argument("--origin", type=_origin, metavar="LAT,LON,ALT",
                   help="home of the local frame (default: the plan's plannedHomePosition, "
                        "else the --fleet mission's home)")
    p.add_argument("--name", help="mission name (default: OUT's file name)")
    p.add_argument("--spacing", type=_spacing, default=60.0, metavar="M",
                   help="lane spacing for zones that do not give one (default 60)")
    p.add_argument("--task-type", choices=[t.value for t in AircraftType],
                   help="aircraft type for the survey tasks (default: the plan's vehicle type if the "
                        "fleet has it, else the first aircraft's)")
    p.set_defaults(handler=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    out = Path(args.output)
    if out.suffix.lower() != ".xml":
        raise MavcoopError(f"{out}: the output must be a .xml file")
    aircraft = [parse_aircraft(a) for a in args.aircraft]
    fleet = load_mission(args.fleet) if args.fleet else None
    imported = read_any(args.input)
    opts = ConvertOptions(name=args.name or out.stem, origin=args.origin, fleet=fleet,
                          aircraft=aircraft, spacing=args.spacing,
                          task_type=AircraftType(args.task_type) if args.task_type else None)
    data, mission = build_mission_xml(imported, opts)
    write_atomic(out, data)
    for w in imported.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{out}: mission {mission.name!r}: {len(mission.aircraft)} aircraft, "
          f"{len(mission.tasks)} survey task(s), {len(mission.waypoints)} waypoints, "
          f"{len(mission.geofence)} fence zone(s), {len(mission.rally)} rally point(s) "
          f"from {args.input}")
    return 0
