"""Algorithm 3 of the paper over MAVLink: standby, allocate, execute, replan.

The controller owns the run's state; everything it learns comes from the
vehicles' telemetry and everything it decides goes out as mission uploads and
commands through the hub. Pure decisions (allocation, coverage, TCAS) are
called from here; this module does the orchestration and the bookkeeping.
"""
from __future__ import annotations

import asyncio
import math
import re
from dataclasses import dataclass, field, replace

from ..allocation import Candidate, Job, allocate
from ..clock import MissionClock
from ..coverage import Lane, lanes_length, plan_split, should_split, turn_radius
from ..departures import Airspace, Traffic, climb_out_length, conflicts, departure
from ..errors import MavcoopError
from ..geo import GeoOrigin
from ..link.command_client import CommandOutcome, CommandTransaction
from ..link.hub import Hub
from ..link.mission_client import (MissionDownload, MissionUpload, TransferOutcome, TransferResult,
                                   mission_crc, mission_difference)
from ..link.telemetry import FleetTelemetry, VehicleState, link_lost
from ..link.wire import AUTOPILOT_COMPID, MAV, enum_name
from ..mission.model import AircraftStatus, AircraftType, InspectTask, Mission, SurveyTask, TaskStatus
from ..profiles import Here, UnsupportedAutopilot, profile_for
from ..routing import Objective, Vehicle, Work, one_task_feasible, plan_fleet, route_timing
from .avoidance import ADVISORY_RATES, AdvisoryRecord, Avoidance
from .crashes import describe, watch
from .landing import FieldTower
from .lost_link import deconflicted_altitude, lost_band, passes_near
from .missions import TAKEOFF_ALTITUDE, MissionBuilder, PlannedMission
from .phases import PhaseClock, PhaseSample
from .search_process import SearchProcess
from .state import Aircraft, RunState, Task
from .timeline import Timeline

# mission items whose z is an altitude the aircraft flies to
ALTITUDE_COMMANDS = frozenset({MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_LOITER_UNLIM,
                               MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_LOITER_TURNS,
                               MAV.MAV_CMD_NAV_LOITER_TO_ALT})
START_SETTLE = 1.0        # mission s after a start before MISSION_CURRENT counts as its answer
START_CHECK = 6.0         # mission s a started aircraft may still report its standby circle
START_TRIES = 3           # times a start is sent again when the vehicle stays on its circle
# A mode the planner does not fly in counts once a later HEARTBEAT, this many
# mission s on, still reports it: a lossy link that reorders delivered one
# from before a start after the start's ACK (soak seed 100096: a copter
# declared DEAD for an RTL it had left, which then flew its task unsteered).
MODE_CONFIRM = 0.9
CONTROL_PERIOD = 0.2      # mission seconds between control cycles
LAUNCH_ATTEMPTS = 4       # standby uploads + launch commands before an aircraft is counted out
LAUNCH_RETRY_WAIT = 3.0   # mission seconds between two launch attempts
DEPARTURE_WAIT = 60.0     # mission seconds a launch waits before the timeline says what holds it
STANDBY_GRACE = 120.0     # mission s past 3 x its flight time a launched aircraft has to be seen circling
STALE_CURRENT_S = 2.0     # mission s after a start before MISSION_CURRENT counts as progress
BANK_LIMIT_DEG = 35.0     # planning assumption for the turn radius outside zones
UPLOAD_SETTLE = 15.0      # mission s the run's end waits for uploads in flight (2 x GIVE_UP)
RESTORE_LIMIT = 60.0      # mission s a failed upload's read-back and restore may take, in all
READ_BACK_WAIT = 12.0     # mission s of DENIED read-backs (an ArduPilot still in the cut upload: 8 s)


class RunError(MavcoopError):
    pass


@dataclass(frozen=True)
class OperatorEvent:
    time: float
    action: str      # "kill"
    aircraft: str


@dataclass
class RunOptions:
    fleet_timeout: float = 60.0       # mission seconds to wait for every aircraft
    max_duration: float = 3600.0      # mission seconds before the run gives up
    tcas: bool = True
    events: list[OperatorEvent] = field(default_factory=list)


@dataclass(frozen=True)
class UploadRecord:
    """One mission upload and how it ended (the run report lists them all)."""
    time: float
    name: str
    sysid: int
    items: int
    result: str          # TransferResult value: success, rejected, timeout
    detail: str
    item: int | None     # the item a failure happened at
    crc: int             # mission_crc of what was sent (home excluded where the vehicle sets it)


@dataclass
class _StartCheck:
    """A task start to be seen flown: `parked` once the vehicle reported its
    standby circle after it (START_SETTLE s, for reports already on the way)."""

    at: float
    tries: int = 0
    parked: bool = False


