"""The wire side of TCAS: ADSB_VEHICLE built from an aircraft's own
GLOBAL_POSITION_INT, the closest approach a COLLISION report carries, and
(over a stand-in link) which aircraft get altitude commands and how an
advisory's end brings them back."""
from __future__ import annotations

import asyncio
import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.clock import MissionClock
from planner.geo import GeoOrigin
from planner.link.telemetry import FleetTelemetry
from planner.mission.model import AircraftSpec, AircraftStatus, AircraftType, TcasSettings
from planner.profiles import ARDUCOPTER, ARDUPLANE, Here
from planner.runtime.avoidance import ADSB_FLAGS, ICAO_BASE, Avoidance
from planner.runtime.state import Aircraft
from planner.runtime.timeline import Timeline
from planner.tcas import Track, closest_approach


def test_adsb_vehicle_from_global_position_int_keeps_the_units_of_the_spec():
    # 12 m/s north, 5 m/s east, climbing 2 m/s; 265 m AMSL; heading not known (65535)
    pos = mav.MAVLink_global_position_int_message(1000, 434622300, 12728900, 265000, 80000,
                                                  1200, 500, -200, 65535)
    m = Avoidance._adsb(7, pos, age=2.4)
    assert m.ICAO_address == ICAO_BASE + 7 and m.callsign == "MAVC007"
    assert (m.lat, m.lon) == (434622300, 12728900)
    assert m.altitude_type == mav.ADSB_ALTITUDE_TYPE_GEOMETRIC and m.altitude == 265000   # mm AMSL
    assert m.hor_velocity == 1300 and m.ver_velocity == 200                               # cm/s, up +
    assert m.heading == round(math.degrees(math.atan2(500, 1200)) * 100)                  # cdeg
    assert m.emitter_type == mav.ADSB_EMITTER_TYPE_UAV and m.tslc == 2
    assert m.flags == ADSB_FLAGS and not m.flags & mav.ADSB_FLAGS_SIMULATED
    # a reported heading wins over the course computed from the velocity
    pos.hdg = 9000
    assert Avoidance._adsb(7, pos, 0.0).heading == 9000
    # it packs: every field in range
    (back,) = mav.MAVLink(None).parse_buffer(m.pack(mav.MAVLink(None, 255, 190)))
    assert back.ICAO_address == ICAO_BASE + 7 and back.ver_velocity == 200


def test_closest_approach_of_two_tracks():
    a = Track(1, (0.0, 0.0, 80.0), (15.0, 0.0, 0.0), 0.1, 80.0)
    b = Track(2, (300.0, 6.0, 90.0), (-15.0, 0.0, -1.0), 0.1, 80.0)
    t, horiz, vert = closest_approach(a, b)
    assert math.isclose(t, 10.0) and math.isclose(horiz, 6.0) and math.isclose(vert, 0.0, abs_tol=1e-9)
    t, horiz, vert = closest_approach(b, Track(3, (400.0, 0.0, 80.0), (15.0, 0.0, 0.0), 0.1, 80.0))
    assert t == 0.0 and math.isclose(horiz, math.hypot(100, 6))   # opening: now is the closest


class _AcceptingHub:
    """Stands in for the link in these unit tests of the decision logic:
    every command is recorded and ACCEPTED at once, but for those in
    `unanswered`, whose ACKs are lost: they stay pending until ended."""

    def __init__(self, unanswered: frozenset[int] = frozenset()) -> None:
        self.commands: list[tuple[int, int, tuple]] = []
        self.routes: dict[int, object] = {}
        self.signing = None
        self.unanswered = unanswered
        self.pending: list = []

    async def run(self, txn):
        from planner.link.command_client import CommandOutcome, CommandResult
        self.commands.append((txn.target_system, txn.command, txn.params))
        if txn.command in self.unanswered:
            self.pending.append(txn)
            while not txn.done:
                await asyncio.sleep(0)
            return txn.outcome
        return CommandOutcome(txn.command, CommandResult.ACCEPTED, 1)

    def send(self, sysid, msg) -> bool:
        return False


