"""`python -m planner replay LOG`: a run told again from its .tlog alone: the
timeline, the final statuses and the phase table printed, and the report
files (map, altitude plot, timeline, phases) drawn again."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..report.files import timeline_text, write_run_files
from ..report.replay import read_log
from ..runtime.phases import phase_table


def add_replay_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay", help="tell a run again from its .tlog: timeline and report files",
        description="Read a .tlog written by `planner run` (the mission, the planner's timeline and "
                    "the vehicles' telemetry are all in it), print the timeline, final statuses and "
                    "phase table, and draw the map, altitude plot and timeline files again.")
    p.add_argument("log", metavar="LOG", help="the run's .tlog")
    p.add_argument("--mission", metavar="FILE",
                   help="mission XML, only for a log that does not record one (another tool's tlog)")
    p.add_argument("--out", metavar="DIR", help="where to draw the files (default: beside the log)")
    p.set_defaults(handler=cmd_replay)


def cmd_replay(args: argparse.Namespace) -> int:
    log = read_log(args.log, args.mission)
    print(f"{args.log}: mission {log.mission.name!r}, {log.records} records "
          f"({log.by_direction['from vehicles']} from the vehicles, "
          f"{log.by_direction['to vehicles']} to them)")
    print(timeline_text(log))
    if log.end is not None:
        print("\n== final statuses ==")
        for name, status in {**log.end.get("aircraft", {}), **log.end.get("tasks", {})}.items():
            print(f"{name:<12} {status}")
        print(f"finished: {log.end.get('finished') or 'stopped'}")
    if log.phases:
        print("\n== phases ==")
        print(phase_table(log.phases))
    out = Path(args.out) if args.out else Path(args.log).parent
    paths = write_run_files(log, out, Path(args.log).stem)
    print("\n== files ==")
    for k, p in paths.items():
        print(f"{k:<9} {p}")
    return 0
