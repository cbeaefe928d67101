"""The wire side of TCAS, its pure parts: ADSB_VEHICLE built from an
aircraft's own GLOBAL_POSITION_INT, and the closest approach a COLLISION
report carries."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.runtime.avoidance import ADSB_FLAGS, ICAO_BASE, Avoidance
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
    """Stands in for the link in this unit test of the decision logic: every
    command is ACCEPTED at once and recorded."""

    def __init__(self) -> None:
        self.commands: list[tuple[int, int, tuple]] = []
        self.routes: dict[int, object] = {}

    async def run(self, txn):
        from planner.link.command_client import CommandOutcome, CommandResult
        self.commands.append((txn.target_system, txn.command, txn.params))
        return CommandOutcome(txn.command, CommandResult.ACCEPTED, 1)

    def send(self, sysid, msg) -> bool:
        return False


def test_dead_aircraft_still_in_the_air_are_steered_apart_unless_out_of_reach():
    """The soak once counted two DEAD aircraft 9 m apart at the same height,
    both airborne: a battery-killed plane on its forced landing and a copter
    the operator had landed. DEAD means out of the task allocation, not out of
    the sky: a landing aircraft (and a revived one flying back to standby) is
    still told to climb or descend, and once clear the landing is ordered
    again; one whose link is lost gets nothing."""
    import asyncio

    from planner.clock import MissionClock
    from planner.geo import GeoOrigin
    from planner.link.telemetry import FleetTelemetry
    from planner.mission.model import AircraftSpec, AircraftStatus, AircraftType, TcasSettings
    from planner.profiles import ARDUCOPTER, ARDUPLANE, Here
    from planner.runtime.state import Aircraft
    from planner.runtime.timeline import Timeline

    def aircraft(sysid, kind, profile, **state) -> Aircraft:
        spec = AircraftSpec(f"ac{sysid}", sysid, kind, "SB", 10.0, "red")
        return Aircraft(spec, profile=profile, launched=True, planned_altitude=60.0, **state)

    copter = aircraft(1, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, landing=True)
    plane = aircraft(2, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.DEAD, landing=True)
    lost = aircraft(3, AircraftType.FIXED_WING, ARDUPLANE, status=AircraftStatus.DEAD)   # link lost, RTL
    back = aircraft(4, AircraftType.MULTIROTOR, ARDUCOPTER, status=AircraftStatus.DEAD, standby_pending=True)
    fleet = [copter, plane, lost, back]
    assert [Avoidance.steerable(a) for a in fleet] == [True, True, False, True]

    async def scenario():
        hub = _AcceptingHub()
        clock = MissionClock(1.0)
        telemetry = FleetTelemetry(GeoOrigin(43.46, 1.27, 185.0), lambda: 0.0)
        timeline = Timeline()
        avoid = Avoidance(TcasSettings(), hub, clock, timeline, telemetry, lambda: fleet,
                          lambda v: Here(0, 0, 185.0))

        def place(now, sysid, x, y, alt, vx, vy):
            v = telemetry.get(sysid)
            v.x, v.y, v.alt, v.vx, v.vy, v.vz = x, y, alt, vx, vy, 0.0
            v.position_time = v.seen = now
            v.base_mode, v.landed_state = mav.MAV_MODE_FLAG_SAFETY_ARMED, mav.MAV_LANDED_STATE_IN_AIR

        now = 0.0
        # copter and plane converge head-on at 40 m, as in the soak; so do the
        # link-lost plane and the revived copter, 1 km away
        for _ in range(4):
            gap = 60.0 - 20.0 * now
            place(now, 1, -gap / 2, 0.0, 40.0, 10.0, 0.0)
            place(now, 2, gap / 2, 0.0, 40.3, -10.0, 0.0)
            place(now, 3, 1000.0 - gap / 2, 0.0, 40.0, 10.0, 0.0)
            place(now, 4, 1000.0 + gap / 2, 0.0, 40.3, -10.0, 0.0)
            avoid.cycle(now)
            await asyncio.sleep(0)
            now += 0.5
        told = {sysid for sysid, _, _ in hub.commands}
        assert {1, 2} <= told, timeline.events
        assert 4 in told and 3 not in told
        # they part: far apart and opening, until the advisories end
        hub.commands.clear()
        for k in range(40):
            place(now, 1, -500.0 - 10 * k, 0.0, 40.0, -10.0, 0.0)
            place(now, 2, 500.0 + 10 * k, 0.0, 40.0, 10.0, 0.0)
            place(now, 3, 300.0 - 10 * k, 0.0, 40.0, -10.0, 0.0)
            place(now, 4, 1700.0 + 10 * k, 0.0, 40.0, 10.0, 0.0)
            avoid.cycle(now)
            await asyncio.sleep(0)
            now += 0.5
        await asyncio.sleep(0)
        return hub, timeline

    hub, timeline = asyncio.run(scenario())
    cleared = {e.subject: e.text for e in timeline.events if e.text.startswith("clear of conflict")}
    assert cleared["ac1"] == cleared["ac2"] == "clear of conflict: landing again"
    assert cleared["ac4"].startswith("clear of conflict: back to 60 m")
    # the landings ordered again: ArduCopter's LAND mode, ArduPlane's DO_LAND_START
    assert (1, mav.MAV_CMD_DO_SET_MODE) in {(s, c) for s, c, _ in hub.commands}
    assert any(s == 1 and c == mav.MAV_CMD_DO_SET_MODE and p[1] == 9 for s, c, p in hub.commands)
    assert (2, mav.MAV_CMD_DO_LAND_START) in {(s, c) for s, c, _ in hub.commands}
    assert all(s != 3 for s, _, _ in hub.commands)
