"""Command line of the planner: ``python -m planner SUBCOMMAND ...``.

Each subcommand is a pair of functions: ``add_<name>_parser(subparsers)``
declares its arguments and sets ``handler``; ``cmd_<name>(args) -> int`` does
the work. To add one, write the pair and append the adder to
``SUBCOMMANDS``. Bad input never shows a traceback: every MavcoopError is
printed as its message and the exit status is 2, as for argparse errors.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from planner.check.cli import add_check_parser
from planner.commands.convert import add_convert_parser
from planner.commands.export import add_export_parser
from planner.commands.replay import add_replay_parser
from planner.errors import MavcoopError, MissionFileError
from planner.mission.xmlio import load_mission

EXIT_OK = 0
EXIT_USAGE = 2  # bad arguments or bad input files, like argparse


def add_validate_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check mission files and report every problem",
        description="Check mission XML files (schema and meaning). Prints a "
                    "summary per good file; prints FILE:LINE: message for "
                    "every problem to stderr and exits 2 if any file is bad.",
    )
    parser.add_argument("files", metavar="FILE", nargs="+", help="mission XML file")
    parser.set_defaults(handler=cmd_validate)


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate each file; report all of them even when one fails."""
    status = EXIT_OK
    for file in args.files:
        try:
            mission = load_mission(file)
        except MissionFileError as exc:
            print(str(exc), file=sys.stderr)
            status = EXIT_USAGE
            continue
        print(f"{file}: mission {mission.name!r}: {len(mission.aircraft)} aircraft, "
              f"{_count(len(mission.tasks), 'task')}, "
              f"{_count(len(mission.waypoints), 'waypoint')}: OK")
    return status


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def add_run_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run",
        help="fly a mission over MAVLink (the paper's Algorithm 3)",
        description="Wait for the mission's aircraft (by sysid), send them to their standby "
                    "points, allocate the tasks, follow them, replan when an aircraft dies, "
                    "and keep them apart with TCAS. Writes to --out: a .tlog (both directions and "
                    "the planner's journal, see `replay`), the map and altitude PNGs, the "
                    "timeline, the phase table, every uploaded mission as <aircraft>.plan and "
                    ".waypoints, and a JSON summary.",
    )
    parser.add_argument("file", metavar="FILE", help="mission XML file")
    parser.add_argument("--connect", action="append", metavar="URL",
                        help="MAVLink link, pymavlink style (default udpin:127.0.0.1:14550); "
                             "may be repeated")
    parser.add_argument("--speedup", type=_positive, default=1.0,
                        help="the simulator's speedup, so the planner's clock matches (default 1)")
    parser.add_argument("--event", action="append", default=[], metavar="TIME:ACTION:NAME",
                        help="scripted operator event at a mission time in seconds: kill (battery "
                             "failure), revive or land, e.g. 120:kill:red")
    parser.add_argument("--out", default="out", metavar="DIR", help="report folder (default out/)")
    parser.add_argument("--max-duration", type=_positive, default=3600.0, metavar="S",
                        help="give up after this many mission seconds (default 3600)")
    parser.add_argument("--fleet-timeout", type=_positive, default=60.0, metavar="S",
                        help="mission seconds to wait for every aircraft (default 60)")
    parser.add_argument("--no-tcas", action="store_true", help="turn collision avoidance off")
    parser.add_argument("--interactive", action="store_true",
                        help="read operator commands on stdin (kill/revive/land NAME, status, quit); "
                             "on by default when stdin is a terminal")
    parser.add_argument("--quiet", action="store_true",
                        help="do not print the timeline and the fleet's progress as they happen")
    parser.add_argument("--http", type=_port, metavar="PORT",
                        help="serve the live map on http://HOST:PORT/ (0: any free port, printed)")
    parser.add_argument("--http-host", default="127.0.0.1", metavar="HOST",
                        help="address the live map binds to (default 127.0.0.1, this machine only)")
    parser.add_argument("--forward", action="append", default=[], metavar="URL",
                        help="share the fleet with another ground station: every vehicle's traffic "
                             "goes to URL (udp:HOST:PORT sends there, like MAVProxy --out) and its "
                             "replies go to the vehicle they address; may be repeated")
    parser.add_argument("--signing-key", metavar="KEYFILE",
                        help="MAVLink 2 signing: sign everything sent and ignore vehicles' messages "
                             "not signed with this key (file: one passphrase line, as MAVProxy's "
                             "'signing setup PASSPHRASE')")
    parser.set_defaults(handler=cmd_run)


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port {value} out of range 0-65535")
    return value


def cmd_run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planner.runtime.controller import RunOptions
    from planner.runtime.session import SessionConfig, main_run, parse_event

    mission = load_mission(args.file)
    events = [parse_event(e) for e in args.event]
    for ev in events:
        try:
            mission.aircraft_named(ev.aircraft)
        except KeyError:
            names = ", ".join(a.name for a in mission.aircraft)
            raise MavcoopError(f"--event: no aircraft {ev.aircraft!r} in {args.file} "
                               f"(aircraft: {names})") from None
    from planner.link.signing import load_key
    from planner.link.transport import parse_connection
    signing_key = load_key(args.signing_key) if args.signing_key else None
    connect = args.connect or ["udpin:127.0.0.1:14550"]
    for url in connect:
        parse_connection(url)
    from planner.link.forward import forward_url
    for url in args.forward:
        forward_url(url)
    cfg = SessionConfig(
        mission=mission, connect=connect, speedup=args.speedup, out_dir=Path(args.out),
        options=RunOptions(fleet_timeout=args.fleet_timeout, max_duration=args.max_duration,
                           tcas=not args.no_tcas, events=events),
        interactive=args.interactive or sys.stdin.isatty(), quiet=args.quiet,
        http=args.http, http_host=args.http_host, forward=args.forward, signing_key=signing_key)
    return main_run(cfg)


SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    add_validate_parser,
    add_run_parser,
    add_convert_parser,
    add_export_parser,
    add_replay_parser,
    add_check_parser,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m planner",
        description="mavcoop multi-UAV mission planner over MAVLink",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in SUBCOMMANDS:
        add(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status instead of exiting."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return int(args.handler(args))
    except MissionFileError as exc:  # already FILE:LINE: message lines
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except MavcoopError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `python -m planner replay LOG | head`: the reader has gone, which is fine.
        # Point stdout at devnull so the interpreter's final flush stays quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