def _aircraft(sysid, kind, profile, **state) -> Aircraft:
    spec = AircraftSpec(f"ac{sysid}", sysid, kind, "SB", 10.0, "red")
    return Aircraft(spec, profile=profile, launched=True, planned_altitude=60.0, **state)


class _Rig:
    """An Avoidance over a fleet whose telemetry the test writes."""

    def __init__(self, fleet: list[Aircraft], hub: _AcceptingHub) -> None:
        self.telemetry = FleetTelemetry(GeoOrigin(43.46, 1.27, 185.0), lambda: 0.0)
        self.timeline = Timeline()
        self.avoid = Avoidance(TcasSettings(), hub, MissionClock(1.0), self.timeline, self.telemetry,
                               lambda: fleet, lambda v: Here(0, 0, 185.0))
        self.auto = {a.spec.sysid: a.profile.auto_mode for a in fleet}

    def place(self, now, sysid, x, alt, vx, mode=None):
        """A report from the vehicle: in its AUTO mode unless `mode` says."""
        v = self.telemetry.get(sysid)
        v.x, v.y, v.alt, v.vx, v.vy, v.vz = x, 0.0, alt, vx, 0.0, 0.0
        v.position_time = v.seen = v.heard = now
        v.base_mode, v.custom_mode = mav.MAV_MODE_FLAG_SAFETY_ARMED, self.auto[sysid] if mode is None else mode
        v.landed_state = mav.MAV_LANDED_STATE_IN_AIR

    async def fly(self, now: float, cycles: int, positions) -> float:
        """`positions(k)`: [(sysid, x, alt, vx)] at cycle k; one TCAS cycle each 0.5 s."""
        for k in range(cycles):
            for p in positions(k):
                self.place(now, *p)
            self.avoid.cycle(now)
            for _ in range(5):
                await asyncio.sleep(0)
            now += 0.5
        return now


def test_dead_aircraft_still_in_the_air_are_steered_apart_unless_out_of_reach():
    """The soak once counted two DEAD aircraft 9 m apart at the same height,
    both airborne: a battery-killed plane on its forced landing and a copter
    the operator had landed. DEAD means out of the task allocation, not out of
    the sky: a landing aircraft the planner ordered down (and a revived one
    flying back to standby) is still told to climb or descend, and once
    clear the landing is ordered again; one whose link is lost gets nothing,
    nor does one on its battery failsafe's landing (below)."""
    copter = _aircraft(1, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, landing=True)
    plane = _aircraft(2, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.DEAD, landing=True)
    lost = _aircraft(3, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.DEAD)   # link lost, RTL
    back = _aircraft(4, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, standby_pending=True)
    fleet = [copter, plane, lost, back]
    hub = _AcceptingHub()
    rig = _Rig(fleet, hub)
    healthy = rig.telemetry.get(9)
    assert [Avoidance.steerable(a, healthy) for a in fleet] == [True, True, False, True]
    relaunching = _aircraft(5, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, reviving=True)
    assert Avoidance.steerable(relaunching, healthy)       # taking off again, from where it came down

    async def scenario():
        # copter and plane converge head-on at 40 m, as in the soak; so do the
        # link-lost plane and the revived copter, 1 km away
        def closing(k):
            gap = 60.0 - 10.0 * k
            return [(1, -gap / 2, 40.0, 10.0), (2, gap / 2, 40.3, -10.0),
                    (3, 1000.0 - gap / 2, 40.0, 10.0), (4, 1000.0 + gap / 2, 40.3, -10.0)]
        now = await rig.fly(0.0, 4, closing)
        told = {sysid for sysid, _, _ in hub.commands}
        assert {1, 2} <= told, rig.timeline.events
        assert 4 in told and 3 not in told
        hub.commands.clear()
        # they part: far apart and opening, until the advisories end
        await rig.fly(now, 40, lambda k: [(1, -500.0 - 10 * k, 40.0, -10.0), (2, 500.0 + 10 * k, 40.0, 10.0),
                                          (3, 300.0 - 10 * k, 40.0, -10.0), (4, 1700.0 + 10 * k, 40.0, 10.0)])

    asyncio.run(scenario())
    cleared = {e.subject: e.text for e in rig.timeline.events if e.text.startswith("clear of conflict")}
    assert cleared["ac1"] == cleared["ac2"] == "clear of conflict: landing again"
    assert cleared["ac4"].startswith("clear of conflict: back to 60 m")
    # the landings ordered again: ArduCopter's LAND mode, ArduPlane's DO_LAND_START
    assert any(s == 1 and c == mav.MAV_CMD_DO_SET_MODE and p[1] == 9 for s, c, p in hub.commands)
    assert (2, mav.MAV_CMD_DO_LAND_START) in {(s, c) for s, c, _ in hub.commands}
    assert all(s != 3 for s, _, _ in hub.commands)


