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

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

from planner.coverage import SweepZone, centroid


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


class Objective(str, Enum):
    """What the allocation minimises (``<settings objective=...>``).

    MINISUM: the sum of the aircraft's times (total flying effort).
    MINIMAX: the time the last task is done (the makespan). A str enum, so
    ``mission.objective == "minisum"`` holds.
    """

    MINISUM = "minisum"
    MINIMAX = "minimax"


# Flight time (s) at cruise on a full battery when <aircraft> gives no
# ``endurance``; and the fraction of it kept to come back and land.
DEFAULT_ENDURANCE: Mapping[AircraftType, float] = {
    AircraftType.FIXED_WING: 1500.0,
    AircraftType.MULTIROTOR: 1200.0,
}
DEFAULT_RESERVE = 0.2

# Capabilities an aircraft has by its type alone: its type name, and "hover"
# for a multirotor. ``capabilities="camera"`` adds to these.
IMPLIED_CAPABILITIES: Mapping[AircraftType, frozenset[str]] = {
    AircraftType.FIXED_WING: frozenset({"fixedwing"}),
    AircraftType.MULTIROTOR: frozenset({"multirotor", "hover"}),
}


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

    ``capabilities``: what it carries or can do beyond its type (free
    words such as "camera", "lidar"); see :attr:`all_capabilities`.
    ``endurance``: seconds of flight at cruise on a full battery; None
    means the type's default (``DEFAULT_ENDURANCE``; the reader always
    fills it in). ``reserve``: fraction of the battery kept to return.
    """

    name: str
    sysid: int
    type: AircraftType
    standby: str
    cruise_speed: float
    color: str
    line: int = 0
    capabilities: frozenset[str] = frozenset()
    endurance: float | None = None
    reserve: float = DEFAULT_RESERVE

    @functools.cached_property
    def all_capabilities(self) -> frozenset[str]:
        """Declared capabilities plus those implied by the type
        (``IMPLIED_CAPABILITIES``)."""
        return self.capabilities | IMPLIED_CAPABILITIES[self.type]

    @property
    def full_endurance(self) -> float:
        """Seconds of flight at cruise on a full battery."""
        return self.endurance if self.endurance is not None else DEFAULT_ENDURANCE[self.type]

    def usable_time(self, battery: float = 1.0) -> float:
        """Seconds of cruise flight left to spend on tasks with ``battery``
        (fraction 0..1 of a full charge, e.g. BATTERY_STATUS
        battery_remaining / 100) once the reserve is kept:
        full_endurance × max(0, battery − reserve)."""
        return self.full_endurance * max(0.0, min(battery, 1.0) - self.reserve)


@dataclass(frozen=True)
class SurveyTask:
    """Survey a zone by parallel lanes ``spacing`` metres apart.

    The zone is either the axis-aligned rectangle with opposite corner
    waypoints ``corner1`` and ``corner2``, or (``vertices`` non-empty) the
    convex polygon through those waypoints, in which case ``corner1`` and
    ``corner2`` are "" (use :attr:`is_polygon` or :meth:`Mission.zone`).

    ``priority``: higher is more urgent. ``altitude`` None means the
    mission's cruise altitude. When the file gave a sensor footprint,
    ``hfov`` (degrees) and ``side_overlap`` say so and ``spacing`` is the
    one computed from them at the survey altitude. ``needs``: capabilities
    the aircraft must have beyond being of ``aircraft_type``.
    ``max_aircraft``: how many aircraft may split the zone between them.
    """

    name: str
    corner1: str
    corner2: str
    spacing: float
    priority: float
    aircraft_type: AircraftType
    altitude: float | None
    line: int = 0
    vertices: tuple[str, ...] = ()
    hfov: float | None = None
    side_overlap: float | None = None
    needs: frozenset[str] = frozenset()
    max_aircraft: int = 1     # >1: the zone may be shared when that finishes sooner

    @property
    def is_polygon(self) -> bool:
        return bool(self.vertices)

    @property
    def zone_waypoints(self) -> tuple[str, ...]:
        """The waypoint names defining the zone (polygon vertices, or the
        two corners)."""
        return self.vertices if self.vertices else (self.corner1, self.corner2)


@dataclass(frozen=True)
class InspectTask:
    """Go to waypoint ``point`` and hover there (a multirotor; a fixed wing
    would circle it) for ``duration`` seconds, e.g. to look at a structure.

    ``altitude`` None means the waypoint's own altitude. ``needs`` as for
    :class:`SurveyTask`.
    """

    name: str
    point: str
    duration: float
    priority: float
    aircraft_type: AircraftType = AircraftType.MULTIROTOR
    needs: frozenset[str] = frozenset()
    altitude: float | None = None
    line: int = 0


MissionTask = SurveyTask | InspectTask


def can_do(spec: AircraftSpec, task: MissionTask) -> bool:
    """Whether aircraft ``spec`` can do ``task``: it is of the task's
    ``aircraft_type`` and has every capability in the task's ``needs``."""
    return spec.type == task.aircraft_type and task.needs <= spec.all_capabilities


@dataclass(frozen=True)
class FenceZone:
    """A geofence zone as QGroundControl plans hold it: a polygon through
    waypoints, or a circle about one; inclusion (stay inside) or exclusion.
    Kept so that a converted plan exports back whole; not flown."""

    inclusion: bool
    vertices: tuple[str, ...] = ()   # polygon
    center: str = ""                 # circle
    radius: float = 0.0