class MissionController:
    def __init__(self, mission: Mission, hub: Hub, clock: MissionClock,
                 timeline: Timeline, options: RunOptions | None = None) -> None:
        self.mission = mission
        self.hub = hub
        self.clock = clock
        self.timeline = timeline
        self.options = options or RunOptions()
        self.origin = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
        self.telemetry = FleetTelemetry(self.origin, clock.now)
        hub.subscribe(self.telemetry.on_message)
        self.telemetry.listeners.append(self._on_vehicle_message)
        self.builder = MissionBuilder(mission, self.origin)
        self.state = RunState(
            {a.name: Aircraft(a, planned_altitude=mission.cruise_altitude) for a in mission.aircraft},
            {t.name: Task(t) for t in mission.tasks}, timeline)
        self.phases = PhaseClock(recorded=lambda: timeline.recording,
                                 recorded_cpu=lambda: timeline.recording_cpu)
        # TCAS on the wire (planner.runtime.avoidance); None when turned off
        self.avoidance = Avoidance(mission.tcas, hub, clock, timeline, self.telemetry,
                                   self.state.aircraft.values, self._here) if self.options.tcas else None
        self.uploads: list[UploadRecord] = []
        self.search = SearchProcess()     # the route search, out of this process's GIL
        self.tracks: dict[str, list[tuple[float, float, float, float]]] = {
            a.name: [] for a in mission.aircraft}
        self._pending_events = sorted(self.options.events, key=lambda e: e.time)
        self._background: set[asyncio.Task] = set()
        self._started = False
        self._initialised = False   # every aircraft was sent to its standby point (step 2)
        self._departing: set[str] = set()   # aircraft whose launch is under way
        # where a departing aircraft was still to fly when it died (a lost
        # link: it may fly on unseen, its mission's way to its standby point)
        self._departure_at_death: dict[str, tuple[Airspace, ...]] = {}
        # the aircraft whose airspace others' tasks keep clear of (_holders), at the last look
        self._holders: frozenset[str] = frozenset()
        self._t_end = math.inf             # mission time the run gives up at (set by run)
        self._replan_needed = False
        self._death_pending: list[str] = []
        self._stop = asyncio.Event()
        self._flying: dict[str, tuple[int, bool]] = {}   # name -> (landed state, armed)
        self._planned_version = -1
        self._changed_while_planning = False
        self._started_at: dict[str, float] = {}   # aircraft -> when its task mission started
        # aircraft -> mission time by which its accepted launch must be seen circling
        self._standby_due: dict[str, float] = {}
        self._relanded: dict[str, int] = {}   # relaunches that found it landed, per aircraft
        self._off_mission: dict[str, float] = {}   # first HEARTBEAT in a mode not the planner's
        self._last_current: dict[str, int] = {}   # aircraft -> MISSION_CURRENT seq seen last
        self._start_checks: dict[str, _StartCheck] = {}   # task starts not yet seen flown
        self.finished_reason = ""
        self._crash: tuple[str, BaseException] | None = None   # the first background task that raised
        self.tower = FieldTower(self, self._spawn)

    # -- helpers -------------------------------------------------------------
    @property
    def advisories(self) -> list[AdvisoryRecord]:
        return self.avoidance.advisories if self.avoidance is not None else []

    def in_resolution(self, sysid: int) -> bool:
        """Whether TCAS has a resolution advisory in force for this aircraft."""
        return self.avoidance is not None and self.avoidance.tcas.in_resolution(sysid)

    def now(self) -> float:
        return self.clock.now()

    def vehicle(self, ac: Aircraft) -> VehicleState:
        return self.telemetry.get(ac.spec.sysid)

    def _spawn(self, coro) -> asyncio.Task:
        task = watch(asyncio.get_running_loop().create_task(coro, name=coro.__qualname__), self._crashed)
        self._background.add(task)
        task.add_done_callback(self._background.discard)
        return task

    def _crashed(self, name: str, exc: BaseException) -> None:
        """A background task raised: a bug, and what it was doing will
        never happen. End the run now (run() raises RunError) rather than
        wait for the --max-duration."""
        if self._crash is None:
            self._crash = (name, exc)
            self.stop(describe(name, exc))

    async def command(self, txn: CommandTransaction) -> CommandOutcome:
        outcome: CommandOutcome = await self.hub.run(txn)
        return outcome

    async def upload(self, ac: Aircraft, plan: PlannedMission) -> TransferOutcome:
        home0 = ac.profile.home_at_seq0 if ac.profile is not None else True
        txn = MissionUpload(ac.spec.sysid, AUTOPILOT_COMPID, list(plan.items), home_at_seq0=home0)
        try:
            outcome: TransferOutcome = await self.hub.run(txn)
        except asyncio.CancelledError:
            # cut off (the run ends with it still in flight): the hub has
            # cancelled it on the wire; the report still says where and why
            if txn.outcome is not None:
                self._record_upload(ac, plan, txn.outcome, home0)
                self.timeline.add(self.now(), "error", ac.name, f"mission upload {txn.outcome.detail}")
            raise
        previous = ac.plan
        if outcome.ok or not txn.requested or previous is None or previous is plan:
            self._record_upload(ac, plan, outcome, home0)
            return outcome
        if self._stop.is_set():
            # the run's end: its settle bounds every upload, and a restore would outlast it
            outcome = replace(outcome, detail=outcome.detail + "; previous mission not checked nor "
                              "restored: the run is ending")
            self._record_upload(ac, plan, outcome, home0)
            return outcome
        return await self._after_failed_upload(ac, plan, previous, outcome, home0)

    async def _after_failed_upload(self, ac: Aircraft, plan: PlannedMission, previous: PlannedMission,
                                   outcome: TransferOutcome, home0: bool) -> TransferOutcome:
        """An upload failed part way, after the vehicle asked for items: real
        ArduPilot wrote them in place over its previous mission (and cut it
        to the new count), so it may now fly a mixed mission; PX4 and staged
        vehicles kept the previous one. Read the mission back: the previous
        one intact, nothing is sent; the new one whole, the upload did
        succeed; anything else, upload the previous plan again (recorded as an
        upload of it, after this failure) and read it back. Bounded by
        RESTORE_LIMIT mission seconds; the failure's detail says what came of it."""
        first = 1 if home0 else 0
        restore: TransferOutcome | None = None
        sent: list[MissionUpload] = []     # the restore upload, once started (recorded however it ends)
        try:
            note, held = await asyncio.wait_for(self._read_back(ac), self.clock.to_wall(RESTORE_LIMIT / 2))
            if held is not None:
                if mission_difference(previous.items, held, first) is None:
                    note = "previous mission read back intact"
                elif mission_difference(plan.items, held, first) is None:
                    outcome = TransferOutcome(TransferResult.SUCCESS, outcome.detail + "; read back, "
                                              "the vehicle holds this mission whole", None, plan.items)
                    self._record_upload(ac, plan, outcome, home0)
                    return outcome
                else:
                    seq, what = mission_difference(previous.items, held, first)   # type: ignore[misc]
                    note, restore = await asyncio.wait_for(self._restore(ac, previous, home0, sent),
                                                           self.clock.to_wall(RESTORE_LIMIT / 2))
                    note = f"read back mixed (item {seq}: {what}); {note}"
        except asyncio.TimeoutError:
            note = f"restore failed: not done within {RESTORE_LIMIT:.0f} s"
            restore = sent[0].outcome if sent else None
        except asyncio.CancelledError:
            self._record_upload(ac, plan, replace(outcome, detail=outcome.detail + "; restore cut off"), home0)
            if sent and sent[0].outcome is not None:
                self._record_upload(ac, previous, sent[0].outcome, home0)
            raise
        detail = outcome.detail
        if note.startswith(("previous mission", "read back mixed")) and "restore failed" not in note:
            # read back: what it holds is known now, not the guess for real ArduPilot
            detail = re.sub(r" \(real ArduPilot, which writes uploads in place[^)]*\)", "", detail)
        outcome = replace(outcome, detail=f"{detail}; {note}")
        self._record_upload(ac, plan, outcome, home0)
        if restore is not None:
            self._record_upload(ac, previous, restore, home0)
        return outcome                     # the caller puts the failure, this detail included, in the timeline

    async def _read_back(self, ac: Aircraft) -> tuple[str, tuple | None]:
        """The vehicle's mission, asked again while it refuses (ArduPilot
        answers DENIED until its own 8 s timeout ends the cut upload)."""
        end = self.now() + READ_BACK_WAIT
        while True:
            down = await self.hub.run(MissionDownload(ac.spec.sysid, AUTOPILOT_COMPID))
            if down.ok:
                return "", down.items
            if self.now() >= end:
                return f"restore failed: the mission could not be read back ({down.detail})", None
            await self.clock.sleep(1.0)

    async def _restore(self, ac: Aircraft, previous: PlannedMission, home0: bool,
                       sent: list[MissionUpload]) -> tuple[str, TransferOutcome]:
        """Upload the previous plan again and read it back field by field."""
        txn = MissionUpload(ac.spec.sysid, AUTOPILOT_COMPID, list(previous.items), home_at_seq0=home0)
        sent.append(txn)
        done: TransferOutcome = await self.hub.run(txn)
        if not done.ok:
            return f"restore failed: at item {done.item}: {done.detail}", done
        why, held = await self._read_back(ac)
        if held is None:
            return why, replace(done, detail=f"restore: {done.detail}, not read back")
        diff = mission_difference(previous.items, held, 1 if home0 else 0)
        if diff is not None:
            why = f"restore failed: read back, item {diff[0]} differs: {diff[1]}"
            return why, TransferOutcome(TransferResult.REJECTED, why, diff[0])
        return "previous mission restored (read back)", replace(done, detail=f"restore: {done.detail}")

    def _record_upload(self, ac: Aircraft, plan: PlannedMission, outcome: TransferOutcome,
                       home0: bool) -> None:
        self.uploads.append(UploadRecord(self.now(), ac.name, ac.spec.sysid, len(plan.items),
                                         outcome.result.value, outcome.detail, outcome.item,
                                         mission_crc(plan.items, 1 if home0 else 0)))

    async def _commands(self, ac: Aircraft, txns: list[CommandTransaction]) -> str | None:
        """Run commands in order; the first failure's description, or None."""
        for txn in txns:
            outcome = await self.command(txn)
            if not outcome.ok:
                return str(outcome)
        return None

    # -- run -----------------------------------------------------------------------
    async def run(self) -> None:
        # --max-duration bounds the whole run, waiting for the fleet and
        # launching it included, whatever the fleet's size.
        self._t_end = self.now() + self.options.max_duration
        if len(self.mission.tasks) > len(self.mission.aircraft):
            await self.search.start()      # routes will be searched: import the search meanwhile
        try:
            await self._wait_for_fleet()
        except BaseException:
            await self.search.close()
            raise
        tcas_task = self._spawn(self.avoidance.run()) if self.avoidance is not None else None
        self._spawn(self._initialise())
        for loop_task in self.hub.loops:
            watch(loop_task, self._crashed)
        try:
            await self._control_loop()
            if self._stop.is_set():
                await self._settle()
            else:
                await self._uploads_finish()
        finally:
            if tcas_task is not None:
                tcas_task.cancel()
            for t in list(self._background):
                t.cancel()
            await asyncio.gather(*self._background, return_exceptions=True)
            await self.search.close()
        if self._crash is not None:
            raise RunError(describe(*self._crash)) from self._crash[1]

    async def _wait_for_fleet(self) -> None:
        start = self.now()
        deadline = min(start + self.options.fleet_timeout, self._t_end)
        missing = set(self.state.aircraft)
        while True:
            for ac in self.state.aircraft.values():
                v = self.vehicle(ac)
                if ac.name in missing and v.heard >= 0 and v.has_position:
                    try:
                        ac.profile = profile_for(v.autopilot, v.vehicle_type)
                    except UnsupportedAutopilot as exc:
                        raise RunError(f"aircraft {ac.name} (sysid {ac.spec.sysid}): {exc}") from None
                    missing.discard(ac.name)
                    self.timeline.add(self.now(), "connect", ac.name,
                                      f"sysid {ac.spec.sysid} heard: {ac.profile.name}, "
                                      f"{'armed' if v.armed else 'disarmed'}")
            if not missing:
                return
            if self.now() > deadline:
                names = ", ".join(f"{n} (sysid {self.state.aircraft[n].spec.sysid})"
                                  for n in sorted(missing))
                limit = ("--max-duration" if deadline == self._t_end else "the fleet timeout")
                raise RunError(f"no heartbeat and position from {names} within "
                               f"{self.now() - start:.0f} s of mission time ({limit})")
            await self.clock.sleep(0.1)

    # -- step 2: initialisation ----------------------------------------------------
    def launch_order(self) -> list[Aircraft]:
        """Fixed wings first, each type in the file's order. A plane's
        climb-out runs straight ahead, low, for a few hundred metres; a
        multirotor already circling its standby point there at 30 m may
        have neither room below (TCAS's floor) nor time to get out of the
        way of a plane climbing through its level (the soak saw 8 m and 2 m).
        A multirotor goes straight up from where it stands, after them."""
        return sorted(self.state.aircraft.values(), key=lambda a: a.spec.type is not AircraftType.FIXED_WING)

    async def _initialise(self) -> None:
        """Send every aircraft to its standby point, one launch every
        launch_interval in launch order (launch_order). Launches overlap: a multirotor's
        climb is flight time, not a reason to keep the rest of the fleet on
        the ground. An aircraft whose departure is not clear yet (see
        _first_clear) lets the next one whose departure is clear of it go
        first. None goes "anyway": a departure that would cross another is
        the loss of separation TCAS could not prevent (the soak, seed
        100168); after DEPARTURE_WAIT s the timeline says what holds it."""
        pending = self.launch_order()
        launches: list[asyncio.Task] = []
        last = self.now()
        told = False
        while pending:
            ac = self._first_clear(pending)
            if ac is None:
                if not told and self.now() - last >= DEPARTURE_WAIT:
                    told = True
                    self._say_held(pending[0], [])
                await self.clock.sleep(0.5)
                continue
            pending.remove(ac)
            self._departing.add(ac.name)
            launches.append(self._spawn(self._launch_then_leave(ac)))
            last, told = self.now(), False
            if pending:
                await self.clock.sleep(self.mission.launch_interval)
        await asyncio.gather(*launches)
        self._initialised = True

    async def _launch_then_leave(self, ac: Aircraft) -> None:
        try:
            await self._launch_with_retries(ac)
        finally:
            self._departing.discard(ac.name)

    async def _departure_clear(self, ac: Aircraft) -> None:
        """Hold a relaunch until its departure is clear (see _first_clear);
        after DEPARTURE_WAIT s the timeline says what holds it."""
        start = self.now()
        told = False
        while self._first_clear([ac]) is None:
            if not told and self.now() - start >= DEPARTURE_WAIT:
                told = True
                self._say_held(ac, [])
            await self.clock.sleep(0.5)

    def _say_held(self, ac: Aircraft, ahead: list[Aircraft]) -> None:
        names = ", ".join(self._blocking(ac, ahead)) or "nobody now"
        self.timeline.add(self.now(), "departure", ac.name,
                          f"held {DEPARTURE_WAIT:.0f} s: its way to {ac.spec.standby} is not clear of {names}")

    def _first_clear(self, pending: list[Aircraft]) -> Aircraft | None:
        """The first of `pending` (in launch order) whose departure may
        start now (planner.departures): its way to its standby point keeps
        3 x DMOD from every departure still to be flown (those under way,
        those of lost-link aircraft that may fly on unseen, and those of
        the aircraft before it in `pending`, which it must not hold up),
        unless ALIM apart in altitude, and its takeoff climb, which cannot
        follow an advisory, keeps that from every other aircraft in the air."""
        if not self.mission.separated_departures:
            return pending[0]
        traffic = self._traffic()
        for i, ac in enumerate(pending):
            if not self._blocking(ac, pending[:i], traffic):
                return ac
        return None

    def _blocking(self, ac: Aircraft, ahead: list[Aircraft],
                  traffic: dict[str, Traffic] | None = None) -> list[str]:
        """The aircraft whose airspace `ac`'s departure would come too close
        to (`traffic`: _traffic(), built once for several candidates)."""
        if not self.vehicle(ac).has_position:
            return []
        traffic = self._traffic() if traffic is None else traffic
        first = {a.name for a in ahead}
        others = [Traffic(n, self._departure(self.state.aircraft[n]), True) if n in first and not t.reserved
                  else t for n, t in traffic.items() if n != ac.name]
        others += [Traffic(a.name, self._departure(a), True) for a in ahead
                   if a.name not in traffic and self.vehicle(a).has_position]
        t = self.mission.tcas
        return conflicts(self._departure(ac), others, 3 * t.dmod, t.alim)

    def _departing_now(self, b: Aircraft) -> bool:
        """On its way to its standby point: from the moment its launch is
        decided until it is there (or dies, or is given a task); a revived
        one again once relaunched. "There" is nearer than _watch_standby's
        2.5 loiter radii, which call it ALIVE as soon as its mission reaches
        the loiter item: a copter parked 130 m from its standby point is
        ALIVE as it leaves its takeoff column (the soak, seed 300027: one
        then flew over the spot of another, cleared to climb beneath it)."""
        if b.name in self._departing:
            return True
        if b.status is AircraftStatus.DEAD:
            return b.standby_pending
        if b.status is AircraftStatus.UNSTARTED:
            return b.launched
        return b.status is AircraftStatus.ALIVE and b.task is None and not self._at_standby(b)

    def _at_standby(self, b: Aircraft) -> bool:
        """At its standby point: a plane on (or about) its circle, a
        multirotor within 3 x DMOD of the point, the rest of its way there
        too short to matter."""
        v = self.vehicle(b)
        sb = self.mission.waypoint(b.spec.standby)
        near = 3 * self.mission.tcas.dmod + (
            1.5 * self.mission.loiter_radius if b.spec.type is AircraftType.FIXED_WING else 0.0)
        return v.has_position and math.hypot(v.x - sb.x, v.y - sb.y) <= near

    def _departure(self, b: Aircraft) -> tuple[Airspace, ...]:
        """What is left of `b`'s departure, from its telemetry: its takeoff
        climb while on the ground or in MAV_LANDED_STATE_TAKEOFF (or, from
        an autopilot that does not say, below the takeoff altitude), then
        its leg to its standby point and, for a plane, its circle there."""
        v = self.vehicle(b)
        sb = self.mission.waypoint(b.spec.standby)
        alt = v.alt if v.airborne and math.isfinite(v.alt) else 0.0
        climbing = not v.airborne or v.landed_state == MAV.MAV_LANDED_STATE_TAKEOFF or (
            v.landed_state == MAV.MAV_LANDED_STATE_UNDEFINED and alt < TAKEOFF_ALTITUDE - 1.0)
        climb_out = turn = circle = 0.0
        course = None
        if b.spec.type is AircraftType.FIXED_WING:
            if climbing:
                climb_out = climb_out_length(TAKEOFF_ALTITUDE - alt, b.spec.cruise_speed,
                                             ADVISORY_RATES[AircraftType.FIXED_WING][0], not v.airborne)
            if v.airborne and math.hypot(v.vx, v.vy) > 3.0:
                course = math.degrees(math.atan2(v.vx, v.vy))
            elif math.isfinite(v.heading):
                course = v.heading
            turn = turn_radius(b.spec.cruise_speed, BANK_LIMIT_DEG)
            circle = self.mission.loiter_radius
        return departure((v.x, v.y), alt, sb.xy, self._standby_altitude(b),
                         climb_to=TAKEOFF_ALTITUDE if climbing else None, climb_out=climb_out,
                         course=course, turn=turn, circle=circle)

    def _traffic(self) -> dict[str, Traffic]:
        """Everyone's airspace as a departure must keep clear of it: the
        departures under way and lost-link aircraft's (reserved), the others
        in the air where they are."""
        now = self.now()
        out: dict[str, Traffic] = {}
        for b in self.state.aircraft.values():
            v = self.vehicle(b)
            if self._lost_in_flight(now, b):
                assert b.death is not None
                reach = b.spec.cruise_speed * self.mission.heartbeat_timeout + self.mission.tcas.dmod
                last = Airspace((b.death[:2],), *self._lost_altitudes(b), reach)
                out[b.name] = Traffic(b.name, (last, *self._departure_at_death.get(b.name, ())), True)
            elif not v.has_position or (b.status is AircraftStatus.DEAD
                                        and link_lost(now, v, self.mission.heartbeat_timeout)):
                continue      # unheard, and down by now (past its flight time), or never seen
            elif self._departing_now(b):
                out[b.name] = Traffic(b.name, self._departure(b), True)
            elif v.airborne:
                pieces = [Airspace(((v.x, v.y),), v.alt, v.alt)]
                if b.idle and b.spec.type is AircraftType.FIXED_WING:   # circling its standby point
                    sb = self.mission.waypoint(b.spec.standby)
                    pieces.append(Airspace((sb.xy,), v.alt, v.alt, self.mission.loiter_radius))
                out[b.name] = Traffic(b.name, tuple(pieces), False)
        return out

    async def _launch_with_retries(self, ac: Aircraft) -> None:
        """A bad link can defeat one launch (its upload or a command fails
        cleanly): try again a few times, then count the aircraft out, so
        the run does not wait for it forever."""
        for attempt in range(1, LAUNCH_ATTEMPTS + 1):
            if ac.status is not AircraftStatus.UNSTARTED:
                # DEAD, or seen circling its standby point: then the launch
                # worked and only its acknowledgements were lost; a second
                # standby upload now would race the first task's (seed 100013)
                return
            if await self._launch(ac):
                return
            if attempt < LAUNCH_ATTEMPTS:
                await self.clock.sleep(LAUNCH_RETRY_WAIT)
        self._declare_dead(self.now(), ac, f"launch failed {LAUNCH_ATTEMPTS} times")

    async def _launch(self, ac: Aircraft) -> bool:
        """Upload the standby mission and start it; True when accepted.
        The aircraft is not idle meanwhile (Aircraft.launching)."""
        ac.launching = True
        try:
            return await self._launch_once(ac)
        finally:
            ac.launching = False
            # idle now if seen circling meanwhile, which no status change
            # says: a plan made without it (or being made) is looked at again (seed 500001)
            self._planned_version = -1
            self._changed_while_planning = True

    async def _launch_once(self, ac: Aircraft) -> bool:
        assert ac.profile is not None
        v = self.vehicle(ac)
        airborne = v.airborne
        with self.phases.phase("initialisation") as sample:
            with self.phases.computing(sample):
                plan = self.builder.standby(ac.spec, ac.profile, takeoff=not airborne)
            result = await self.upload(ac, plan)
            if not result.ok:
                self.timeline.add(self.now(), "error", ac.name, f"standby mission upload failed: {result.detail}")
                return False
            ac.plan = plan
            ac.planned_altitude = self._standby_altitude(ac)
            if airborne:
                failure = await self._start_when_clear(ac, plan)
            else:
                # a relaunch (it has flown) names the first item: the old current one may be a Land
                failure = await self._commands(ac, ac.profile.launch(ac.spec.sysid, TAKEOFF_ALTITUDE,
                                                                     plan.first_seq if ac.launched else None))
        if failure is None and not airborne and ac.profile.climbs_before_mission:
            ac.launched = True   # flying: watched by TCAS and health from now on
            failure = await self._climb_then_start(ac, plan)
        if failure:
            self.timeline.add(self.now(), "error", ac.name, f"launch failed: {failure}")
            if self.vehicle(ac).airborne:
                # its takeoff went ahead all the same (a NAV_TAKEOFF whose ACK was lost,
                # the resend refused as it flies): flying, so watched by TCAS (soak seed 100095)
                ac.launched = True
            return False
        ac.launched = True
        sb = self.mission.waypoint(ac.spec.standby)
        self._standby_due[ac.name] = self.now() + STANDBY_GRACE + 3 * math.hypot(
            v.x - sb.x, v.y - sb.y) / ac.spec.cruise_speed
        self.timeline.add(self.now(), "launch", ac.name,
                          f"mission of {len(plan)} items accepted: {'fly to' if airborne else 'take off,'} "
                          f"circle {ac.spec.standby} ({sb.x:.0f}, {sb.y:.0f}) at {ac.planned_altitude:.0f} m")
        return True

    async def _climb_then_start(self, ac: Aircraft, plan: PlannedMission) -> str | None:
        """For autopilots that take off in GUIDED: wait for the climb (flight
        time, outside the phase's exchanges), then start the mission; not
        while TCAS has it under a resolution advisory, which the mission's
        AUTO would override (the soak, seed 100024: a copter told to climb
        clear of another was sent on to its standby point at 30 m and met
        it 8 m apart)."""
        assert ac.profile is not None
        deadline = self.now() + 120.0
        while self.vehicle(ac).alt < 0.8 * TAKEOFF_ALTITUDE:
            if self.now() > deadline:
                return f"no climb to {TAKEOFF_ALTITUDE:.0f} m after takeoff"
            await self.clock.sleep(0.2)
        return await self._start_when_clear(ac, plan, deadline)

    async def _start_when_clear(self, ac: Aircraft, plan: PlannedMission,
                                deadline: float | None = None) -> str | None:
        """Start an airborne aircraft's mission once no resolution advisory
        holds it (AUTO would undo the advisory; by `deadline` at the latest,
        120 s from now by default: TCAS steers it again if need be)."""
        assert ac.profile is not None
        await self._advisory_over(ac, deadline)
        return await self._commands(ac, ac.profile.start_mission(ac.spec.sysid, plan.first_seq))

    async def _advisory_over(self, ac: Aircraft, deadline: float | None = None) -> None:
        """Return once no advisory that a mission start would end holds
        `ac`, or at `deadline` (120 s from now by default)."""
        deadline = self.now() + 120.0 if deadline is None else deadline
        while self._held_by_advisory(ac) and self.now() <= deadline:
            await self.clock.sleep(0.2)

    def _held_by_advisory(self, ac: Aircraft) -> bool:
        """Under a resolution advisory that a mission start would end."""
        return ac.profile is not None and ac.profile.advises_outside_mission \
            and self.in_resolution(ac.spec.sysid)

    async def _released(self, ac: Aircraft, task: Task, plan: PlannedMission) -> bool:
        """Wait until no advisory that a start would end holds `ac` (120 s
        at most: TCAS steers it again if need be); False when it no longer
        flies `plan` for `task` by then (it died, or was given another)."""
        await self._advisory_over(ac)
        return ac.task == task.name and ac.plan is plan

    async def _start_clear_of_advisories(self, ac: Aircraft, plan: PlannedMission) -> str | None:
        """Start a just-uploaded task mission once no advisory holds the
        aircraft, then let TCAS re-assert one begun meanwhile: the new
        mission's AUTO and its altitudes undo an advisory (soak seed 100096:
        a copter told CLIMB was started on its survey a second later, stayed
        at 40 m, "not complying", and met the other copter again at tau
        2.8 s, 4.5 m apart)."""
        if self.avoidance is not None:
            self.avoidance.mission_changed(ac.spec.sysid)   # its items' altitudes, until the start
        failure = await self._start_when_clear(ac, plan)
        if self.avoidance is not None:
            self.avoidance.mission_changed(ac.spec.sysid)
        return failure

    def _here(self, v: VehicleState) -> Here:
        lat, lon = self.origin.to_int(v.x, v.y)
        return Here(lat, lon, self.mission.home.alt)

    def _standby_altitude(self, ac: Aircraft) -> float:
        wp = self.mission.waypoint(ac.spec.standby)
        return wp.alt if wp.alt > 0 else self.mission.cruise_altitude

    # -- the control cycle -----------------------------------------------------------
    async def _control_loop(self) -> None:
        t_end = self._t_end
        last = self.now()
        while not self._stop.is_set():
            now = self.now()
            self._fire_events(now)
            if now - last < self.mission.heartbeat_timeout / 2:
                self._watch_health(now)
            # else this process was not scheduled for a while (a loaded
            # machine at high speedup): let the datagrams queued meanwhile
            # be read before anyone is judged silent. Only the loop's own
            # sleep is timed so: while it awaits an allocation's uploads
            # the loop reads datagrams, and counting that time as a stall
            # skipped every health check of a run whose uploads kept failing
            # (soak seed 100020: the SITL gone, each upload failing after
            # 7.5 s, the aircraft re-allocated at once, never declared DEAD).
            self._watch_endurance(now)
            self._watch_standby(now)
            self._watch_starts(now)
            self.tower.cycle(now)
            holders = self._airspace_holders(now)
            if holders != self._holders:
                for name in sorted(self._holders - holders):
                    b = self.state.aircraft[name]
                    if now >= b.aloft_until and link_lost(now, self.vehicle(b), self.mission.heartbeat_timeout):
                        self.timeline.add(now, "airspace", name, f"unheard for {now - self.vehicle(b).seen:.0f} s, "
                                          f"longer than its battery could keep it up: counted on the ground")
                self._holders = holders
                await self._until(self._keep_tasks_clear(now), t_end)
            if self._death_pending:
                await self._until(self._replan(now), t_end)
            elif self._ready_to_allocate():
                await self._until(self._allocate(now, "starting" if not self._started else "updating"), t_end)
                self._started = True
            if self._finished():
                return
            now = self.now()
            if now > t_end:
                self.finished_reason = f"gave up after {self.options.max_duration:.0f} s"
                self.timeline.add(now, "end", "planner", self.finished_reason)
                return
            last = self.now()
            await self.clock.sleep(CONTROL_PERIOD)

    async def _until(self, coro, t_end: float) -> None:
        """Run an allocation or a replan, its uploads included, but return
        by the run's deadline (100 aircraft's uploads on a loaded machine
        took minutes): past it the loop gives up and run() cancels what is
        left in flight; a vehicle whose upload is cut off keeps its previous
        mission, as the mission protocol has it. An exception in it ends the
        run (_crashed)."""
        task = watch(asyncio.get_running_loop().create_task(coro, name=coro.__qualname__), self._crashed)
        left = t_end - self.now()
        timeout = self.clock.to_wall(max(0.0, left)) + 0.01 if math.isfinite(left) else None
        done, _ = await asyncio.wait({task}, timeout=timeout)
        if task in done:
            return     # a failure ends the run through _crashed
        else:
            self._background.add(task)     # cancelled by run() as the loop ends
            task.add_done_callback(self._background.discard)

    async def _settle(self) -> None:
        """Quit cleanly: let uploads in flight finish (they end in success or
        a clean failure, never half-way), then leave every working aircraft
        circling where it is; idle ones already circle their standby point."""
        await self._uploads_finish()
        holds = []
        for ac in self.state.aircraft.values():
            if ac.status is AircraftStatus.WORKING and ac.profile is not None:
                self.timeline.add(self.now(), "operator", ac.name, "quit: left loitering")
                holds.append(self._send_and_log(ac, ac.profile.set_mode(ac.spec.sysid,
                                                                        ac.profile.loiter_mode)))
        await asyncio.gather(*holds)

    async def _uploads_finish(self, limit: float = UPLOAD_SETTLE) -> None:
        """However the run ends, let the uploads in flight end by themselves
        (success or a clean failure; an upload with no progress gives up
        within GIVE_UP), for at most `limit` mission seconds, before run()
        cancels what is left: a revived aircraft's standby upload cut off
        when the run ended went unrecorded (soak seed 100173). One still
        running after `limit` is cancelled on the wire and reported."""
        deadline = self.now() + limit
        while self.hub.in_flight(MissionUpload) and self.now() < deadline:
            await self.clock.sleep(0.1)
        if self.hub.in_flight(MissionUpload):
            self.timeline.add(self.now(), "error", "planner",
                              f"{self.hub.in_flight(MissionUpload)} mission upload(s) still in flight "
                              f"after {limit:.0f} s: cancelled")

    def stop(self, why: str) -> None:
        self.finished_reason = why
        self._stop.set()

    def _fire_events(self, now: float) -> None:
        while self._pending_events and self._pending_events[0].time <= now:
            ev = self._pending_events.pop(0)
            self.operator(ev.action, ev.aircraft)

    def operator(self, action: str, name: str) -> str:
        """An operator's order (scripted or typed): the paper's "Kill AC",
        a revival of a dead aircraft, or a landing."""
        ac = self.state.aircraft.get(name)
        if ac is None:
            return f"no aircraft named {name!r}"
        if ac.profile is None:
            return f"{name} (sysid {ac.spec.sysid}) is not connected yet"
        now = self.now()
        if action == "kill":
            self.timeline.add(now, "operator", name, "Kill AC: MAV_CMD_INJECT_FAILURE (battery off) sent")
            self._spawn(self._send_and_log(ac, ac.profile.inject_battery_failure(ac.spec.sysid)))
            return f"kill sent to {name}"
        if action == "revive":
            if ac.status is not AircraftStatus.DEAD:
                return f"{name} is {ac.status.value}, not DEAD"
            ac.revive_requested = True
            self.timeline.add(now, "operator", name, "revive: battery failure cleared (INJECT_FAILURE OK)")
            self._spawn(self._send_and_log(ac, ac.profile.clear_battery_failure(ac.spec.sysid)))
            return f"revive sent to {name}"
        if action == "land":
            if ac.status is AircraftStatus.DEAD:
                return f"{name} is DEAD already"
            self.timeline.add(now, "operator", name, "land: asked (a plane when the approach is free)")
            self._declare_dead(now, ac, "landed by the operator", landing=True)
            self.tower.land(ac, urgent=False)
            return f"land sent to {name}"
        return f"unknown action {action!r} (kill, revive, land)"

    def amend(self, mission: Mission, document: bytes | None = None) -> str:
        """Fly `mission` from now on: the running one with a waypoint or task
        added by the operator (checked by planner.mission.amend; `document`
        is its XML, for whoever records the run). New tasks start
        UNALLOCATED and go to the next allocation."""
        added = [t for t in mission.tasks if t.name not in self.state.tasks]
        self.mission = mission
        self.builder = MissionBuilder(mission, self.origin)
        now = self.now()
        for spec in added:
            self.state.tasks[spec.name] = Task(spec)
            self.timeline.add(now, "operator", spec.name,
                              f"task added: {type(spec).__name__} priority {spec.priority:g}")
        self.state.version += 1
        return f"added {', '.join(t.name for t in added)}" if added else "mission amended"

    async def _send_and_log(self, ac: Aircraft, txn: CommandTransaction) -> None:
        await self._send_all_and_log(ac, [txn])

    async def _send_all_and_log(self, ac: Aircraft, txns: list[CommandTransaction]) -> None:
        failure = await self._commands(ac, txns)
        if failure is not None:
            self.timeline.add(self.now(), "error", ac.name, failure)

    # -- health: Algorithm 2's trigger ------------------------------------------------
    def _watch_health(self, now: float) -> None:
        for ac in self.state.aircraft.values():
            if not ac.launched:
                continue
            v = self.vehicle(ac)
            reason = self._sickness(now, ac, v)
            if ac.status is AircraftStatus.DEAD:
                # DEAD -> ALIVE when it reappears healthy (Algorithm 2, the
                # paper's "activate this aircraft again"): a link that came
                # back, or a failure the operator cleared.
                # Once relaunched it stays DEAD until it circles its standby
                # point (standby_pending): one relaunch, not one per cycle.
                if ac.standby_pending and not ac.reviving and reason.startswith("no heartbeat"):
                    # Silent again on its way back: a death by link loss like
                    # any other (where it was, how long it can stay up), so it
                    # is relaunched when heard again, wherever its own
                    # failsafe took it meanwhile (not left DEAD because it is
                    # circling somewhere else than its standby point).
                    ac.standby_pending = False
                    self._declare_dead(now, ac, reason)
                    self.timeline.add(now, "status", ac.name, f"still dead: {reason} on its way back to "
                                      f"{ac.spec.standby}: relaunched once heard again")
                    continue
                if not reason and not ac.reviving and not ac.standby_pending and (
                        ac.revive_requested or ac.death_reason.startswith("no heartbeat")):
                    ac.reviving = True
                    self.timeline.add(now, "revive", ac.name, f"healthy again: back to {ac.spec.standby}")
                    self._spawn(self._relaunch(ac))
                continue
            if reason:
                if v.alert and now - v.alert_time < 10.0:
                    reason += f" ({v.alert})"
                self._declare_dead(now, ac, reason, landing=v.battery_failing)

    def _sickness(self, now: float, ac: Aircraft, v: VehicleState) -> str:
        """Why the aircraft cannot fly a task now, or "" when it can."""
        if link_lost(now, v, self.mission.heartbeat_timeout):
            return f"no heartbeat (nor any message) for {now - v.seen:.1f} s"
        if v.battery_failing:
            return f"battery {MAV.enums['MAV_BATTERY_CHARGE_STATE'][v.charge_state].name.split('_')[-1]}"
        if ac.profile is not None and ac.status in (AircraftStatus.ALIVE, AircraftStatus.WORKING) \
                and v.airborne:
            mode = ac.profile.left_mission(v.base_mode, v.custom_mode)
            since = self._off_mission.get(ac.name)
            if mode and since is not None and v.heard - since >= MODE_CONFIRM:
                # Its own failsafe, a pilot or another GCS took it: the planner
                # no longer flies it, so its task must move on.
                return f"left the mission: {mode}"
        if v.system_status in (MAV.MAV_STATE_CRITICAL, MAV.MAV_STATE_EMERGENCY):
            return f"system status {MAV.enums['MAV_STATE'][v.system_status].name}"
        if ac.status not in (AircraftStatus.UNSTARTED, AircraftStatus.DEAD) and v.has_position \
                and not v.airborne:
            return "landed away from the mission"
        return ""

    async def _relaunch(self, ac: Aircraft) -> None:
        """Send a revived aircraft back to its standby point (taking off
        again if it is on the ground); it is ALIVE once it circles there."""
        try:
            # on the ground where it died, maybe under the one that took its task over
            await self._departure_clear(ac)
            self._departing.add(ac.name)
            if await self._launch(ac):
                ac.revive_requested = False
                ac.standby_pending = True
                ac.landing = False       # its standby mission replaced the landing
                self.tower.forget(ac)
        finally:
            self._departing.discard(ac.name)   # standby_pending keeps it departing until it circles
            ac.reviving = False

    def _watch_endurance(self, now: float) -> None:
        """The paper's reconfiguration phase: a working aircraft whose battery
        will not last to the end of its task and back is relieved before it
        fails, when an idle aircraft can finish the task; it lands, and the
        replacement resumes at the first lane not flown."""
        idle = [a for a in self.state.aircraft.values() if a.idle]
        if not idle:
            return
        for ac in self.state.aircraft.values():
            if ac.status is not AircraftStatus.WORKING or ac.task is None or ac.profile is None:
                continue
            task = self.state.tasks[ac.task]
            if not task.lanes or task.next_lane >= len(task.lanes):
                continue
            work = self._work(task)
            if one_task_feasible(self._router_vehicle(ac), work):
                continue
            able = [b for b in idle if one_task_feasible(self._router_vehicle(b), work)]
            if not able:
                continue
            _, need, back = route_timing(self._router_vehicle(ac), [work])
            self.timeline.add(now, "reconfig", ac.name,
                              f"battery {self.vehicle(ac).battery_remaining} % leaves "
                              f"{self._usable_time(ac):.0f} s above the reserve; {task.name} needs "
                              f"{need + back:.0f} s with the way back: relieved, landing")
            self._declare_dead(now, ac, "relieved: its battery would not last the task", landing=True)
            self.tower.land(ac, urgent=True)

    def _declare_dead(self, now: float, ac: Aircraft, reason: str, landing: bool = False) -> None:
        v = self.vehicle(ac)
        if self._departing_now(ac) and v.has_position:
            self._departure_at_death[ac.name] = self._departure(ac)
        else:
            self._departure_at_death.pop(ac.name, None)
        ac.death = (v.x, v.y, v.alt)
        ac.death_band = lost_band(v.alt, self._bound_for(ac))
        ac.aloft_until = v.seen + self._flight_time_left(ac) if reason.startswith("no heartbeat") \
            else float("inf")
        ac.death_reason = reason
        ac.landing = landing
        self.state.set_aircraft(now, ac, AircraftStatus.DEAD, reason)
        if ac.task is not None:
            task = self.state.tasks[ac.task]
            self.state.set_task(now, task, TaskStatus.FAILED,
                                f"{ac.name} died at lane {task.next_lane + 1} of {len(task.lanes)}")
            self._death_pending.append(ac.name)
        ac.task = None

    def _flight_time_left(self, ac: Aircraft) -> float:
        """Seconds it can stay in the air, reserve included: the file's
        endurance times the charge last reported (a full one when none
        was), or the vehicle's own estimate when smaller."""
        v = self.vehicle(ac)
        charge = v.battery_remaining / 100 if v.battery_remaining >= 0 else 1.0
        left = ac.spec.full_endurance * min(1.0, charge)
        return min(left, v.battery_time) if v.battery_time > 0 else left

    def _bound_for(self, ac: Aircraft) -> list[float]:
        """The altitudes `ac` is on its way to: its mission's items from the
        one it flies to its standby circle (not the landing after it, which
        it flies only when told), its task's level, an advisory's target."""
        out = [ac.planned_altitude] if ac.planned_altitude > 0 else []
        if ac.plan is not None:
            seq = self.vehicle(ac).mission_seq
            start = seq if ac.plan.first_seq <= seq <= ac.plan.loiter_seq else ac.plan.first_seq
            out += [item.z for item in ac.plan.items[start:ac.plan.loiter_seq + 1]
                    if item.command in ALTITUDE_COMMANDS]
        ordered = self.avoidance.ordered_altitude(ac.spec.sysid) if self.avoidance is not None else None
        if ordered is not None:
            out.append(ordered)
        return out

    def _task_started(self, ac: Aircraft, now: float) -> None:
        self._started_at[ac.name] = now
        self._start_checks[ac.name] = _StartCheck(now)

    def _watch_starts(self, now: float) -> None:
        """A task's start commands were acknowledged, yet the vehicle still
        reports its standby circle (MISSION_CURRENT) START_CHECK s later: the
        start is sent again, up to START_TRIES times. A vehicle that acked
        its start and stayed on its loiter held a task for 650 s (the soak,
        seed 100013: a copter on a 28 % lossy link, duplicating and
        reordering link); whatever the cause, what it flies is checked."""
        for name, check in list(self._start_checks.items()):
            ac = self.state.aircraft[name]
            if ac.status is not AircraftStatus.WORKING or ac.task is None or ac.plan is None \
                    or ac.profile is None or self._started_at.get(name) is None:
                del self._start_checks[name]
                continue
            if not check.parked or now - check.at < START_CHECK or self.in_resolution(ac.spec.sysid):
                continue    # (AUTO again would end the advisory in force)
            task = self.state.tasks[ac.task]
            if check.tries >= START_TRIES:
                del self._start_checks[name]
                self.timeline.add(now, "error", name, f"{task.name}: still on its standby circle after "
                                  f"{check.tries + 1} starts; left to the operator")
                continue
            check.at, check.tries, check.parked = now, check.tries + 1, False
            self.timeline.add(now, "start", name, f"{task.name}: still on its standby circle "
                              f"{START_CHECK:.0f} s after its start: started again")
            self._spawn(self._send_all_and_log(ac, ac.profile.start_mission(ac.spec.sysid, ac.plan.first_seq)))

    def _watch_standby(self, now: float) -> None:
        for ac in self.state.aircraft.values():
            if not ac.launched or ac.plan is None:
                continue
            if ac.status is AircraftStatus.DEAD and not ac.standby_pending:
                continue
            v = self.vehicle(ac)
            waiting = ac.status is AircraftStatus.UNSTARTED or ac.standby_pending
            # ... and flying the planner's mission: a revived aircraft may still
            # be in its failsafe's RTL until the new mission's AUTO takes over
            flying_ours = ac.profile is None or not ac.profile.left_mission(v.base_mode, v.custom_mode)
            if waiting and flying_ours and v.mission_seq == ac.plan.loiter_seq:
                wp = self.mission.waypoint(ac.spec.standby)
                if math.hypot(v.x - wp.x, v.y - wp.y) < 2.5 * self.mission.loiter_radius:
                    ac.standby_pending = False
                    self.state.set_aircraft(now, ac, AircraftStatus.ALIVE,
                                            f"circling {ac.spec.standby}")
            if ac.standby_pending and not ac.reviving and v.has_position and not v.airborne \
                    and not v.armed and self._relanded.get(ac.name, 0) < LAUNCH_ATTEMPTS:
                # Relaunched from the air, it landed all the same and disarmed
                # (soak seed 100189: a copter revived 1.4 m up on its battery
                # failsafe's LAND, sent to its standby point without a takeoff,
                # touched down as AUTO came; the run waited for it 750 s):
                # relaunched again, from the ground.
                self._relanded[ac.name] = self._relanded.get(ac.name, 0) + 1
                ac.standby_pending, ac.revive_requested = False, True
                self.timeline.add(now, "revive", ac.name, "on the ground, disarmed, before it reached "
                                  f"{ac.spec.standby}: launched again")
            due = self._standby_due.get(ac.name)
            if ac.status is AircraftStatus.UNSTARTED and not ac.launching and due is not None and now > due:
                # accepted, but never seen circling (flown off by its own
                # failsafe, a mission it does not fly): counted out, so the
                # first allocation and the departures it holds do not wait
                # for it until --max-duration
                self._declare_dead(now, ac, f"launched, not seen circling {ac.spec.standby} by {due:.0f} s")

    # -- progress: MISSION_ITEM_REACHED / MISSION_CURRENT -----------------------------
    def _on_vehicle_message(self, v: VehicleState, msg) -> None:
        kind = msg.get_type()
        ac = self.state.by_sysid(v.sysid)
        if ac is None:
            return
        if kind == "HEARTBEAT":
            if ac.profile is not None and ac.profile.left_mission(msg.base_mode, msg.custom_mode):
                self._off_mission.setdefault(ac.name, self.now())
            else:
                self._off_mission.pop(ac.name, None)
        elif kind == "GLOBAL_POSITION_INT":
            track = self.tracks[ac.name]
            if not track or self.now() - track[-1][0] >= 0.5:
                track.append((self.now(), v.x, v.y, v.alt))
        elif kind == "MISSION_ITEM_REACHED" and ac.task is not None and ac.plan is not None \
                and ac.name in self._started_at:    # not while its plan is changing
            with self.phases.phase("executing") as sample, self.phases.computing(sample):
                self._lane_progress(ac, msg.seq)
        elif kind == "MISSION_CURRENT" and ac.task is not None and ac.plan is not None:
            check = self._start_checks.get(ac.name)
            if check is not None and self.now() - check.at >= START_SETTLE:
                if msg.seq == ac.plan.loiter_seq:
                    check.parked = True
                else:
                    del self._start_checks[ac.name]     # off its standby circle: started
            self._progress_from_current(ac, msg)
        elif kind == "STATUSTEXT":
            # Warnings and worse go in the timeline; chatter stays in the tlog.
            if msg.severity <= MAV.MAV_SEVERITY_WARNING:
                self.timeline.add(self.now(), "vehicle", ac.name, msg.text)
        elif kind in ("EXTENDED_SYS_STATE", "HEARTBEAT"):
            flying = (v.landed_state, v.armed)
            # from the launch's first command: its takeoff may be reported
            # before the planner has the last ACK (CI, test_departure_e2e)
            if (ac.launched or ac.launching) and self._flying.get(ac.name, flying) != flying:
                landed = enum_name("MAV_LANDED_STATE", v.landed_state).removeprefix(
                    "MAV_LANDED_STATE_")    # a value this dialect lacks stays a number
                self.timeline.add(self.now(), "vehicle", ac.name,
                                  f"{landed.lower().replace('_', ' ')}, "
                                  f"{'armed' if v.armed else 'disarmed'}")
            self._flying[ac.name] = flying

    def _progress_from_current(self, ac: Aircraft, msg) -> None:
        """MISSION_ITEM_REACHED is sent once (ArduPilot): on a lossy link the
        one for a lane's end can be lost, and the task would never end.
        MISSION_CURRENT comes again every second: seen on a lane's last item
        and then on the item right after it, that lane has been flown. Only
        that step counts: a jump (a failsafe's landing sequence, DO_JUMP)
        flies nothing. Trusted only once this plan has been started and when
        its `total` matches the plan, so that a late MISSION_CURRENT of the
        previous mission cannot mark lanes of this one."""
        assert ac.plan is not None
        started = self._started_at.get(ac.name)
        if started is None or self.now() - started < STALE_CURRENT_S:
            return
        total = getattr(msg, "total", 0)
        expected = len(ac.plan) - (1 if ac.profile is not None and ac.profile.home_at_seq0 else 0)
        if total not in (0, 0xFFFF) and total != expected:
            return
        previous = self._last_current.get(ac.name)
        self._last_current[ac.name] = msg.seq
        if previous in ac.plan.lane_end_seq and previous < msg.seq <= previous + 2:
            with self.phases.phase("executing") as sample, self.phases.computing(sample):
                self._lane_progress(ac, previous)

    def _lane_progress(self, ac: Aircraft, seq: int) -> None:
        assert ac.plan is not None and ac.task is not None
        lane = ac.plan.lane_end_seq.get(seq)
        task = self.state.tasks[ac.task]
        if lane is None or lane < task.next_lane:
            return
        task.next_lane = lane + 1
        now = self.now()
        self.timeline.add(now, "progress", ac.name,
                          f"{task.name}: lane {lane + 1} of {len(task.lanes)} flown")
        if task.next_lane >= len(task.lanes):
            self.state.set_task(now, task, TaskStatus.DONE, f"last lane flown by {ac.name}")
            parent = self.state.tasks.get(task.parent) if task.parent else None
            if parent is not None and all(self.state.tasks[p].status is TaskStatus.DONE
                                          for p in parent.parts):
                parent.next_lane = len(parent.lanes)
                self.state.set_task(now, parent, TaskStatus.DONE, f"every part flown")
            ac.task = None
            task.aircraft = None
            self.state.set_aircraft(now, ac, AircraftStatus.ALIVE, f"back to {ac.spec.standby}")
            ac.planned_altitude = self._standby_altitude(ac)

    # -- step 3: allocation (Algorithm 1) ---------------------------------------------
    def _ready_to_allocate(self) -> bool:
        if not any(t.status is TaskStatus.UNALLOCATED for t in self.state.tasks.values()):
            return False
        if not self._started:
            # The paper starts the planner once every aircraft circles its
            # standby point: ALIVE with its launch exchange over (seen
            # circling while a lost ACK is retried is not idle yet, seed
            # 500001), or DEAD (counted out). Each launch attempt is bounded.
            return all(a.status is AircraftStatus.DEAD or (a.status is AircraftStatus.ALIVE and not a.launching)
                       for a in self.state.aircraft.values()) and any(
                a.idle for a in self.state.aircraft.values())
        if self.state.version == self._planned_version:
            return False   # nothing changed since the last plan: same answer
        return any(a.idle for a in self.state.aircraft.values())

    def _lanes(self, task: Task, near: tuple[float, float] | None, speed: float) -> None:
        """Lay the task's lanes once: survey lanes from the corner nearest
        the aircraft given it, or one "lane" (the hover) for an inspection."""
        if not task.lanes:
            task.lanes = self._lay(task, near, speed)

    def _lay(self, task: Task, near: tuple[float, float] | None, speed: float) -> list[Lane]:
        """The lanes _lanes would lay (the laid ones once there are), not stored."""
        if task.lanes:
            return task.lanes
        m = self.mission
        spec = task.spec
        if isinstance(spec, InspectTask):
            point = m.waypoint(spec.point).xy
            return [Lane(0, point, point)]
        # A fixed wing turns outside the zone; a multirotor turns in place.
        fixed_wing = spec.aircraft_type is AircraftType.FIXED_WING
        radius = turn_radius(speed, BANK_LIMIT_DEG) if fixed_wing else 0.0
        return m.sweep_zone(spec).lanes(spec.spacing, radius, start_near=near, turn_radius=radius)

    def _entry(self, task: Task) -> tuple[float, float]:
        """Where an aircraft must fly to work on the task: the start of the
        first lane not flown, or the task's centre before lanes are laid."""
        if task.lanes:
            return task.lanes[task.next_lane].start
        return self.mission.task_point(task.spec)

    async def _decide(self, now: float, sample: PhaseSample) -> list[tuple[Aircraft, Task, str]]:
        """Algorithm 1: each unallocated task to the idle aircraft of least cost."""
        idle = [a for a in self.state.aircraft.values() if a.idle]
        if not idle:
            # nobody to start (a death while the backup is still on its way
            # to standby): a plan now could not be flown by anyone
            return []
        open_tasks = [t for t in self.state.tasks.values()
                      if t.status is TaskStatus.UNALLOCATED and (not t.lanes or t.next_lane < len(t.lanes))]
        candidates = [Candidate(a.name, (self.vehicle(a).x, self.vehicle(a).y), a.spec.cruise_speed,
                                a.spec.type, a.spec.all_capabilities) for a in idle]
        jobs = [Job(t.name, self._entry(t), t.spec.priority, t.spec.aircraft_type, t.spec.needs)
                for t in open_tasks]
        if len(open_tasks) > len(idle):
            return await self._decide_routes(now, idle, open_tasks, sample)
        assignments = allocate(candidates, jobs, self.mission.priority_weight)
        # A fresh zone is swept from the corner nearest the aircraft given it:
        # each is checked on the lanes it would fly, laid only if all pass.
        lanes = {}
        for a in assignments:
            ac = self.state.aircraft[a.aircraft]
            lanes[a.task] = self._lay(self.state.tasks[a.task], (self.vehicle(ac).x, self.vehicle(ac).y),
                                      ac.spec.cruise_speed)
        if not all(one_task_feasible(self._router_vehicle(self.state.aircraft[a.aircraft]),
                                     self._work(self.state.tasks[a.task], lanes[a.task]))
                   for a in assignments):
            # Some aircraft cannot finish its task with the reserve to get back:
            # the paper's greedy again, among the pairs its battery allows.
            return await self._decide_routes(now, idle, open_tasks, sample)
        decisions = []
        spare = [a for a in idle if a.name not in {x.aircraft for x in assignments}]
        for a in assignments:
            ac, task = self.state.aircraft[a.aircraft], self.state.tasks[a.task]
            task.lanes = lanes[a.task]
            shared = self._share_zone(now, task, ac, spare) if spare else []
            decisions += shared or [(ac, task, a.reason)]
        return decisions

    def _share_zone(self, now: float, task: Task, ac: Aircraft,
                    spare: list[Aircraft]) -> list[tuple[Aircraft, Task, str]]:
        """Aircraft left over once every task has one may help with a fresh
        zone that allows it (max_aircraft > 1) when splitting its lanes into
        contiguous strips (coverage.plan_split) finishes it at least 10 %
        sooner. The zone then becomes parts, each a task of its own, and the
        helpers chosen are taken from `spare`. [] when it stays whole."""
        spec = task.spec
        if not isinstance(spec, SurveyTask) or spec.max_aircraft < 2 or task.flown_by \
                or task.parts or task.parent:
            return []
        centre = self.mission.task_point(spec)
        helpers = sorted((b for b in spare if self.mission.can_do(b.spec, spec)),
                         key=lambda b: math.hypot(self.vehicle(b).x - centre[0],
                                                  self.vehicle(b).y - centre[1]))
        crew = [ac, *helpers[:spec.max_aircraft - 1]]
        if len(crew) < 2:
            return []
        starts = [(self.vehicle(b).x, self.vehicle(b).y) for b in crew]
        speeds = [b.spec.cruise_speed for b in crew]
        alone = plan_split(task.lanes, starts[:1], speeds[:1], 1).finish
        k = should_split(task.lanes, starts, speeds, min_gain=0.1 * alone)
        if k < 2:
            return []
        split = plan_split(task.lanes, starts, speeds, k)
        parts = [(crew[who], Task(replace(spec, name=f"{task.name}/{i}", max_aircraft=1),
                                  lanes=[Lane(j, lane.start, lane.end) for j, lane in enumerate(lanes)],
                                  parent=task.name))
                 for i, (lanes, who) in enumerate(zip(split.groups, split.aircraft), start=1)]
        if not all(one_task_feasible(self._router_vehicle(b), self._work(part)) for b, part in parts):
            return []   # someone's battery would not last its strip: keep the zone whole
        self.timeline.add(now, "split", task.name,
                          f"shared by {k} aircraft: done in {split.finish:.0f} s, not {alone:.0f} s")
        decisions = []
        for i, (b, part) in enumerate(parts, start=1):
            self.state.tasks[part.name] = part
            task.parts.append(part.name)
            task.flown_by.append(b.name)
            decisions.append((b, part, f"strip {i} of {k} of {task.name}"))
            if b in spare:
                spare.remove(b)
        self.state.set_task(now, task, TaskStatus.ALLOCATED, f"split into {', '.join(task.parts)}")
        return decisions

    async def _decide_routes(self, now: float, idle: list[Aircraft], open_tasks: list[Task],
                             sample: PhaseSample) -> list[tuple[Aircraft, Task, str]]:
        """More tasks than idle aircraft: plan an ordered route per aircraft
        (regret insertion and local moves, the file's objective, endurance
        with the way back to standby) and start each idle aircraft on its
        first task; working aircraft take part from where their task ends,
        so the tasks planned after it wait for them.

        The search runs in a process of its own (search_process: in a
        thread it shared the GIL and held the loop up to a second at 30
        aircraft): for a large fleet it takes seconds, which must not stop
        the event loop reading telemetry and running TCAS meanwhile. The
        phase's compute counts that process's CPU time, not what the loop's
        thread did for others meanwhile."""
        m = self.mission
        busy = [a for a in self.state.aircraft.values()
                if a.status is AircraftStatus.WORKING and a.task is not None]
        vehicles = [self._router_vehicle(ac) for ac in idle]
        vehicles += [self._router_vehicle(ac, self.state.tasks[ac.task].lanes[-1].end) for ac in busy]
        works = [self._work(t) for t in open_tasks]
        version = self.state.version
        found = await self.search.call(plan_fleet, vehicles, works, Objective(m.objective.value),
                                       m.priority_weight)
        plan = found.value
        sample.compute += found.cpu - found.waited_cpu   # the child's CPU, not the loop's other work
        self._changed_while_planning |= self.state.version != version
        routes = {name: route for name, route in plan.routes.items() if route}
        self.timeline.add(now, "plan", "planner",
                          f"{m.objective.value}: " + "; ".join(
                              f"{name}: {' -> '.join(r)} (done {plan.finish[name]:.0f} s)"
                              for name, r in routes.items())
                          + (f"; unassigned: {', '.join(plan.unassigned)}" if plan.unassigned else ""))
        if plan.unassigned and not routes:
            self.timeline.add(now, "plan", "planner", "no idle aircraft can finish "
                              f"{', '.join(plan.unassigned)} with its reserve")
        decisions = []
        for ac in idle:
            route = routes.get(ac.name)
            if not route:
                continue
            task = self.state.tasks[route[0]]
            self._lanes(task, (self.vehicle(ac).x, self.vehicle(ac).y), ac.spec.cruise_speed)
            later = f", then {', '.join(route[1:])}" if len(route) > 1 else ""
            decisions.append((ac, task, f"first of its plan{later} ({m.objective.value})"))
        return decisions

    def _router_vehicle(self, ac: Aircraft, where: tuple[float, float] | None = None) -> Vehicle:
        """An aircraft as the router sees it: where it is (or will be free),
        what it can do, and the flight time its battery leaves above the
        reserve (from BATTERY_STATUS and the file's endurance)."""
        return Vehicle(ac.name, where if where is not None else (self.vehicle(ac).x, self.vehicle(ac).y),
                       ac.spec.cruise_speed, ac.spec.all_capabilities, self._usable_time(ac),
                       self.mission.waypoint(ac.spec.standby).xy)

    def _usable_time(self, ac: Aircraft) -> float:
        """Seconds of flight left above the reserve. The vehicle's own
        estimate (BATTERY_STATUS.time_remaining at its present draw) scaled
        to the reserve when it gives one, else the file's endurance times
        the charge left; the smaller of the two when both are known."""
        v = self.vehicle(ac)
        if v.battery_remaining < 0:
            return ac.spec.usable_time(1.0)
        charge = v.battery_remaining / 100
        model = ac.spec.usable_time(charge)
        if v.battery_time > 0 and charge > 0:
            own = v.battery_time * max(0.0, charge - ac.spec.reserve) / charge
            return min(model, own)
        return model

    def _work(self, task: Task, laid: list[Lane] | None = None) -> Work:
        """A task as the router sees it: where it starts and ends, how long
        (flown by `laid`, else by its lanes, else by an estimate)."""
        spec = task.spec
        laid = laid if laid is not None else task.lanes
        lanes = laid[task.next_lane:] if laid else None
        if lanes is None and isinstance(spec, InspectTask):
            p = self.mission.waypoint(spec.point).xy
            lanes = [Lane(0, p, p)]
        if lanes is None:   # not laid yet: estimate with lanes laid from no particular corner
            fixed = spec.aircraft_type is AircraftType.FIXED_WING
            radius = turn_radius(15.0, BANK_LIMIT_DEG) if fixed else 0.0
            lanes = self.mission.sweep_zone(spec).lanes(spec.spacing, radius, turn_radius=radius)
        duration = spec.duration if isinstance(spec, InspectTask) else 0.0
        return Work(task.name, lanes[0].start, lanes[-1].end, lanes_length(lanes), duration,
                    spec.priority, frozenset({spec.aircraft_type.value}) | spec.needs)

    async def _allocate(self, now: float, phase: str) -> None:
        with self.phases.phase(phase) as sample:
            with self.phases.computing(sample):
                self._changed_while_planning = False
                plans = await self._commit(now, sample)
                # something changed while the routes were searched: look again
                self._planned_version = -1 if self._changed_while_planning else self.state.version
            await self._start_all(plans)

    async def _commit(self, now: float, sample: PhaseSample) -> list[tuple[Aircraft, Task, PlannedMission]]:
        """Decide, plan each decision's mission, and set the statuses."""
        plans = []
        for ac, task, why in await self._decide(now, sample):
            if not ac.idle or task.status is not TaskStatus.UNALLOCATED:
                continue   # died or got busy while the routes were searched
            plans.append((ac, task, self._plan_task(ac, task)))
            ac.task, task.aircraft = task.name, ac.name
            self.state.set_task(now, task, TaskStatus.ALLOCATED, f"to {ac.name}")
            self.state.set_aircraft(now, ac, AircraftStatus.WORKING, f"task {task.name}")
            if task.flown_by:
                self.timeline.add(now, "takeover", ac.name,
                                  f"{task.name} from lane {task.next_lane + 1} of {len(task.lanes)} "
                                  f"(after {', '.join(task.flown_by)}): {why}")
            else:
                self.timeline.add(now, "allocate", ac.name, f"{task.name}: {why}")
            task.flown_by.append(ac.name)
        return plans

    async def _start_all(self, plans: list[tuple[Aircraft, Task, PlannedMission]]) -> None:
        if plans:
            await asyncio.gather(*(self._start_task(ac, t, p) for ac, t, p in plans))

    def _task_altitude(self, task: Task) -> float:
        spec = task.spec
        if spec.altitude is not None:
            return spec.altitude
        if isinstance(spec, InspectTask):
            wp = self.mission.waypoint(spec.point)
            return wp.alt if wp.alt > 0 else self.mission.cruise_altitude
        return self.mission.cruise_altitude

    def _lost_in_flight(self, now: float, b: Aircraft) -> bool:
        """DEAD for a silent link, still unheard, and in the air when last
        heard: it may still be flying where nobody can see it, until the
        flight time its battery had left is over (then it is down: its
        airspace is not held for ever, nor departures behind it)."""
        v = self.vehicle(b)
        return (b.status is AircraftStatus.DEAD and b.death is not None
                and b.death_reason.startswith("no heartbeat") and v.airborne
                and link_lost(now, v, self.mission.heartbeat_timeout) and now < b.aloft_until)

    @staticmethod
    def _lost_altitudes(b: Aircraft) -> tuple[float, float]:
        assert b.death is not None
        return b.death_band if b.death_band is not None else (b.death[2], b.death[2])

    def _bound_text(self, b: Aircraft) -> str:
        lo, hi = self._lost_altitudes(b)
        return f", bound for {lo:.0f}-{hi:.0f} m" if hi - lo >= 1.0 else ""

    def _coming_down(self, now: float, b: Aircraft) -> bool:
        """DEAD, heard, still in the air, and not being flown back to standby
        by the planner: on its battery failsafe's landing, on a landing the
        planner ordered, or holding for one. It comes down from where it is
        now, seen until it is on the ground (landed state, or altitude)."""
        v = self.vehicle(b)
        return (b.status is AircraftStatus.DEAD and v.has_position and v.airborne
                and not (b.reviving or b.standby_pending)
                and not link_lost(now, v, self.mission.heartbeat_timeout))

    def _clear_altitude(self, ac: Aircraft, task: Task, flying: float | None = None,
                        quiet: bool = False) -> float:
        """The task's altitude, or one 2 x ALIM (TCAS's alert height) clear of
        the altitudes every lost-link aircraft may be at (lost_band), and
        above every DEAD aircraft still coming down, whose task this is or
        whose position the mission passes within the distance it flies in a
        heartbeat timeout (planner.runtime.lost_link). Kept until one of them
        is gone (_keep_tasks_clear). `flying`: the altitude it flies the task
        at now, kept if still clear (`quiet`: only the answer, nothing on the
        timeline)."""
        alt = self._task_altitude(task) if flying is None else flying
        if all(b.status is not AircraftStatus.DEAD for b in self.state.aircraft.values() if b is not ac):
            return alt      # nobody lost nor coming down (both are DEAD)
        now, t = self.now(), self.mission.tcas
        v = self.vehicle(ac)
        path = [(v.x, v.y)] + [p for lane in task.lanes[task.next_lane:] for p in (lane.start, lane.end)]

        def near(b: Aircraft, where: tuple[float, float]) -> bool:
            return b.name in task.flown_by or passes_near(
                path, where, b.spec.cruise_speed * self.mission.heartbeat_timeout + t.dmod)

        lost = [b for b in self.state.aircraft.values() if b is not ac and self._lost_in_flight(now, b)
                and near(b, b.death[:2])]
        down = [(b, self.vehicle(b)) for b in self.state.aircraft.values() if b is not ac
                and self._coming_down(now, b) and near(b, (self.vehicle(b).x, self.vehicle(b).y))]
        if not lost and not down:
            return alt
        chosen = deconflicted_altitude(alt, [self._lost_altitudes(b) for b in lost], max(2 * t.alim, t.zthr),
                                       t.min_altitude, t.max_altitude,
                                       may_descend=isinstance(task.spec, InspectTask),
                                       columns=[w.alt for _, w in down])
        seen = ", ".join([f"{b.name} (last heard at {b.death[2]:.0f} m{self._bound_text(b)}, link lost)"
                          for b in lost]
                         + [f"{b.name} (DEAD, coming down from {w.alt:.0f} m)" for b, w in down])
        if quiet:
            return alt if chosen is None else chosen
        if chosen is None:
            self.timeline.add(now, "airspace", ac.name,
                              f"{task.name} at {alt:.0f} m, TCAS only: no altitude within "
                              f"{t.min_altitude:.0f}-{t.max_altitude:.0f} m is clear of {seen}")
            return alt
        if chosen != alt:
            self.timeline.add(now, "airspace", ac.name,
                              f"{task.name} at {chosen:.0f} m, not {alt:.0f} m: clear of {seen}, "
                              f"who may still fly there")
        return chosen

    def _airspace_holders(self, now: float) -> frozenset[str]:
        """The DEAD aircraft that may still fly where nobody can steer them:
        unheard (_lost_in_flight) or coming down (_coming_down)."""
        return frozenset(b.name for b in self.state.aircraft.values()
                         if b.status is AircraftStatus.DEAD
                         and (self._lost_in_flight(now, b) or self._coming_down(now, b)))

    async def _keep_tasks_clear(self, now: float) -> None:
        """Someone began or ceased to hold airspace (_airspace_holders).
        Those already working where a new one may fly, at an altitude too
        near those it may be at, fly the rest of their tasks at a clear one,
        as its replacement does (_clear_altitude): TCAS cannot part them from
        one it does not hear (soak seed 100197: 6.3 m apart) nor steer one
        on its failsafe's landing. Those flying higher for one gone (heard
        again, landed, past its endurance) come back to their task's level."""
        moves = []
        for ac in self.state.aircraft.values():
            if ac.status is not AircraftStatus.WORKING or ac.task is None or ac.plan is None \
                    or ac.name not in self._started_at:
                continue    # not flying a task of the planner's yet: its start plans it clear
            task = self.state.tasks[ac.task]
            if task.lanes and task.next_lane >= len(task.lanes):
                continue
            flying, level = ac.planned_altitude, self._task_altitude(task)
            stays_clear = abs(self._clear_altitude(ac, task, flying, quiet=True) - flying) <= 0.5
            # back to the task's own level only: not down after a column that
            # is still coming down (the soak, seed 100035: "48 m, not 48 m")
            back = abs(flying - level) > 0.5 and abs(self._clear_altitude(ac, task, quiet=True) - level) <= 0.5
            if stays_clear and not back:
                continue
            plan = self._plan_task(ac, task)
            why = "clear of those that may fly there unseen or unsteered" if not stays_clear else \
                "nothing in its way at its task's level now"
            moves.append((ac, task, plan, why))
        if moves:
            await asyncio.gather(*(self._move(ac, task, plan, why) for ac, task, plan, why in moves))

    async def _move(self, ac: Aircraft, task: Task, plan: PlannedMission, why: str) -> None:
        """Fly the rest of `task` by `plan` instead. A failed upload or start
        leaves the aircraft on its task as it was (the vehicle keeps its
        previous mission): said, and left to TCAS."""
        assert ac.profile is not None
        was = ac.planned_altitude
        self.timeline.add(self.now(), "airspace", ac.name, f"{task.name} from lane {task.next_lane + 1} "
                          f"at {plan.altitude:.0f} m, not {was:.0f} m: {why}")
        started = self._started_at.pop(ac.name, None)   # no progress counted while its mission changes
        self._last_current.pop(ac.name, None)
        result = await self.upload(ac, plan)
        failure = None if result.ok else f"mission upload: {result.detail}"
        if ac.task != task.name or ac.status is not AircraftStatus.WORKING:
            # it died or finished the task meanwhile: if it holds the new
            # mission, it goes on from its standby circle, not a lane again
            if failure is None:
                ac.plan = plan
                if ac.status is AircraftStatus.ALIVE and ac.task is None:
                    await self._commands(ac, ac.profile.start_mission(ac.spec.sysid, plan.loiter_seq))
            return
        if failure is None:
            ac.plan, ac.planned_altitude = plan, plan.altitude
            await self._now_or_later(ac, self._restart_task(ac, task, plan))
            return
        if started is not None:
            self._started_at[ac.name] = started
        self.timeline.add(self.now(), "error", ac.name, f"could not move {task.name} clear: {failure}")

    async def _restart_task(self, ac: Aircraft, task: Task, plan: PlannedMission) -> None:
        """_move's start of the task's new plan, once no advisory holds it."""
        if not await self._released(ac, task, plan):
            return
        failure = await self._start_clear_of_advisories(ac, plan)
        self._task_started(ac, self.now())
        if failure is not None:
            self.timeline.add(self.now(), "error", ac.name, f"could not move {task.name} clear: {failure}")

    def _plan_task(self, ac: Aircraft, task: Task) -> PlannedMission:
        assert ac.profile is not None
        alt = self._clear_altitude(ac, task)
        if isinstance(task.spec, InspectTask):
            return self.builder.inspect(ac.spec, ac.profile, task.lanes[0].start, alt,
                                        task.spec.duration)
        return self.builder.survey(ac.spec, ac.profile, task.lanes, task.next_lane, alt)

    async def _start_task(self, ac: Aircraft, task: Task, plan: PlannedMission) -> None:
        assert ac.profile is not None
        self._started_at.pop(ac.name, None)    # the vehicle's MISSION_CURRENT is the old plan's now
        self._last_current.pop(ac.name, None)
        result = await self.upload(ac, plan)
        failure = None if result.ok else f"mission upload: {result.detail}"
        if failure is None:
            ac.plan = plan
            ac.planned_altitude = plan.altitude
            if self._held_by_advisory(ac):
                self.timeline.add(self.now(), "start", ac.name, f"{task.name}: {len(plan)} items accepted; "
                                  "it starts once its resolution advisory ends")
            await self._now_or_later(ac, self._begin_task(ac, task, plan, None))
            return
        await self._begin_task(ac, task, plan, failure)

    async def _now_or_later(self, ac: Aircraft, start) -> None:
        """Await `start` now, or leave it to a background task while an
        advisory that it waits for holds `ac`: that wait is flight time, so
        neither the phase being timed nor the control loop waits with it."""
        if self._held_by_advisory(ac):
            self._spawn(start)
        else:
            await start

    async def _begin_task(self, ac: Aircraft, task: Task, plan: PlannedMission, failure: str | None) -> None:
        """Start `task` by its uploaded `plan` (see _start_clear_of_advisories),
        or say why it could not be, and give the task back."""
        assert ac.profile is not None
        if failure is None:
            if not await self._released(ac, task, plan):
                return
            failure = await self._start_clear_of_advisories(ac, plan)
        now = self.now()
        if failure is None:
            self._task_started(ac, now)
        else:
            self._started_at.pop(ac.name, None)
        if failure is not None:
            self.timeline.add(now, "error", ac.name, f"could not start {task.name}: {failure}")
            if task.status is TaskStatus.ALLOCATED and task.aircraft == ac.name:
                task.aircraft, ac.task = None, None
                task.flown_by.pop()
                self.state.set_task(now, task, TaskStatus.UNALLOCATED, "start failed")
                if ac.status is AircraftStatus.WORKING:
                    self.state.set_aircraft(now, ac, AircraftStatus.ALIVE, "start failed")
            return
        self.timeline.add(now, "start", ac.name,
                          f"{task.name}: {len(plan)} items accepted, flying from lane "
                          f"{task.next_lane + 1} of {len(task.lanes)}")

    # -- step 4: replanning (Algorithm 2) ---------------------------------------------
    async def _replan(self, now: float) -> None:
        """Algorithm 2: FAILED tasks leave their dead aircraft and go back to
        UNALLOCATED, keeping the lanes already flown; then Algorithm 1 again."""
        self._death_pending.clear()
        with self.phases.phase("updating") as sample:
            with self.phases.computing(sample):
                for task in self.state.tasks.values():
                    if task.status is TaskStatus.FAILED:
                        task.aircraft = None
                        self.state.set_task(now, task, TaskStatus.UNALLOCATED,
                                            f"removed from dead aircraft; resume at lane "
                                            f"{task.next_lane + 1}")
                plans = await self._commit(now, sample)
            await self._start_all(plans)

    def _finished(self) -> bool:
        if self.tower.pending and not self._stop.is_set():
            return False      # a plane holding for the approach still needs its clearance
        tasks = list(self.state.tasks.values())
        if all(t.status is TaskStatus.DONE for t in tasks):
            if not self._initialised or any((a.status is AircraftStatus.UNSTARTED and a.launched) or a.reviving
                   or a.standby_pending for a in self.state.aircraft.values()):
                return False   # let every aircraft on its way reach its standby point
            self.finished_reason = "all tasks done"
            self.timeline.add(self.now(), "end", "planner", "all tasks DONE")
            return True
        alive = [a.spec for a in self.state.aircraft.values() if a.status is not AircraftStatus.DEAD]
        remaining = [t for t in tasks if t.status is not TaskStatus.DONE]
        stuck = [t for t in remaining if not any(self.mission.can_do(spec, t.spec) for spec in alive)]
        # Only when nothing left can be done: a task some live aircraft can
        # fly may be between two allocations (a start that failed on a bad link).
        # A zone split in parts stays ALLOCATED while its parts are open.
        if stuck and len(stuck) == len(remaining) and all(
                t.status is not TaskStatus.ALLOCATED for t in tasks if not t.parts):
            names = ", ".join(t.name for t in stuck)
            self.finished_reason = f"no aircraft left able to do {names}"
            self.timeline.add(self.now(), "end", "planner", self.finished_reason)
            return True
        return self._stop.is_set()