def test_a_battery_failsafe_landing_is_not_stopped_and_the_live_one_takes_the_whole_manoeuvre():
    """The soak, seed 300021: a PX4 copter killed (battery FAILED) came down
    on its failsafe's landing under the copter that had taken its inspection
    over. TCAS told it HOLD at its 20 m floor (it climbed back from 2 m) and
    the other CLIMB, again and again. A dying aircraft must come down: it is
    never commanded, its own descent is taken as fixed, and the live one
    alone makes the separation."""
    live = _aircraft(1, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.WORKING)
    dying = _aircraft(2, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, landing=True)
    live.planned_altitude = dying.planned_altitude = 25.0
    hub = _AcceptingHub()
    rig = _Rig([live, dying], hub)
    rig.telemetry.get(2).charge_state = mav.MAV_BATTERY_CHARGE_STATE_FAILED
    land = 9   # ArduCopter LAND
    assert not Avoidance.steerable(dying, rig.telemetry.get(2))

    async def scenario():
        # the live one comes in at 25 m over the dying one, which sinks from 20 m at 1.5 m/s
        def closing(k):
            return [(1, -40.0 + 8.0 * k, 25.0, 8.0), (2, 0.0, max(20.0 - 0.75 * k, 0.5), 0.0, land)]
        def v(k):
            rig.telemetry.get(2).vz = -1.5 if k < 26 else 0.0
        now = 0.0
        for k in range(30):
            for p in closing(k):
                rig.place(now, *p)
            v(k)
            rig.avoid.cycle(now)
            for _ in range(5):
                await asyncio.sleep(0)
            now += 0.5

    asyncio.run(scenario())
    assert rig.avoid.tcas.pairs or rig.avoid.advisories, "no conflict: the test proves nothing"
    assert all(s != 2 for s, _, _ in hub.commands), hub.commands       # never told anything
    told = [a for a in rig.avoid.advisories if a.name == "ac1"]
    assert told and all(a.sense > 0 for a in told), told                 # the live one climbs
    assert not [e for e in rig.timeline.events if e.subject == "ac2" and e.kind == "tcas"
                and ("HOLD" in e.text or "landing again" in e.text)]


def test_an_ended_advisory_stops_its_resends_and_its_aircraft_is_seen_back_in_auto():
    """Found by the soak on a 25 % lossy link: a copter's DO_REPOSITION (its
    climb) went unanswered and was still being resent when the advisory
    ended; a resend reached the vehicle after the SET_MODE AUTO that ended it
    and left it hovering in GUIDED, holding its task, for the rest of the run.
    Now the advisory's unanswered commands stop at its end, and an aircraft
    not seen back in AUTO is sent back again, a few times at most."""
    copter = _aircraft(1, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.WORKING)
    plane = _aircraft(2, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.WORKING)
    hub = _AcceptingHub(unanswered=frozenset({mav.MAV_CMD_DO_REPOSITION}))
    rig = _Rig([copter, plane], hub)
    guided = 4

    async def scenario():
        now = await rig.fly(0.0, 4, lambda k: [(1, -30.0 + 5 * k, 40.0, 10.0), (2, 30.0 - 5 * k, 40.3, -10.0)])
        (climb,) = hub.pending
        assert not climb.done                       # its ACK lost: still being resent
        # apart and opening; the late DO_REPOSITION has put the copter in GUIDED
        now = await rig.fly(now, 12, lambda k: [(1, -300.0 - 10 * k, 40.0, -10.0, guided),
                                                (2, 300.0 + 10 * k, 40.0, 10.0)])
        assert climb.done and climb.outcome.result.name == "CANCELLED"     # no more resends
        again = [e for e in rig.timeline.events if "back to the mission again" in e.text]
        assert again and again[0].subject == "ac1" and "GUIDED" in again[0].text
        # once in AUTO it is left alone
        resends = sum(1 for s, c, _ in hub.commands if s == 1 and c == mav.MAV_CMD_DO_SET_MODE)
        await rig.fly(now, 20, lambda k: [(1, -500.0 - 10 * k, 40.0, -10.0), (2, 500.0 + 10 * k, 40.0, 10.0)])
        assert sum(1 for s, c, _ in hub.commands if s == 1 and c == mav.MAV_CMD_DO_SET_MODE) == resends
        assert not [e for e in rig.timeline.events if e.kind == "error"]

    asyncio.run(scenario())


