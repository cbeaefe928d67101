"""The TCAS on the wire: every period (mission time, at any speedup) the
fleet's reported positions go through the pure core (planner.tcas) and its
decisions come out as MAVLink.

- Each advisory becomes the aircraft's own altitude command (its autopilot
  profile: DO_CHANGE_ALTITUDE, DO_REPOSITION, PX4's equivalent), confirmed by
  COMMAND_ACK, resent within the period when no ACK comes, sent again on the
  next cycle when it failed, and re-asserted when the mission moves on
  (ArduPlane's next waypoint brings its own altitude back).
- Its effect is checked in the next position reports: the core counts the
  cycles an aircraft does not move its way, and the timeline says so.
- The aircraft in conflict are told with COLLISION (id 247), and every
  aircraft gets the others as ADSB_VEHICLE traffic (id 246) at 1 Hz, so an
  autopilot with its own avoidance (ArduPilot AP_Avoidance, PX4 traffic
  avoidance) sees the fleet.
"""
from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass, field
from typing import Callable, Iterable

from ..clock import MissionClock
from ..link.command_client import CommandOutcome, CommandResult, CommandTransaction
from ..link.hub import Hub
from ..link.telemetry import FleetTelemetry, VehicleState
from ..link.wire import MAV
from ..mission.model import AircraftStatus, AircraftType, TcasSettings
from ..profiles import Here
from ..tcas import Tcas, TcasDecision, Threat, Track, closest_approach
from .crashes import watch
from .missions import TAKEOFF_ALTITUDE
from .state import Aircraft
from .timeline import Timeline

ICAO_BASE = 0xAC0000        # relayed traffic: ICAO address = ICAO_BASE + sysid (24 bits)
RELAY_PERIOD = 1.0          # mission s between ADSB_VEHICLE rounds (1 Hz per aircraft)
COLLISION_PERIOD = 1.0      # mission s between repeated COLLISION reports of one conflict
MAX_TRAFFIC = 25            # nearest others relayed to each aircraft (AP_ADSB keeps a short list)
RELAY_RANGE = 2000.0        # m: farther traffic is not relayed (a fleet over a wide area stays O(N))
TRAFFIC_MAX_AGE = 3.0       # s: an older position is not relayed
# m/s climb and sink under an advisory, by type: ArduPlane's TECS_CLMB_MAX/TECS_SINK_MAX
# and ArduCopter's WPNAV_SPEED_UP/WPNAV_SPEED_DN defaults (the built-in vehicles' too)
ADVISORY_RATES = {AircraftType.FIXED_WING: (5.0, 5.0), AircraftType.MULTIROTOR: (2.5, 1.5)}
ADSB_FLAGS = (MAV.ADSB_FLAGS_VALID_COORDS | MAV.ADSB_FLAGS_VALID_ALTITUDE | MAV.ADSB_FLAGS_VALID_HEADING
              | MAV.ADSB_FLAGS_VALID_VELOCITY | MAV.ADSB_FLAGS_VALID_CALLSIGN
              | MAV.ADSB_FLAGS_VERTICAL_VELOCITY_VALID)


@dataclass
class AdvisoryRecord:
    time: float
    sysid: int
    name: str
    sense: int
    target: float
    intruder: str
    position: tuple[float, float, float]


@dataclass
class _Order:
    """The altitude command an aircraft was last given for an advisory."""

    target: float
    seq: int                 # MISSION_CURRENT when sent
    state: str = "sending"   # sending | accepted | failed
    failures: int = 0
    txns: list[CommandTransaction] = field(default_factory=list)


# Wall seconds an advisory's command waits before a resend, at least: its
# own ack timeout is one TCAS period of mission time, and the hub's floor
# for every other transaction (150 ms, planner.link.hub.MIN_RESEND_WALL) is
# 2.3 s of mission time at 15x (the soak, seed 100047: a copter's lost CLIMB
# was resent 2.3 s later, after TCAS had called it non-compliant and
# reversed the pair, and the two crossed 4.3 m apart). A resend too early
# costs a duplicate that the vehicle answers again (the same altitude, the
# same mode: nothing changes), and a command that fails is sent again by the
# next cycle anyway.
ADVISORY_RESEND_WALL = 0.01
RESUME_CHECK = 2.0          # mission s after an advisory's end before its aircraft must be back in AUTO
RESUME_TRIES = 3            # times the way back to the mission is sent


