"""Live state of a run: each aircraft's and task's status, with every
transition logged to the timeline (the paper's statuses, section II.A)."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..coverage import Lane
from ..mission.model import AircraftSpec, AircraftStatus, InspectTask, SurveyTask, TaskStatus
from ..profiles import AutopilotProfile
from .missions import PlannedMission
from .timeline import Timeline


@dataclass
class Aircraft:
    spec: AircraftSpec
    status: AircraftStatus = AircraftStatus.UNSTARTED
    task: str | None = None
    profile: AutopilotProfile | None = None
    plan: PlannedMission | None = None
    planned_altitude: float = 0.0
    launched: bool = False
    death: tuple[float, float, float] | None = None   # where it died (x, y, alt)
    # the altitudes it may be at when it died unheard (lost_link.lost_band)
    death_band: tuple[float, float] | None = None
    # mission time by which an unheard one must be down: the flight time its
    # battery had left when last heard (inf: not lost in flight)
    aloft_until: float = float("inf")
    death_reason: str = ""
    revive_requested: bool = False   # the operator cleared its failure
    reviving: bool = False           # its standby mission is being sent
    standby_pending: bool = False    # revived, on its way back to standby
    # DEAD and coming down on a landing (the operator's, a relief's, or its
    # own battery failsafe's): still traffic, and still steerable by TCAS
    landing: bool = False
    # DEAD, told to land, circling at its holding altitude until the
    # approach is free (planner.landings); planned_altitude is that altitude
    holding: bool = False
    # the planner's own launch (standby upload and start commands) is in
    # flight: not to be given a task until it has ended, or the launch's
    # late commands would land on the task's mission (the soak, seed 100013)
    launching: bool = False

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def idle(self) -> bool:
        return self.status is AircraftStatus.ALIVE and self.task is None and not self.launching


@dataclass
class Task:
    spec: SurveyTask | InspectTask
    status: TaskStatus = TaskStatus.UNALLOCATED
    aircraft: str | None = None
    lanes: list[Lane] = field(default_factory=list)
    next_lane: int = 0            # the first lane not yet flown
    flown_by: list[str] = field(default_factory=list)
    # A zone shared between aircraft: the parent keeps the whole zone's lanes
    # and is DONE when every part is; each part is a task of its own.
    parts: list[str] = field(default_factory=list)
    parent: str | None = None

    @property
    def name(self) -> str:
        return self.spec.name


@dataclass
class RunState:
    aircraft: dict[str, Aircraft]
    tasks: dict[str, Task]
    timeline: Timeline
    version: int = 0     # bumped on every status change: "has anything changed?"
    _by_sysid: dict[int, Aircraft] = field(default_factory=dict, repr=False)

    def set_aircraft(self, now: float, ac: Aircraft, status: AircraftStatus, why: str) -> None:
        if ac.status is status:
            return
        self.timeline.add(now, "status", ac.name, f"{ac.status.value} -> {status.value}: {why}")
        ac.status = status
        self.version += 1

    def set_task(self, now: float, task: Task, status: TaskStatus, why: str) -> None:
        if task.status is status:
            return
        self.timeline.add(now, "task", task.name, f"{task.status.value} -> {status.value}: {why}")
        task.status = status
        self.version += 1

    def by_sysid(self, sysid: int) -> Aircraft | None:
        """Called for every message heard: a dict, not a scan of the fleet."""
        index = self._by_sysid
        if len(index) != len(self.aircraft):
            index = self._by_sysid = {ac.spec.sysid: ac for ac in self.aircraft.values()}
        return index.get(sysid)