def test_a_new_advisory_stops_the_resends_of_the_last_ones_way_back():
    """The soak, seed 100047 (16 % lossy link): a copter's way back to its
    mission (SET_MODE AUTO) went unanswered and was still being resent when
    a new advisory sent it up (DO_REPOSITION, accepted); the resend landed
    after it, the copter went back to AUTO and descended against its climb,
    the pair reversed and the two crossed, 4.4 m apart. Now a new advisory
    stops the way back's resends."""
    copter = _aircraft(1, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.WORKING)
    plane = _aircraft(2, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.WORKING)
    hub = _AcceptingHub(unanswered=frozenset({mav.MAV_CMD_DO_SET_MODE}))
    rig = _Rig([copter, plane], hub)

    async def scenario():
        now = await rig.fly(0.0, 4, lambda k: [(1, -30.0 + 5 * k, 40.0, 10.0), (2, 30.0 - 5 * k, 40.3, -10.0)])
        assert 1 in rig.avoid.tcas.manoeuvres
        # apart and opening: the advisory ends, the copter's way back goes unanswered
        now = await rig.fly(now, 8, lambda k: [(1, -300.0 - 10 * k, 40.0, -10.0),
                                               (2, 300.0 + 10 * k, 40.0, 10.0)])
        back = [t for t in hub.pending if t.target_system == 1 and not t.done]
        assert back, "the way back must still be waiting for its ACK"
        # converging again: a new advisory for the copter
        now = await rig.fly(now, 4, lambda k: [(1, -30.0 + 5 * k, 40.0, 10.0), (2, 30.0 - 5 * k, 40.3, -10.0)])
        assert 1 in rig.avoid.tcas.manoeuvres
        assert all(t.done and t.outcome.result.name == "CANCELLED" for t in back)   # no more resends
        assert not [e for e in rig.timeline.events if e.kind == "error"]

    asyncio.run(scenario())


def test_one_in_its_takeoff_climb_is_taken_to_climb_to_the_planners_takeoff_altitude():
    """A plane whose standby point is at 30 m still climbs to its NAV_TAKEOFF's
    40 m first (and ArduPlane ignores advisories until then): the one over
    it must clear that, not the 30 m it is planned at afterwards."""
    climber = _aircraft(1, AircraftType.FIXED_WING, ARDUPLANE)
    level = _aircraft(2, AircraftType.FIXED_WING, ARDUPLANE)
    climber.planned_altitude, level.planned_altitude = 30.0, 36.0
    rig = _Rig([climber, level], _AcceptingHub())

    async def scenario():
        rig.place(0.0, 1, -40.0, 28.0, 15.0)
        rig.place(0.0, 2, 40.0, 36.0, -15.0)
        v = rig.telemetry.get(1)
        v.vz, v.landed_state = 5.0, mav.MAV_LANDED_STATE_TAKEOFF
        return rig.avoid.cycle(0.0)

    d = asyncio.run(scenario())
    assert d.climbing_out == [1] and d.advisories[1].sense == +1
    # 2.6 s to the closest approach: 28 m + 5 m/s would be 41 m, its takeoff ends at 40
    assert d.advisories[2].sense == +1 and d.advisories[2].target_altitude >= 40.0 + TcasSettings().alim