@dataclass
class _Resume:
    """An aircraft sent back to its mission at the end of an advisory."""

    sent: float
    tries: int = 1


@dataclass
class AvoidanceStats:
    cycles: list[float] = field(default_factory=list)     # mission time of each cycle
    commands: int = 0
    accepted: int = 0
    failed: int = 0
    collision_sent: int = 0
    adsb_sent: int = 0
    reversals: int = 0
    noncompliant: int = 0


class Avoidance:
    def __init__(self, settings: TcasSettings, hub: Hub, clock: MissionClock, timeline: Timeline,
                 telemetry: FleetTelemetry, aircraft: Callable[[], Iterable[Aircraft]],
                 here: Callable[[VehicleState], Here]) -> None:
        self.settings = settings
        self.hub = hub
        self.clock = clock
        self.timeline = timeline
        self.telemetry = telemetry
        self.aircraft = aircraft
        self.here = here
        self.tcas = Tcas(settings)
        self.advisories: list[AdvisoryRecord] = []
        self.stats = AvoidanceStats()
        self._orders: dict[int, _Order] = {}
        self._resumes: dict[int, _Resume] = {}
        # the way back to the mission last sent per aircraft, until a new advisory supersedes it
        self._returns: dict[int, list[CommandTransaction]] = {}
        self._positions: dict[int, object] = {}            # last GLOBAL_POSITION_INT per sysid
        self._collision_at: dict[tuple[int, int], float] = {}
        self._next_relay = 0.0
        self._stale: set[int] = set()
        self._tasks: set[asyncio.Task] = set()
        self._crash: BaseException | None = None   # a command task that raised
        telemetry.listeners.append(self._on_message)

    def _on_message(self, v: VehicleState, msg) -> None:
        if msg.get_type() == "GLOBAL_POSITION_INT":
            self._positions[v.sysid] = msg

    def ordered_altitude(self, sysid: int) -> float | None:
        """The altitude the aircraft's advisory last sent it to, if one is in force."""
        order = self._orders.get(sysid)
        return order.target if order is not None else None

    def mission_changed(self, sysid: int) -> None:
        """A new mission brings its own altitudes: the next cycle re-asserts
        any advisory still in force."""
        self._orders.pop(sysid, None)

    # -- the loop ------------------------------------------------------------------
    async def run(self) -> None:
        """Cycles on a fixed grid of mission time: a late cycle is not made up
        by a burst, the next one is back on the grid."""
        period = self.settings.period
        next_t = self.clock.now()
        try:
            while True:
                next_t += period
                await self.clock.sleep_until(next_t)
                now = self.clock.now()
                if now - next_t > period:
                    next_t += period * math.floor((now - next_t) / period)
                if self._crash is not None:
                    raise self._crash     # run()'s own task fails: the controller ends the run
                self.cycle(now)
        finally:
            for t in list(self._tasks):
                t.cancel()

    def _spawn(self, coro) -> None:
        task = watch(asyncio.get_running_loop().create_task(coro, name=coro.__qualname__), self._crashed)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def _crashed(self, name: str, exc: BaseException) -> None:
        self._crash = self._crash or exc

    # -- one cycle -----------------------------------------------------------------
    def cycle(self, now: float) -> TcasDecision:
        self.stats.cycles.append(now)
        fleet = {ac.spec.sysid: ac for ac in self.aircraft()}
        tracks = {}
        for ac in fleet.values():
            v = self.telemetry.get(ac.spec.sysid)
            if not ac.launched or not v.has_position or not v.airborne:
                continue
            climb, sink = ADVISORY_RATES.get(ac.spec.type, (5.0, 5.0))
            # in its takeoff climb it climbs to the planner's NAV_TAKEOFF altitude, whatever it is told
            takeoff = v.landed_state == MAV.MAV_LANDED_STATE_TAKEOFF
            # One TCAS does not command (its own failsafe's, a pilot's) flies
            # its own path, from where it is at its own vertical speed: the
            # other takes the whole manoeuvre, as against an intruder without
            # TCAS.
            commanded = self.steerable(ac, v)
            tracks[ac.spec.sysid] = Track(ac.spec.sysid, (v.x, v.y, v.alt), (v.vx, v.vy, v.vz),
                                          now - v.position_time,
                                          ac.planned_altitude if commanded else v.alt, climb, sink,
                                          follows=commanded and not takeoff,
                                          takeoff_altitude=TAKEOFF_ALTITUDE if takeoff else None)
        decision = self.tcas.step(now, list(tracks.values()))
        self._log(now, decision, fleet)
        self._command(now, decision, fleet)
        self._check_resumed(now, fleet)
        self._report_conflicts(now, decision, tracks)
        if now >= self._next_relay:
            self._next_relay = now + RELAY_PERIOD
            self._relay_traffic(now, fleet)
        return decision

    def _log(self, now: float, d: TcasDecision, fleet: dict[int, Aircraft]) -> None:
        name = {sid: ac.name for sid, ac in fleet.items()}
        for sid in sorted(set(d.stale) - self._stale):
            self.timeline.add(now, "tcas", name.get(sid, str(sid)),
                              f"position older than {self.settings.max_age:g} s: not trusted")
        self._stale = set(d.stale)
        for a, b, tau in d.new_ra:
            self.timeline.add(now, "tcas", f"{name[a]}/{name[b]}", f"resolution advisory, tau {tau:.1f} s")
        for a, b in d.reversals:
            self.stats.reversals += 1
            self.timeline.add(now, "tcas", f"{name[a]}/{name[b]}", "sense reversal")
        for sid, what in d.noncompliant:
            self.stats.noncompliant += 1
            self.timeline.add(now, "tcas", name[sid], f"not complying: {what}")
        for a, b in d.no_room:
            self.timeline.add(now, "tcas", f"{name[a]}/{name[b]}",
                              "no room in the altitude band to part them")

    # -- altitude commands ---------------------------------------------------------------
    def _command(self, now: float, d: TcasDecision, fleet: dict[int, Aircraft]) -> None:
        for sysid, ra in d.advisories.items():
            ac = fleet[sysid]
            v = self.telemetry.get(sysid)
            if not self.steerable(ac, v):
                continue
            order = self._orders.get(sysid)
            changed = order is None or abs(order.target - ra.target_altitude) > 0.5
            if changed:
                word = {1: "CLIMB", -1: "DESCEND", 0: "HOLD"}[ra.sense]
                self.timeline.add(now, "tcas", ac.name, f"{word} to {ra.target_altitude:.0f} m "
                                                        f"(intruder {fleet[ra.intruder].name})")
                self.advisories.append(AdvisoryRecord(now, sysid, ac.name, ra.sense, ra.target_altitude,
                                                      fleet[ra.intruder].name, (v.x, v.y, v.alt)))
            elif order.state == "sending" or (order.state == "accepted" and order.seq == v.mission_seq):
                continue
            failures = order.failures if order is not None and not changed else 0
            self._supersede(order)
            # a way back still being resent would undo this advisory when it lands (the soak,
            # seed 100047: a copter's AUTO, retried on a lossy link, came after its CLIMB)
            self._cancel(self._returns.pop(sysid, ()))
            self._resumes.pop(sysid, None)
            txns = ac.profile.change_altitude(sysid, ra.target_altitude, self.here(v))
            self._orders[sysid] = _Order(ra.target_altitude, v.mission_seq, failures=failures, txns=txns)
            self._spawn(self._send(ac, txns, self._orders[sysid]))
        for sysid in d.returning:
            ac = fleet[sysid]
            self._supersede(self._orders.pop(sysid, None))
            if not self.steerable(ac, self.telemetry.get(sysid)):
                continue
            if ac.status is AircraftStatus.DEAD and ac.landing:
                self.timeline.add(now, "tcas", ac.name, "clear of conflict: landing again")
                txns = ac.profile.land(sysid)
            elif ac.holding:      # circling in LOITER: back to its level, not to the mission
                self.timeline.add(now, "tcas", ac.name, f"clear of conflict: holding at {ac.planned_altitude:.0f} m")
                txns = ac.profile.change_altitude(sysid, ac.planned_altitude, self.here(self.telemetry.get(sysid)))
            else:
                self.timeline.add(now, "tcas", ac.name, f"clear of conflict: back to {ac.planned_altitude:.0f} m")
                txns = ac.profile.resume_altitude(sysid, ac.planned_altitude,
                                                  self.here(self.telemetry.get(sysid)))
                self._resumes[sysid] = _Resume(now)
            self._returns[sysid] = txns
            self._spawn(self._send(ac, txns, None))

    @classmethod
    def _supersede(cls, order: _Order | None) -> None:
        """Stop resending an order's commands that have not been answered:
        a resend arriving after the way back to the mission would undo it
        (the soak saw a copter's DO_REPOSITION, resent on a lossy link after
        its advisory had ended, leave it hovering in GUIDED for good)."""
        cls._cancel(order.txns if order is not None else ())

    @staticmethod
    def _cancel(txns) -> None:
        for txn in txns:
            if not txn.done:
                txn.outcome = CommandOutcome(txn.command, CommandResult.CANCELLED, txn.attempts)

    def _check_resumed(self, now: float, fleet: dict[int, Aircraft]) -> None:
        """An aircraft sent back to its mission must be seen in its AUTO mode
        soon after: a late or reordered advisory command can still land
        after the way back. If not, the way back is sent again."""
        for sysid, r in list(self._resumes.items()):
            ac = fleet.get(sysid)
            if ac is None or not self.steerable(ac, self.telemetry.get(sysid)) or (
                    ac.status is AircraftStatus.DEAD and (ac.landing or ac.holding)):
                del self._resumes[sysid]
                continue
            v = self.telemetry.get(sysid)
            if v.custom_mode == ac.profile.auto_mode and v.heard > r.sent:
                del self._resumes[sysid]
            elif now - r.sent >= RESUME_CHECK * r.tries:
                if r.tries >= RESUME_TRIES:
                    del self._resumes[sysid]
                    self.timeline.add(now, "error", ac.name, f"still in {ac.profile.mode_name(v.custom_mode)} "
                                                             f"after {r.tries} returns to its mission")
                    continue
                r.tries += 1
                self.timeline.add(now, "tcas", ac.name, f"still in {ac.profile.mode_name(v.custom_mode)} "
                                                        f"after its advisory: back to the mission again")
                txns = ac.profile.resume_altitude(sysid, ac.planned_altitude, self.here(v))
                self._returns[sysid] = txns
                self._spawn(self._send(ac, txns, None))

    @staticmethod
    def steerable(ac: Aircraft, v: VehicleState) -> bool:
        """Whether TCAS commands it. A DEAD aircraft still in the air is
        traffic all the same: one coming down on a landing the planner
        ordered, or a revived one flying the planner's mission back to
        standby, is steered like a live one (two of them once met 9 m apart,
        neither told to move), and so is one being relaunched (a revived
        copter took off under the one that had taken over its task: 0 m and
        4.9 m), or one holding for its landing. One whose link is lost, or
        that a pilot, another GCS or its own failsafe has taken, is left to
        them: so is one on its battery failsafe's landing, which must come
        down now (the soak, seed 300021: a PX4 copter on its battery
        failsafe, told HOLD at TCAS's 20 m floor, climbed back from 2 m
        under the one that had taken its inspection over, again and again)."""
        if ac.profile is None:
            return False
        if ac.status is AircraftStatus.DEAD and v.battery_failing and not (ac.reviving or ac.standby_pending):
            return False
        return (ac.status is not AircraftStatus.DEAD or ac.landing or ac.holding
                or ac.standby_pending or ac.reviving)

    async def _send(self, ac: Aircraft, txns: list[CommandTransaction], order: _Order | None) -> None:
        """Run the commands in order, each resent every period until its
        COMMAND_ACK; a failure is said once and the order marked for the
        next cycle to send again."""
        for txn in txns:
            txn.ack_timeout = self.settings.period
            txn.min_resend_wall = ADVISORY_RESEND_WALL
            self.stats.commands += 1
            outcome = await self.hub.run(txn)
            if outcome.result is CommandResult.CANCELLED and (
                    order is None or self._orders.get(ac.spec.sysid) is not order):
                return      # superseded: by a newer order, the advisory's end, or a new advisory
            if not outcome.ok:
                self.stats.failed += 1
                if order is not None:
                    order.state = "failed"
                    order.failures += 1
                    if order.failures > 1:
                        return
                self.timeline.add(self.clock.now(), "error", ac.name,
                                  f"{outcome}{'; sent again next cycle' if order is not None else ''}")
                return
            self.stats.accepted += 1
        if order is not None:
            order.state = "accepted"

    # -- COLLISION to the aircraft in conflict -------------------------------------------
    def _report_conflicts(self, now: float, d: TcasDecision, tracks: dict[int, Track]) -> None:
        high = {key for key, p in self.tcas.pairs.items() if p.threat is Threat.RA}
        low = {(a, b) for a, b, _ in d.new_ta}
        for key in sorted(high | low):
            if key[0] not in tracks or key[1] not in tracks:
                continue
            due = self._collision_at.get(key)
            if key in low or due is None or now - due >= COLLISION_PERIOD:
                level = MAV.MAV_COLLISION_THREAT_LEVEL_HIGH if key in high else MAV.MAV_COLLISION_THREAT_LEVEL_LOW
                action = (MAV.MAV_COLLISION_ACTION_ASCEND_OR_DESCEND if key in high
                          else MAV.MAV_COLLISION_ACTION_REPORT)
                self._collision(key, tracks, level, action)
                self._collision_at[key] = now
        for key in d.cleared:
            self._collision_at.pop(key, None)
            if key[0] in tracks and key[1] in tracks:
                self._collision(key, tracks, MAV.MAV_COLLISION_THREAT_LEVEL_NONE, MAV.MAV_COLLISION_ACTION_NONE)

    def _collision(self, key: tuple[int, int], tracks: dict[int, Track], level: int, action: int) -> None:
        a, b = tracks[key[0]], tracks[key[1]]
        t, horiz, vert = closest_approach(a, b)
        for me, other in ((a, b), (b, a)):
            msg = MAV.MAVLink_collision_message(MAV.MAV_COLLISION_SRC_MAVLINK_GPS_GLOBAL_INT, other.sysid,
                                                action, level, t, vert, horiz)
            if self.hub.send(me.sysid, msg):
                self.stats.collision_sent += 1

    # -- ADSB_VEHICLE relay --------------------------------------------------------------
    def _relay_traffic(self, now: float, fleet: dict[int, Aircraft]) -> None:
        fresh = {}
        for sysid, msg in self._positions.items():
            v = self.telemetry.get(sysid)
            if sysid in fleet and now - v.position_time <= TRAFFIC_MAX_AGE:
                fresh[sysid] = (v, self._adsb(sysid, msg, now - v.position_time))
        # Each report is packed once and the same frame goes to every aircraft
        # it is relayed to (it has no target): N packs a round, not N x 25.
        # Not when signing: each frame's timestamp must be newer than every
        # frame sent before it on the link (vehicles behind one radio hear
        # them all), so each is packed as it goes out.
        frames = {} if self.hub.signing is not None else {
            sid: self.hub.pack(fresh[sid][1]) for sid in fresh}
        for me in fleet:
            mine = self.telemetry.get(me)
            if me not in fresh or me not in self.hub.routes:
                continue
            others = sorted((r, sid) for sid, (v, _) in fresh.items()
                            if sid != me and (r := math.hypot(v.x - mine.x, v.y - mine.y)) <= RELAY_RANGE)
            for _, sid in others[:MAX_TRAFFIC]:
                if self.hub.send_raw(me, frames[sid]) if frames else self.hub.send(me, fresh[sid][1]):
                    self.stats.adsb_sent += 1

    @staticmethod
    def _adsb(sysid: int, pos, age: float):
        """ADSB_VEHICLE from an aircraft's own GLOBAL_POSITION_INT: geometric
        (AMSL) altitude in mm, course in cdeg, speeds in cm/s (vertical up)."""
        vn, ve = pos.vx, pos.vy
        course = pos.hdg if pos.hdg != 65535 else int(round(math.degrees(math.atan2(ve, vn)) * 100)) % 36000
        return MAV.MAVLink_adsb_vehicle_message(
            ICAO_BASE + sysid, pos.lat, pos.lon, MAV.ADSB_ALTITUDE_TYPE_GEOMETRIC, pos.alt,
            course, min(int(math.hypot(vn, ve)), 65535), max(-32768, min(32767, -pos.vz)),
            f"MAVC{sysid:03d}".encode(), MAV.ADSB_EMITTER_TYPE_UAV, min(255, max(0, int(age))),
            ADSB_FLAGS, 0)

    def summary(self) -> dict:
        c = self.stats.cycles
        gaps = [b - a for a, b in zip(c, c[1:])]
        return {"period": self.settings.period, "cycles": len(c),
                "mean_period": (c[-1] - c[0]) / (len(c) - 1) if len(c) > 1 else None,
                "max_gap": max(gaps) if gaps else None, "cycle_times": [round(t, 3) for t in c],
                "commands": self.stats.commands, "accepted": self.stats.accepted,
                "failed": self.stats.failed, "collision_sent": self.stats.collision_sent,
                "adsb_sent": self.stats.adsb_sent, "reversals": self.stats.reversals,
                "noncompliant": self.stats.noncompliant}