@dataclass(frozen=True)
class TcasSettings:
    """Vertical collision avoidance tuning (seconds, metres).

    Defaults are Paparazzi's TCAS module: checked every 0.5 s, traffic
    advisory at 10 s to closest approach, resolution at 5 s, 10 m horizontal
    and 15 m vertical protection, positions older than 1.5 s ignored. The
    altitude band bounds the climb/descend manoeuvre (relative to home): the
    minimum safe height and the geofence ceiling. ``zthr`` is the vertical
    threshold of the alerts (Paparazzi's 2 x ALIM); ``hmd`` the horizontal
    miss distance filter of TCAS II (no resolution for a pair whose straight
    paths pass farther apart than that; 0, the default, is off: a circling
    aircraft's straight-line prediction would hold a real conflict back); an
    aircraft moving against
    its advisory for ``reversal_cycles`` cycles makes the pair reverse; an
    advisory ends after ``clear_cycles`` cycles of divergence, or of ALIM
    vertical separation while tau is beyond ``tau_ta`` (hysteresis).
    """

    period: float = 0.5
    tau_ta: float = 10.0
    tau_ra: float = 5.0
    dmod: float = 10.0
    alim: float = 15.0
    max_age: float = 1.5
    min_altitude: float = 20.0
    max_altitude: float = 150.0
    zthr: float = 30.0
    hmd: float = 0.0
    reversal_cycles: int = 4
    clear_cycles: int = 2


@dataclass(frozen=True)
class Mission:
    """Everything a run needs from the mission file.

    ``waypoints`` keeps file order; it is excluded from the hash (a mapping
    is not hashable) but not from equality. ``source`` is the file it came
    from, for messages. ``tasks`` holds every task in file order, surveys
    and inspections mixed: check ``isinstance(task, SurveyTask)`` before
    reading ``corner1`` (or use :attr:`surveys`).
    """

    name: str
    home: Home
    waypoints: Mapping[str, Waypoint] = field(hash=False)
    aircraft: tuple[AircraftSpec, ...]
    tasks: tuple[SurveyTask | InspectTask, ...]
    cruise_altitude: float
    loiter_radius: float
    launch_interval: float
    heartbeat_timeout: float
    priority_weight: float
    landing_approach: str | None
    landing_touchdown: str | None
    tcas: TcasSettings
    source: str
    objective: Objective = Objective.MINISUM
    geofence: tuple["FenceZone", ...] = ()
    rally: tuple[str, ...] = ()     # rally point waypoint names
    # False (settings departures="free"): launches are not held for their ways to
    # cross (planner.departures); for TCAS encounter runs, whose departures meet by design
    separated_departures: bool = True
    # each valid survey zone, checked and framed once (sweep_zone)
    _sweep_zones: dict[str, tuple[SurveyTask, SweepZone]] = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        zones = {}
        for task in self.tasks:
            if isinstance(task, SurveyTask):
                try:
                    zones[task.name] = (task, SweepZone.of(self.zone(task)))
                except (ValueError, KeyError):
                    pass    # a mission made in code with a bad zone: sweep_zone says why
        object.__setattr__(self, "_sweep_zones", zones)

    def sweep_zone(self, task: SurveyTask) -> SweepZone:
        """The survey's zone ready to lay lanes in (planner.coverage.SweepZone);
        ValueError if it is not a convex polygon. A part of a shared zone,
        not in the file, is checked when asked for."""
        return self._framed(task) or SweepZone.of(self.zone(task))

    def _framed(self, task: SurveyTask) -> SweepZone | None:
        """The zone framed when the mission was made, if `task` is the file's."""
        known = self._sweep_zones.get(task.name)
        return known[1] if known is not None and known[0] is task else None

    @property
    def surveys(self) -> tuple[SurveyTask, ...]:
        return tuple(t for t in self.tasks if isinstance(t, SurveyTask))

    @property
    def inspections(self) -> tuple[InspectTask, ...]:
        return tuple(t for t in self.tasks if isinstance(t, InspectTask))

    def can_do(self, spec: AircraftSpec, task: SurveyTask | InspectTask) -> bool:
        """Whether aircraft ``spec`` can do ``task`` (type and needs); see
        :func:`can_do`."""
        return can_do(spec, task)

    def zone(self, task: SurveyTask) -> tuple[tuple[float, float], ...]:
        """The survey zone as polygon vertices in local metres: the polygon's
        waypoints in file order, or the rectangle's four corners
        counter-clockwise from south-west. Feed it to
        ``planner.coverage.polygon_lanes``."""
        if task.vertices:
            return tuple(self.waypoint(v).xy for v in task.vertices)
        a, b = self.waypoint(task.corner1), self.waypoint(task.corner2)
        x_lo, x_hi = sorted((a.x, b.x))
        y_lo, y_hi = sorted((a.y, b.y))
        return ((x_lo, y_lo), (x_hi, y_lo), (x_hi, y_hi), (x_lo, y_hi))

    def task_point(self, task: SurveyTask | InspectTask) -> tuple[float, float]:
        """A representative point of the task (m): the inspected waypoint,
        or the centroid of the survey zone's vertices."""
        if isinstance(task, InspectTask):
            return self.waypoint(task.point).xy
        zone = self._framed(task)
        return zone.centre if zone is not None else centroid(self.zone(task))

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

    def task_named(self, name: str) -> SurveyTask | InspectTask:
        """The task called ``name``; KeyError if none."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(f"no task named {name!r} in mission {self.name!r}")
