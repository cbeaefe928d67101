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
