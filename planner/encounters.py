"""Seeded encounters for testing the TCAS with real flights.

An encounter is two or more aircraft whose paths, flown from where they are
parked to their standby points (the paper's step 2, through the planner's
ordinary run path), meet at one point at one time. The generator is pure: it
places the parking spots, headings and standby points from a `Profiles`
object that says where an aircraft of a kind is t seconds after its launch
(along its heading, across it, and its altitude), which the caller measures
on the vehicles it will fly (scripts/tcas_encounters.py measures the
built-in SITL). Randomness (seeded) is in the miss distances, the vertical
offsets, the angles and the encounter's place.

Classes: head-on, crossing at 45/90/135 degrees, overtaking (a fixed wing
catching a multirotor), one climbing or one descending through the other's
level, exactly co-altitude, three and four converging, one head-on against
two in trail (one conflict after the other, on one line: its miss distance
does not depend on launch timing), fixed wing against multirotor.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Protocol

CLASSES = ("head-on", "crossing-45", "crossing-90", "crossing-135", "overtaking", "climbing-through",
           "descending-through", "co-altitude", "converging-3", "converging-4", "head-on-in-trail",
           "fixedwing-multirotor")
FIXED, COPTER = "fixedwing", "multirotor"
CELL = 3000.0          # m between encounter centres: no two encounters interact
MAX_MISS = 5.0         # m of horizontal miss at most (DMOD is 10 m by default)
MAX_DZ = 6.0           # m of vertical offset at most (ALIM is 15 m by default)
TRAIL = 4.0            # s between two aircraft in trail


class Profiles(Protocol):
    """How the aircraft that will fly the encounters move after launch."""

    leg: float     # m from the parking spot to the standby point

    def position(self, kind: str, alt: float, t: float) -> tuple[float, float, float]:
        """(along the heading, to the right of it, altitude), t s after launch."""
        ...

    def level_time(self, kind: str, alt: float) -> float:
        """When it is established at `alt` on its way to the standby point."""
        ...

    def time_at_altitude(self, kind: str, alt: float, z: float) -> float:
        """When, climbing or descending to `alt`, it passes `z`."""
        ...

    def launch_gap(self, kind: str) -> float:
        """s from this aircraft's launch to the next one's."""
        ...


@dataclass(frozen=True)
class Flight:
    sysid: int
    kind: str
    start: tuple[float, float]            # parked here (x east, y north; m about home)
    heading: float                        # degrees from north, toward the standby point
    standby: tuple[float, float, float]   # x, y, alt
    launch: float                         # s after the encounter's first launch

    @property
    def name(self) -> str:
        return f"ac{self.sysid}"


@dataclass(frozen=True)
class Encounter:
    index: int
    cls: str
    flights: tuple[Flight, ...]
    centre: tuple[float, float]
    cpa_time: float            # s after the encounter's first launch
    miss: float                # nominal horizontal miss distance, m
    dz: float                  # nominal vertical offset at the meeting point, m

    @property
    def pairs(self) -> list[tuple[int, int]]:
        ids = [f.sysid for f in self.flights]
        return [(a, b) for i, a in enumerate(ids) for b in ids[i + 1:]]


def _unit(deg: float) -> tuple[float, float]:
    return math.sin(math.radians(deg)), math.cos(math.radians(deg))


def _design(cls: str, rng: random.Random) -> tuple[list[tuple[str, float, float, float | None, float]], float, float]:
    """Per aircraft (kind, heading offset deg, level alt, crossing altitude or
    None for level flight, s after the meeting time it reaches the meeting
    point), the miss distance and the vertical offset."""
    miss = rng.uniform(0.0, MAX_MISS)
    dz = rng.uniform(-MAX_DZ, MAX_DZ)
    base = rng.choice([50.0, 60.0, 70.0])
    if cls == "head-on":
        return [(FIXED, 0.0, base, None, 0.0), (FIXED, 180.0, base + dz, None, 0.0)], miss, dz
    if cls.startswith("crossing-"):
        angle = float(cls.split("-")[1]) * rng.choice([-1, 1])
        return [(FIXED, 0.0, base, None, 0.0), (FIXED, angle, base + dz, None, 0.0)], miss, dz
    if cls == "overtaking":
        return [(FIXED, 0.0, base, None, 0.0), (COPTER, 0.0, base + dz, None, 0.0)], miss, dz
    if cls == "co-altitude":
        angle = rng.uniform(60.0, 180.0) * rng.choice([-1, 1])
        return [(FIXED, 0.0, base, None, 0.0), (FIXED, angle, base, None, 0.0)], miss, 0.0
    if cls == "climbing-through":
        level = rng.choice([42.0, 44.0, 46.0])
        return [(FIXED, 0.0, level, None, 0.0), (FIXED, rng.uniform(90.0, 180.0), 100.0, level, 0.0)], miss, 0.0
    if cls == "descending-through":
        level = rng.choice([30.0, 32.0])
        return [(FIXED, 0.0, level, None, 0.0), (FIXED, rng.uniform(90.0, 180.0), 20.0, level, 0.0)], miss, 0.0
    if cls in ("converging-3", "converging-4"):
        n = int(cls[-1])
        return [(FIXED, 360.0 * k / n + rng.uniform(-10, 10), base + rng.uniform(-MAX_DZ, MAX_DZ) / 2, None, 0.0)
                for k in range(n)], miss, 0.0
    if cls == "head-on-in-trail":
        return [(FIXED, 0.0, base, None, 0.0), (FIXED, 180.0, base + dz, None, 0.0),
                (FIXED, 180.0, base - dz / 2, None, TRAIL)], miss, dz
    if cls == "fixedwing-multirotor":
        angle = rng.uniform(90.0, 180.0) * rng.choice([-1, 1])
        return [(FIXED, 0.0, base, None, 0.0), (COPTER, angle, base + dz, None, 0.0)], miss, dz
    raise ValueError(f"unknown encounter class {cls!r} (one of {', '.join(CLASSES)})")


def make_encounter(index: int, cls: str, seed: int, profiles: Profiles, first_sysid: int,
                   centre: tuple[float, float]) -> Encounter:
    """One encounter of class `cls`: every aircraft reaches the meeting
    point (offset by the miss distance) at the same moment (or its delay
    after it)."""
    rng = random.Random(f"{seed}:{index}:{cls}")
    design, miss, dz = _design(cls, rng)
    # Launch order: level flights first, then the one whose meeting time is
    # fixed by its climb or descent (it has to come to the level ones);
    # multirotors last (the planner waits for their climb before launching
    # the next aircraft).
    design.sort(key=lambda d: (d[0] == COPTER, d[3] is not None))
    launches, t = [], 0.0
    for kind, *_ in design:
        launches.append(t)
        t += profiles.launch_gap(kind)
    need = []
    for (kind, _, alt, through, delay), launch in zip(design, launches):
        if through is not None:
            need.append(("at", launch + profiles.time_at_altitude(kind, alt, through) - delay))
        else:
            need.append(("after", launch + profiles.level_time(kind, alt) + 0.5 - delay))
    fixed = [t for how, t in need if how == "at"]
    cpa = max(t for how, t in need if how == "after")
    if fixed:
        if cpa > fixed[0] + 1e-9:
            raise ValueError(f"encounter {index} ({cls}): the level aircraft is not level when the "
                             f"other passes its altitude ({cpa:.1f} s > {fixed[0]:.1f} s); "
                             "use a longer launch interval")
        cpa = fixed[0]
    heading0 = rng.uniform(0.0, 360.0)
    across = _unit(heading0 + 90.0)          # the miss is taken across the first track
    flights = []
    for k, ((kind, offset, alt, through, delay), launch) in enumerate(zip(design, launches)):
        heading = (heading0 + offset) % 360.0
        ux, uy = _unit(heading)
        rx, ry = uy, -ux                              # to the right of the heading
        along, right, _ = profiles.position(kind, alt, cpa + delay - launch)
        side = miss / 2 if k == 0 else -miss / 2 if k == 1 or delay else 0.0
        # where it must be at the meeting time: the centre, shifted for the miss
        mx, my = centre[0] + side * across[0], centre[1] + side * across[1]
        sx, sy = mx - along * ux - right * rx, my - along * uy - right * ry
        standby = (sx + profiles.leg * ux, sy + profiles.leg * uy, alt)
        flights.append(Flight(first_sysid + k, kind, (sx, sy), heading, standby, launch))
    return Encounter(index, cls, tuple(flights), centre, cpa, miss, dz)


def generate(seed: int, classes: list[str] | tuple[str, ...] = CLASSES, per_class: int = 1,
             profiles: Profiles | None = None, columns: int = 4) -> list[Encounter]:
    """`per_class` encounters of each class, one cell apart, sysids from 1 in
    launch order."""
    if profiles is None:
        raise ValueError("generate() needs the flight profiles of the vehicles")
    out: list[Encounter] = []
    sysid = 1
    for k, cls in enumerate(c for c in classes for _ in range(per_class)):
        centre = ((k % columns) * CELL, (k // columns) * CELL + CELL)
        enc = make_encounter(k, cls, seed, profiles, sysid, centre)
        out.append(enc)
        sysid += len(enc.flights)
    if sysid - 1 > 254:
        raise ValueError(f"{sysid - 1} aircraft: more than MAVLink's 254 sysids")
    return out


def mission_xml(name: str, encounters: list[Encounter], home: tuple[float, float, float],
                launch_interval: float, tcas_attributes: str = "") -> str:
    """The mission file that flies the encounters: no tasks, one standby
    point per aircraft, the launch interval the profiles assumed."""
    wps = ['    <waypoint name="HOME" x="0" y="0" alt="0"/>']
    fleet = []
    for enc in encounters:
        for f in enc.flights:
            x, y, alt = f.standby
            wps.append(f'    <waypoint name="SB{f.sysid}" x="{x:.2f}" y="{y:.2f}" alt="{alt:.1f}"/>')
            speed = 15 if f.kind == FIXED else 10
            fleet.append(f'    <aircraft name="{f.name}" sysid="{f.sysid}" type="{f.kind}" '
                         f'standby="SB{f.sysid}" cruise_speed="{speed}"/>')
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<!-- {len(encounters)} TCAS encounters generated by planner.encounters -->",
        f'<mission name="{name}">',
        f'  <home lat="{home[0]}" lon="{home[1]}" alt="{home[2]}"/>',
        f'  <settings cruise_altitude="60" loiter_radius="60" launch_interval="{launch_interval:g}" '
        # the encounters are departures that meet: not held apart (planner.departures)
        'heartbeat_timeout="5" departures="free"/>',
        f"  <tcas {tcas_attributes}/>",
        "  <waypoints>", *wps, "  </waypoints>",
        "  <fleet>", *fleet, "  </fleet>",
        "</mission>", ""])


def sitl_arguments(encounters: list[Encounter]) -> list[str]:
    """`python -m sitl` arguments that park every aircraft where its
    encounter wants it, in sysid order."""
    args: list[str] = []
    for f in sorted((f for e in encounters for f in e.flights), key=lambda f: f.sysid):
        # "--place=" keeps argparse from reading a negative x as an option
        args += ["--vehicle", f.kind, f"--place={f.start[0]:.3f},{f.start[1]:.3f},{f.heading:.3f}"]
    return args
