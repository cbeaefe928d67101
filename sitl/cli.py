"""Command line: `python -m sitl ...`. Parses arguments, builds the fleet and its
UDP links, prints one line per vehicle, runs until SIGINT/SIGTERM (exit 0)."""
from __future__ import annotations

import argparse
import asyncio
import signal
import sys

import numpy as np

from .clock import SimClock
from .faults import FAULTS, NAMES as FAULT_NAMES
from .fleet import Fault, Fleet, run
from .geo import Geo
from .mavlink.endpoint import Link, send_all
from .mavlink.mission_server import MissionServer
from .mavlink.signing import VehicleSigning, read_key_file

AUTOPILOTS = ("ardupilot", "px4")
KINDS = {"fixedwing": "fixedwing", "plane": "fixedwing", "multirotor": "multirotor", "copter": "multirotor",
         "quad": "multirotor"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:   # one line, no usage dump, exit 2
        sys.stderr.write(f"sitl: error: {message}\n")
        raise SystemExit(2)


class _AddVehicles(argparse.Action):
    """--vehicle KIND / --fixedwing N / --multirotor N all append to one ordered list."""
    def __call__(self, parser, ns, values, option_string=None):
        lst = list(getattr(ns, "vehicles", None) or [])
        if option_string == "--vehicle":
            name, _, family = values.lower().partition(":")     # KIND[:ardupilot|px4]
            kind = KINDS.get(name)
            if family not in AUTOPILOTS + ("",):
                parser.error(f"unknown autopilot {family!r} in --vehicle {values!r} (ardupilot or px4)")
            if kind is None:
                parser.error(f"unknown vehicle type {values!r} (fixedwing or multirotor)")
            lst.append(f"{kind}:{family}" if family else kind)
        else:
            try:
                n = int(values)
            except ValueError:
                parser.error(f"{option_string} needs a count, got {values!r}")
            if n < 0:
                parser.error(f"{option_string} count must be >= 0")
            lst += [option_string.lstrip("-")] * n
        ns.vehicles = lst


def _udp(s: str, what: str) -> tuple[str, int]:
    if not s.startswith("udp:"):
        raise ValueError(f"{what} must be udp:HOST:PORT, got {s!r}")
    host, _, port = s[4:].rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{what} must be udp:HOST:PORT, got {s!r}")
    return host, int(port)


def _fault(s: str) -> Fault:
    parts = s.split(":")
    if len(parts) not in (3, 4) or parts[2] not in ("battery", "battery-clear", "link", "link-clear"):
        raise ValueError(f"--fault must be TIME:SYSID:battery|battery-clear|link[:SECONDS]|link-clear, got {s!r}")
    try:
        return Fault(float(parts[0]), int(parts[1]), parts[2], float(parts[3]) if len(parts) == 4 else None)
    except ValueError:
        raise ValueError(f"bad --fault {s!r}") from None


def _wind(s: str | None) -> tuple[float, float]:
    if s is None:
        return (0.0, 0.0)
    try:
        speed, dirn = (float(x) for x in s.split(","))
    except ValueError:
        raise ValueError(f"--wind must be SPEED,DIRECTION (m/s, degrees from), got {s!r}") from None
    if not 0 <= speed <= 30:
        raise ValueError("--wind speed must be within 0..30 m/s")
    return (speed, dirn % 360.0)


def _place(s: str) -> tuple[float, float, float]:
    try:
        x, y, heading = (float(v) for v in s.split(","))
    except ValueError:
        raise ValueError(f"--place must be X,Y,HEADING (m, m, degrees), got {s!r}") from None
    if not all(np.isfinite((x, y, heading))):
        raise ValueError(f"--place must be finite numbers, got {s!r}")
    return (x, y, float(np.radians(heading % 360.0)))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = _Parser(prog="sitl", description="N simulated ArduPilot-like vehicles speaking MAVLink 2 over UDP")
    ap.add_argument("--home", default="43.5645,1.4790,150", help="LAT,LON,ALT (AMSL m) of the fleet origin")
    ap.add_argument("--vehicle", action=_AddVehicles, dest="vehicles", metavar="TYPE", help="fixedwing|multirotor (repeat)")
    ap.add_argument("--fixedwing", action=_AddVehicles, dest="vehicles", metavar="N", help="add N fixed-wings")
    ap.add_argument("--multirotor", action=_AddVehicles, dest="vehicles", metavar="N", help="add N multirotors")
    ap.add_argument("--speedup", type=float, default=1.0)
    ap.add_argument("--sysid-base", type=int, default=1)
    ap.add_argument("--gcs", default="udp:127.0.0.1:14550", help="udp:HOST:PORT or none")
    ap.add_argument("--api-port-base", type=int, default=14540, help="API link to 127.0.0.1:BASE+i; 0 = off")
    ap.add_argument("--out", action="append", default=[], help="extra udp:HOST:PORT destination (repeat)")
    ap.add_argument("--bind", default="127.0.0.1", help="local address of the vehicle sockets")
    ap.add_argument("--listen-port-base", type=int, default=0, metavar="BASE",
                    help="vehicle i also listens on UDP BASE+i (PX4 SITL's 18570+i) and answers whoever "
                         "talks to it there, e.g. a planner's udpout:HOST:BASE+i; 0 = off")
    ap.add_argument("--seed", type=int, default=0, help="random seed (initial heading jitter)")
    ap.add_argument("--spacing", type=float, default=5.0, help="metres east between parked vehicles")
    ap.add_argument("--place", action="append", default=[], metavar="X,Y,HEADING",
                    help="where the next vehicle is parked: metres east, north of --home and heading "
                         "in degrees (repeat, in vehicle order; the rest stand in a row)")
    ap.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot",
                    help="what every vehicle presents itself as (per vehicle: --vehicle multirotor:px4)")
    ap.add_argument("--fault", action="append", default=[], help="TIME:SYSID:battery|battery-clear|link[:S]|link-clear")
    ap.add_argument("--protocol-fault", action="append", default=[], choices=FAULT_NAMES, metavar="NAME",
                    help="TEST ONLY: break the MAVLink protocol in one named way (repeatable): "
                         + ", ".join(FAULT_NAMES) + "; see sitl/faults.py")
    ap.add_argument("--mission-store", choices=("staged", "in-place"), default="staged",
                    help="how the ArduPilot personality stores a mission upload: staged (swapped in "
                         "whole on success, the default) or in-place (as real ArduPilot: cut to the "
                         "new count at MISSION_COUNT, each item written as it arrives, so a failed "
                         "upload leaves a mixed mission); PX4 vehicles always stage")
    ap.add_argument("--wind", default=None, metavar="SPEED,DIR",
                    help="constant wind: m/s, degrees it blows FROM (e.g. 8,270 = westerly)")
    ap.add_argument("--signing-key", metavar="KEYFILE",
                    help="MAVLink 2 signing: require signed messages (one passphrase line, as "
                         "MAVProxy's 'signing setup PASSPHRASE') and sign everything sent")
    ns = ap.parse_args(argv)
    if not ns.vehicles:
        ap.error("no vehicles: use --vehicle fixedwing|multirotor or --fixedwing N / --multirotor N")
    try:
        lat, lon, alt = (float(x) for x in ns.home.split(","))
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ValueError
    except ValueError:
        ap.error(f"--home must be LAT,LON,ALT, got {ns.home!r}")
    ns.home_t = (lat, lon, alt)
    if not ns.speedup > 0 or ns.speedup > 1000:
        ap.error("--speedup must be in (0, 1000]")
    if not 1 <= ns.sysid_base or ns.sysid_base + len(ns.vehicles) - 1 > 254:
        ap.error("sysids must stay within 1..254")
    if not 0 <= ns.api_port_base <= 65535 - len(ns.vehicles):
        ap.error("--api-port-base out of range")
    if not 0 <= ns.listen_port_base <= 65535 - len(ns.vehicles):
        ap.error("--listen-port-base out of range")
    try:
        ns.gcs_addr = None if ns.gcs == "none" else _udp(ns.gcs, "--gcs")
        ns.out_addrs = [_udp(o, "--out") for o in ns.out]
        ns.faults = [_fault(f) for f in ns.fault]
        # vehicles without their own ":family" take --autopilot; plain names mean ArduPilot
        ns.vehicles = [k if ":" in k else f"{k}:{ns.autopilot}" for k in ns.vehicles]
        ns.vehicles = [k.removesuffix(":ardupilot") for k in ns.vehicles]
        ns.wind_t = _wind(ns.wind)
        ns.secret = read_key_file(ns.signing_key) if ns.signing_key else None
        ns.places = [_place(p) for p in ns.place]
        if len(ns.places) > len(ns.vehicles):
            raise ValueError(f"{len(ns.places)} --place for {len(ns.vehicles)} vehicles")
    except ValueError as e:
        ap.error(str(e))
    return ns


