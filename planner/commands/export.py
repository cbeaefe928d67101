"""`python -m planner export MISSION.xml --out DIR`: the mission as files for
QGroundControl and MAVProxy, without flying: DIR/<mission>.plan (zones as
surveys with their lanes, waypoints, fence, rally) and, for each aircraft,
the standby mission it would be sent first (DIR/<aircraft>-standby.plan and
.waypoints, ArduPilot layout: home at seq 0)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..formats.atomic import write_atomic
from ..formats.export import aircraft_plan, mission_overview, wpl_text
from ..formats.qgcplan import dumps
from ..geo import GeoOrigin
from ..mission.model import AircraftType
from ..mission.xmlio import load_mission
from ..profiles import ARDUCOPTER, ARDUPLANE
from ..runtime.missions import MissionBuilder


def add_export_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export", help="write a mission as QGC .plan and QGC WPL 110 files, without flying",
        description="Write DIR/<mission>.plan (the whole mission) and each aircraft's standby "
                    "mission as DIR/<aircraft>-standby.plan and .waypoints. `run --out DIR` writes "
                    "every mission really uploaded the same way.")
    p.add_argument("file", metavar="MISSION.xml")
    p.add_argument("--out", default="out", metavar="DIR", help="folder (default out/)")
    p.set_defaults(handler=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    mission = load_mission(args.file)
    out = Path(args.out)
    stem = Path(args.file).stem
    paths = [write_atomic(out / f"{stem}.plan", dumps(mission_overview(mission)))]
    builder = MissionBuilder(mission, GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt))
    for spec in mission.aircraft:
        profile = ARDUPLANE if spec.type is AircraftType.FIXED_WING else ARDUCOPTER
        plan = builder.standby(spec, profile, takeoff=True)
        items = list(plan.items)
        paths.append(write_atomic(out / f"{spec.name}-standby.plan",
                                  dumps(aircraft_plan(mission, spec, items, home_at_seq0=True))))
        paths.append(write_atomic(out / f"{spec.name}-standby.waypoints",
                                  wpl_text(mission, items, home_at_seq0=True)))
    for p in paths:
        print(p)
    return 0
