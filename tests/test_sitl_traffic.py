"""SITL side of the TCAS relay: vehicles parked where told (--place), and
ADSB_VEHICLE / COLLISION from a GCS kept without an answer, as ArduPilot's
AP_ADSB does (in process, no sockets)."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.cli import parse_args
from sitl.fleet import Fleet

from .sitl_sim import GEO, Sim


def test_vehicles_are_parked_where_placed_facing_their_heading():
    fleet = Fleet(GEO, ["fixedwing", "multirotor", "fixedwing"],
                  places=[(100.0, -50.0, math.radians(90)), (-20.0, 30.0, math.radians(180))])
    a, b, c = fleet.vehicles
    assert (a.ap.kin.x, a.ap.kin.y, a.ap.home_x, a.ap.home_y) == (100.0, -50.0, 100.0, -50.0)
    assert math.isclose(fleet.fw.heading[0], math.pi / 2) and math.isclose(a.ap.kin.heading, math.pi / 2)
    assert (b.ap.kin.x, b.ap.kin.y) == (-20.0, 30.0) and math.isclose(fleet.mr.yaw[0], math.pi)
    assert (c.ap.kin.x, c.ap.kin.y) == (10.0, 0.0)   # unplaced: the row, 5 m apart


def test_place_on_the_command_line_and_its_errors(capsys):
    ns = parse_args(["--vehicle", "plane", "--place=-300.5,20,270"])
    assert ns.places == [(-300.5, 20.0, math.radians(270))]
    for bad, why in ((["--place=1,2"], "X,Y,HEADING"), (["--place=1,2,3", "--place=4,5,6"], "2 --place for 1")):
        with pytest.raises(SystemExit) as exit_:
            parse_args(["--vehicle", "plane", *bad])
        assert exit_.value.code == 2 and why in capsys.readouterr().err


def test_traffic_and_collision_reports_are_kept_silently():
    s = Sim(["fixedwing"])
    adsb = mav.MAVLink_adsb_vehicle_message(0xAC0002, 434622300, 12728900, 1, 250000, 9000, 1500, -100,
                                            b"MAVC002", 14, 0, 0x1FF, 0)
    assert s.send(adsb) == [] and s.send(adsb) == []
    coll = mav.MAVLink_collision_message(1, 2, 2, 2, 3.0, 1.0, 2.0)
    assert s.send(coll) == []
    v = s.v()
    assert v.heard == {"ADSB_VEHICLE": 2, "COLLISION": 1}
    assert v.traffic[0xAC0002][1].altitude == 250000 and v.collisions[2][1].threat_level == 2
    assert v.traffic_heard() == ("adsb_vehicle=2 icao=0xac0002 collision=1 collision_ids=2 worst_threat=2")
    assert Sim(["multirotor"]).v().traffic_heard() == ""
