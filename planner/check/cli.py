"""`python -m planner check URL [--sysid N] [--flight] [--json FILE]`."""
from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

from ..errors import MavcoopError
from ..link.transport import parse_connection
from .base import Options
from .vclock import VehicleHeldClock

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


def _sysid(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 1 <= value <= 254:
        raise argparse.ArgumentTypeError(f"{value} is not a vehicle sysid (1..254)")
    return value


GROUPS = ("heartbeat", "version", "telemetry", "command", "params", "mission", "capability", "flight")


def _names(text: str) -> tuple[str, ...]:
    from .runner import READ_ONLY
    from .flight import CHECKS as FLIGHT
    known = set(GROUPS) | {c.name for c in READ_ONLY + FLIGHT}
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown check or group {', '.join(unknown) or text!r} "
                                         f"(groups: {', '.join(GROUPS)})")
    return names


def add_check_parser(subparsers: argparse._SubParsersAction) -> None:
    from ..cli import _positive      # the planner's own number check (planner.cli imports this module)
    parser = subparsers.add_parser(
        "check",
        help="check that a vehicle speaks the MAVLink microservices the planner relies on",
        description="Run MAVLink conformance checks against one vehicle: heartbeat, AUTOPILOT_VERSION "
                    "and its capability bits, telemetry and message intervals, the mission, command "
                    "and parameter protocols. Read-only: what a check changes (the mission, fence, "
                    "rally points, one parameter, one stream rate) is put back, even on Ctrl-C or "
                    "SIGTERM. Exit 0 only if no required check failed.")
    parser.add_argument("url", metavar="URL",
                        help="connection string, as for `planner run --connect` (udpin:HOST:PORT, "
                             "udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, /dev/ttyX[,BAUD])")
    parser.add_argument("--sysid", type=_sysid, default=1, help="the vehicle's system id (default 1)")
    parser.add_argument("--speedup", type=_positive, default=1.0,
                        help="the simulator's speedup, so the checker's clock matches (default 1)")
    parser.add_argument("--timeout", type=_positive, default=15.0, metavar="S",
                        help="seconds to wait for the vehicle's first heartbeat (default 15)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--only", metavar="NAMES", type=_names,
                        help="comma-separated groups or checks to run, e.g. mission,params.list "
                             "(groups: " + ", ".join(GROUPS) + ")")
    parser.add_argument("--flight", action="store_true",
                        help="also fly: arm, take off, a short mission, a mode change, land, disarm "
                             "(refused unless the vehicle is a simulator on the ground)")
    parser.add_argument("--i-know-this-flies", action="store_true",
                        help="allow --flight on a vehicle that is not a simulator")
    parser.set_defaults(handler=cmd_check)


def cmd_check(args: argparse.Namespace) -> int:
    from .runner import run_checks
    parse_connection(args.url)
    if args.i_know_this_flies and not args.flight:
        raise MavcoopError("--i-know-this-flies only makes sense with --flight")
    options = Options(flight=args.flight, i_know_this_flies=args.i_know_this_flies,
                      timeout=args.timeout * args.speedup, only=args.only or ())
    if args.only and "flight" in args.only and not args.flight:
        raise MavcoopError("--only flight needs --flight")
    report = asyncio.run(run_checks(args.url, args.sysid, VehicleHeldClock(args.speedup), options))
    print(report.table())
    if args.json is not None:
        report.write_json(args.json)
    if report.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_OK if report.ok else EXIT_FAILED