async def _amain(ns: argparse.Namespace) -> int:
    clock = SimClock(ns.speedup)
    geo = Geo(*ns.home_t)
    fleet = Fleet(geo, ns.vehicles, ns.sysid_base, ns.spacing, clock.unix_usec, ns.places)
    rng = np.random.default_rng(ns.seed)
    if ns.seed:
        fleet.fw = type(fleet.fw)(**{**fleet.fw.__dict__,
                                     "heading": rng.uniform(-0.05, 0.05, len(fleet.planes)) % (2 * np.pi)})
    fleet.faults = list(ns.faults)
    for v in fleet.vehicles:
        if isinstance(v.missions, MissionServer):      # the ArduPilot personality (PX4 stages)
            v.missions.in_place = ns.mission_store == "in-place"
    for v in fleet.vehicles:
        v.params.set("SIM_SPEEDUP", ns.speedup)
    for name in ns.protocol_fault:
        FAULTS.enable(name)
    if ns.protocol_fault:
        print(f"sitl: TEST ONLY protocol faults on: {', '.join(FAULTS.active())}", file=sys.stderr, flush=True)
    if ns.wind_t[0] > 0:
        from .autopilot.nav import wind_vector
        fleet.wind = wind_vector(*ns.wind_t)
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):     # before the startup lines: callers signal after reading them
        loop.add_signal_handler(sig, stop.set)
    links: dict[int, list[Link]] = {}
    for i, v in enumerate(fleet.vehicles):
        dests = []
        if ns.gcs_addr:
            dests.append(("gcs", ns.gcs_addr))
        if ns.api_port_base:
            dests.append(("api", ("127.0.0.1", ns.api_port_base + i)))
        dests += [(f"out{j}", d) for j, d in enumerate(ns.out_addrs)]
        if not dests and not ns.listen_port_base:
            dests.append(("link", None))   # still reachable by whoever talks to it

        def on_message(m, link, v=v):
            out = v.handle(m, fleet.t)
            if out:
                send_all(links[v.sysid], out, link)

        signing = VehicleSigning(ns.secret, clock.unix_wall) if ns.secret else None
        lst = []
        for name, d in dests:
            _, proto = await loop.create_datagram_endpoint(
                lambda name=name, d=d: Link(name, v.sysid, d, on_message, clock.wall, signing),
                local_addr=(ns.bind, 0))
            lst.append(proto)
        if ns.listen_port_base:
            _, proto = await loop.create_datagram_endpoint(
                lambda: Link("listen", v.sysid, None, on_message, clock.wall, signing),
                local_addr=(ns.bind, ns.listen_port_base + i))
            lst.append(proto)
        links[v.sysid] = lst
        fam = getattr(v, "autopilot_family", "ardupilot")
        print(f"sitl: sysid={v.sysid} type={v.kind} " + " ".join(l.describe() for l in lst)
              + (f" autopilot={fam}" if fam != "ardupilot" else "")
              + (" signing=on" if signing else ""), flush=True)
    try:
        await run(fleet, links, clock, stop)
        for v in fleet.vehicles:
            if v.traffic_heard():
                print(f"sitl: sysid={v.sysid} heard {v.traffic_heard()}", flush=True)
    finally:
        for lst in links.values():
            for ln in lst:
                if ln.transport:
                    ln.transport.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    ns = parse_args(argv)
    try:
        return asyncio.run(_amain(ns))
    except KeyboardInterrupt:
        return 0
    except OSError as e:
        sys.stderr.write(f"sitl: error: {e}\n")
        return 2
