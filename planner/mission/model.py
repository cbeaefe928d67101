"""The paper's mission data structures: Mission = {Waypoint, Task, Aircraft}.

Pure values, no I/O: the XML reader builds them, the runtime reads them. The
live state of a flight (which aircraft is WORKING, which task is DONE) is not
stored here; the statuses are defined here so every part of the planner
speaks the same words as the paper (section II.A).

Coordinates: waypoints are local metres on a plane tangent at ``Home``,
x east, y north, altitude relative to home (the paper's Paparazzi waypoints
are UTM-local relative to HOME, see its Fig. 4).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum


class AircraftStatus(str, Enum):
    """The paper's Aircraft Status.

    UNSTARTED: on the ground, not launched. ALIVE: flying and idle, circling
    its standby point (able to take a task). WORKING: flying a task. DEAD:
    lost (battery, link, failsafe); it takes no task until revived.
    """

    UNSTARTED = "UNSTARTED"
    WORKING = "WORKING"
    ALIVE = "ALIVE"
    DEAD = "DEAD"


class TaskStatus(str, Enum):
    """The paper's Task Status.

    UNALLOCATED: nobody has it. ALLOCATED: an aircraft is flying it. DONE:
    finished. FAILED: its aircraft died; it goes back to UNALLOCATED when the
    planner removes it from the dead aircraft (Algorithm 2).
    """

    UNALLOCATED = "UNALLOCATED"
    ALLOCATED = "ALLOCATED"
    DONE = "DONE"
    FAILED = "FAILED"


class AircraftType(str, Enum):
    """What kind of airframe; a task names the type able to do it."""

    FIXED_WING = "fixedwing"
    MULTIROTOR = "multirotor"


@dataclass(frozen=True)
class Home:
    """Geodetic origin of the local frame (degrees; alt in metres AMSL)."""

    lat: float
    lon: float
    alt: float


@dataclass(frozen=True)
class Waypoint:
    """A named point: local metres (x east, y north), alt relative to home.

    ``line`` is where it was declared, so later checks can point at it.
    """

    name: str
    x: float
    y: float
    alt: float
    line: int = 0

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)


# Names that are colours themselves: an aircraft called "red" is drawn red,
# as in the paper's figures.
COLOR_NAMES: frozenset[str] = frozenset({
    "red", "yellow", "blue", "green", "orange", "purple", "magenta", "cyan",
    "black", "white", "gray", "grey", "brown", "pink", "olive", "navy",
    "teal", "lime", "maroon", "gold", "violet", "indigo", "turquoise",
})

# Used, in fleet order, for aircraft whose name is not a colour.
DEFAULT_PALETTE: tuple[str, ...] = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)


def default_color(name: str, index: int) -> str:
    """Colour for an aircraft with no explicit one: its name if that is a
    colour, else the palette entry for its position in the fleet."""
    if name.lower() in COLOR_NAMES:
        return name.lower()
    return DEFAULT_PALETTE[index % len(DEFAULT_PALETTE)]


@dataclass(frozen=True)
class AircraftSpec:
    """One aircraft of the fleet as declared (not its live state).

    ``sysid`` is its MAVLink system id, which is how the planner finds it on
    the wire; ``standby`` names the waypoint it circles when idle.
    """

    name: str
    sysid: int
    type: AircraftType
    standby: str
    cruise_speed: float
    color: str
    line: int = 0


@dataclass(frozen=True)
class SurveyTask:
    """Survey an axis-aligned rectangle given by two opposite corner
    waypoints, by parallel lanes ``spacing`` metres apart.

    ``priority``: higher is more urgent. ``altitude`` None means the
    mission's cruise altitude.
    """

    name: str
    corner1: str
    corner2: str
    spacing: float
    priority: float
    aircraft_type: AircraftType
    altitude: float | None
    line: int = 0


@dataclass(frozen=True)
class TcasSettings:
    """Vertical collision avoidance tuning (seconds, metres).

    Defaults are Paparazzi's TCAS module: checked every 0.5 s, traffic
    advisory at 10 s to closest approach, resolution at 5 s, 10 m horizontal
    and 15 m vertical protection, positions older than 1.5 s ignored. The
    altitude band bounds the climb/descend manoeuvre (relative to home).
    """

    period: float = 0.5
    tau_ta: float = 10.0
    tau_ra: float = 5.0
    dmod: float = 10.0
    alim: float = 15.0
    max_age: float = 1.5
    min_altitude: float = 20.0
    max_altitude: float = 150.0


@dataclass(frozen=True)
class Mission:
    """Everything a run needs from the mission file.

    ``waypoints`` keeps file order; it is excluded from the hash (a mapping
    is not hashable) but not from equality. ``source`` is the file it came
    from, for messages.
    """

    name: str
    home: Home
    waypoints: Mapping[str, Waypoint] = field(hash=False)
    aircraft: tuple[AircraftSpec, ...]
    tasks: tuple[SurveyTask, ...]
    cruise_altitude: float
    loiter_radius: float
    launch_interval: float
    heartbeat_timeout: float
    priority_weight: float
    landing_approach: str | None
    landing_touchdown: str | None
    tcas: TcasSettings
    source: str

    def waypoint(self, name: str) -> Waypoint:
        """The waypoint called ``name``; KeyError if none (a validated
        mission's references always resolve, so a miss is a bug)."""
        try:
            return self.waypoints[name]
        except KeyError:
            raise KeyError(f"no waypoint named {name!r} in mission {self.name!r}") from None

    def aircraft_named(self, name: str) -> AircraftSpec:
        """The aircraft called ``name``; KeyError if none."""
        for spec in self.aircraft:
            if spec.name == name:
                return spec
        raise KeyError(f"no aircraft named {name!r} in mission {self.name!r}")

    def aircraft_by_sysid(self, sysid: int) -> AircraftSpec | None:
        """The aircraft with MAVLink system id ``sysid``, or None: traffic
        from a sysid outside the fleet is normal on a shared link (a GCS,
        a stranger), so it is not an error."""
        for spec in self.aircraft:
            if spec.sysid == sysid:
                return spec
        return None

    def task_named(self, name: str) -> SurveyTask:
        """The task called ``name``; KeyError if none."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(f"no task named {name!r} in mission {self.name!r}")
