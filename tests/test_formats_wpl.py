"""`QGC WPL 110` files as written by the planner, read back by pymavlink's
`mavwp.MAVWPLoader.load` (what MAVProxy's `wp load` uses) and converted to
MISSION_ITEM_INT by MAVProxy's own `wp_to_mission_item_int`: the same items,
field by field, degE7 exact."""
from __future__ import annotations

import math
import os
import types

import pytest

os.environ.setdefault("MAVLINK20", "1")     # before mavutil loads its dialect
from pymavlink import mavwp  # noqa: E402

from planner.coverage import polygon_lanes
from planner.errors import MissionFileError  # noqa: E402
from planner.formats.wpl import HEADER, format_wpl, parse_wpl, text_frame
from planner.geo import GeoOrigin
from planner.link.wire import MAV, MissionItem
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUPLANE
from planner.runtime.missions import MissionBuilder

from .support import ROOT, need

need("MAVProxy.modules.lib.mission_item_protocol")
HOME = (43.46223, 1.27289, 185.0)


def survey_items() -> list[MissionItem]:
    """A real planned mission: the paper's S1-S2 lanes for red, ArduPlane layout."""
    m = load_mission(ROOT / "missions" / "paper.xml")
    builder = MissionBuilder(m, GeoOrigin(m.home.lat, m.home.lon, m.home.alt))
    task = m.surveys[0]
    lanes = polygon_lanes(m.zone(task), task.spacing, 32.0, turn_radius=32.0)
    return list(builder.survey(m.aircraft[0], ARDUPLANE, lanes, 0, 80.0).items)


def awkward_items() -> list[MissionItem]:
    """Both hemispheres, values whose 7-decimal text truncates wrongly, NaN
    yaw, fractional altitudes and params, autocontinue 0, a non-INT frame."""
    items = [MissionItem(MAV.MAV_CMD_NAV_WAYPOINT)]
    for k, (lat, lon) in enumerate([(-33.8688197, 151.2092955), (64.1265206, -21.8174393),
                                    (-0.0000001, -0.0000003), (43.4644758, 1.2710335),
                                    (89.9999999, -179.9999999)]):
        items.append(MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, param1=0.1 * k, param2=2.5,
                                 param4=math.nan, x=round(lat * 1e7), y=round(lon * 1e7),
                                 z=80.123456 + k, autocontinue=k % 2))
    items.append(MissionItem(MAV.MAV_CMD_NAV_LOITER_UNLIM, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                             param3=-60.0, x=434644758, y=12710335, z=100.0))
    items.append(MissionItem(MAV.MAV_CMD_DO_CHANGE_SPEED, frame=MAV.MAV_FRAME_MISSION,
                             param1=0, param2=17.5, param3=-1))
    return items


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _mavproxy_int(wp):
    """MAVProxy's own MISSION_ITEM -> MISSION_ITEM_INT conversion (wp load)."""
    from MAVProxy.modules.lib.mission_item_protocol import MissionItemProtocolModule as M
    stub = types.SimpleNamespace()
    stub.has_location = lambda cmd: M.has_location(stub, cmd)
    return M.wp_to_mission_item_int(stub, wp)


@pytest.mark.parametrize("items", [survey_items(), awkward_items()], ids=["survey", "awkward"])
def test_mavwp_and_mavproxy_read_back_every_field(tmp_path, items):
    path = tmp_path / "m.waypoints"
    path.write_text(format_wpl(items, HOME))
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    assert all(len(ln.split("\t")) == 12 for ln in lines[1:])     # tab-separated, 12 fields
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(items)
    for seq, it in enumerate(items):
        wp = loader.wp(seq)
        assert wp.seq == seq
        if seq == 0:     # home as ArduPilot holds it: GLOBAL frame, AMSL altitude, current
            assert (wp.frame, wp.current, wp.command) == (MAV.MAV_FRAME_GLOBAL, 1, MAV.MAV_CMD_NAV_WAYPOINT)
            assert (round(wp.x * 1e7), round(wp.y * 1e7), wp.z) == (round(HOME[0] * 1e7), round(HOME[1] * 1e7), HOME[2])
            continue
        assert (wp.frame, wp.command, wp.current, wp.autocontinue) == (
            text_frame(it.frame), it.command, 0, it.autocontinue)
        for got, want in zip((wp.param1, wp.param2, wp.param3, wp.param4, wp.z),
                             (it.param1, it.param2, it.param3, it.param4, it.z)):
            assert _same(got, want), (seq, got, want)
        wire = _mavproxy_int(wp)            # what MAVProxy sends: int(x * 1e7), truncating
        assert (wire.x, wire.y) == (it.x, it.y), seq
        assert (round(wp.x * 1e7), round(wp.y * 1e7)) == (it.x, it.y)


def test_our_reader_gives_the_items_back(tmp_path):
    items = awkward_items()
    back = parse_wpl(format_wpl(items), "m.waypoints")
    assert len(back) == len(items)
    for it, w in zip(items, back):
        got = w.to_mission_item()
        assert (got.command, text_frame(got.frame), got.x, got.y, got.autocontinue) == (
            it.command, text_frame(it.frame), it.x, it.y, it.autocontinue)
        assert all(_same(a, b) for a, b in zip(
            (got.param1, got.param2, got.param3, got.param4, got.z),
            (it.param1, it.param2, it.param3, it.param4, it.z)))


def test_seven_decimals_would_not_survive_mavproxy():
    """Why the writer does not simply print 7 decimals: MAVProxy's truncation
    loses a degE7 on some of them (this test fails if that stops being true,
    and then the quarter step can go)."""
    loss = sum(int(float(f"{n / 1e7:.7f}") * 1e7) != n for n in range(434622300, 434623300))
    assert loss > 0


def test_bad_lines_are_reported_with_their_line_number():
    text = f"{HEADER}\n0\t1\t0\t16\t0\t0\t0\t0\t43.4\t1.2\t185\t1\n1\t0\t3\t16\t0\t0\t0\n2\t0\t3\t16\t0\t0\t0\t0\tx\t1.2\t80\t1\n"
    with pytest.raises(MissionFileError) as exc:
        parse_wpl(text, "m.waypoints")
    msg = str(exc.value)
    assert "m.waypoints:3: expected 12 fields, found 7" in msg
    assert "m.waypoints:4: bad number" in msg
    with pytest.raises(MissionFileError, match=r"m.txt:1: not a waypoint file"):
        parse_wpl("hello\n", "m.txt")
