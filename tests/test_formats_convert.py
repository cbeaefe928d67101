"""`python -m planner convert`: QGroundControl .plan, KML and GeoJSON into a
mission XML that `validate` accepts, and back out as a .plan (round trip).
Bad input: FILE:LINE or FILE: json.path, exit 2, no traceback, OUT untouched."""
from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys

import pytest

from planner.cli import main
from planner.coverage import polygon_lanes, turn_radius
from planner.formats.export import mission_overview
from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission

from .support import ROOT

DATA = ROOT / "tests" / "data" / "formats"
PLAN = DATA / "field.plan"
DEG = 1.5e-7     # what 1 mm of local metres (the XML's precision) is worth in degrees, and more


def convert(*args: str) -> subprocess.CompletedProcess:
    """The command line, in-process (an uncaught exception fails the test)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), contextlib.chdir(ROOT):
        rc = main(["convert", *args])
    return subprocess.CompletedProcess(args, rc, out.getvalue(), err.getvalue())


def global_of(mission, name):
    o = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    wp = mission.waypoint(name)
    return o.to_global(wp.x, wp.y)


@pytest.fixture(scope="module")
def plan_json():
    return json.loads(PLAN.read_text())


@pytest.fixture(scope="module")
def converted(tmp_path_factory, plan_json):
    out = tmp_path_factory.mktemp("conv") / "field.xml"
    r = convert(str(PLAN), str(out), "--aircraft", "red:1:fixedwing", "--aircraft", "blue:2:fixedwing:14")
    assert r.returncode == 0, r.stderr
    return out, load_mission(out)


def test_converted_plan_validates(converted):
    out, _ = converted
    r = subprocess.run([sys.executable, "-m", "planner", "validate", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "OK" in r.stdout


def test_plan_home_survey_waypoints_fence_and_rally_are_kept(converted, plan_json):
    _, m = converted
    pm = plan_json["mission"]
    assert (m.home.lat, m.home.lon, m.home.alt) == tuple(pm["plannedHomePosition"])
    survey_json = next(i for i in pm["items"] if i["type"] == "ComplexItem")
    [task] = m.surveys
    assert task.is_polygon
    got = [global_of(m, v) for v in task.vertices]
    assert len(got) == len(survey_json["polygon"])
    for (lat, lon), (elat, elon) in zip(got, survey_json["polygon"]):
        assert lat == pytest.approx(elat, abs=DEG) and lon == pytest.approx(elon, abs=DEG)
    calc = survey_json["TransectStyleComplexItem"]["CameraCalc"]
    assert task.spacing == calc["AdjustedFootprintSide"]
    assert task.altitude == calc["DistanceToSurface"]
    # positioned SimpleItems (takeoff, waypoint) are waypoints; DO_CHANGE_SPEED and RTL are not
    positioned = [i for i in pm["items"] if i["type"] == "SimpleItem" and i["command"] in (16, 22)]
    wps = [n for n in m.waypoints if n.startswith("WP")]
    assert len(wps) == len(positioned) == 2
    for name, item in zip(wps, positioned):
        lat, lon = global_of(m, name)
        assert lat == pytest.approx(item["params"][4], abs=DEG)
        assert lon == pytest.approx(item["params"][5], abs=DEG)
        assert m.waypoint(name).alt == item["params"][6]
    fence = plan_json["geoFence"]
    [poly, circle] = m.geofence
    assert poly.inclusion is fence["polygons"][0]["inclusion"]
    assert [global_of(m, v) for v in poly.vertices] == [
        pytest.approx(tuple(p), abs=DEG) for p in fence["polygons"][0]["polygon"]]
    assert circle.radius == fence["circles"][0]["circle"]["radius"]
    assert circle.inclusion is fence["circles"][0]["inclusion"]
    assert global_of(m, circle.center) == pytest.approx(tuple(fence["circles"][0]["circle"]["center"]), abs=DEG)
    rally = plan_json["rallyPoints"]["points"]
    assert len(m.rally) == len(rally)
    for name, (lat, lon, alt) in zip(m.rally, rally):
        assert global_of(m, name) == pytest.approx((lat, lon), abs=DEG)
        assert m.waypoint(name).alt == alt
    # --aircraft: standby points are the rally points in order; speed from the plan or the option
    red, blue = m.aircraft
    assert (red.standby, blue.standby) == m.rally
    assert red.cruise_speed == pm["cruiseSpeed"] and blue.cruise_speed == 14
    assert task.aircraft_type.value == "fixedwing"     # vehicleType 1


def test_round_trip_plan_to_xml_to_plan(converted, plan_json, tmp_path):
    """The exported .plan holds the same zone, fence and rally as the one
    imported, and its survey carries expanded items inside the polygon."""
    out, m = converted
    assert main(["export", str(out), "--out", str(tmp_path)]) == 0
    back = json.loads((tmp_path / "field.plan").read_text())
    assert back["fileType"] == "Plan" and back["version"] == 1
    assert back["mission"]["version"] == 2 and back["geoFence"]["version"] == 2
    assert back["mission"]["plannedHomePosition"] == plan_json["mission"]["plannedHomePosition"]
    src_survey = next(i for i in plan_json["mission"]["items"] if i["type"] == "ComplexItem")
    [survey] = [i for i in back["mission"]["items"] if i["type"] == "ComplexItem"]
    assert (survey["complexItemType"], survey["version"]) == ("survey", 5)
    assert survey["polygon"] == [pytest.approx(p, abs=DEG) for p in src_survey["polygon"]]
    items = survey["TransectStyleComplexItem"]["Items"]
    assert len(items) >= 4 and all(i["type"] == "SimpleItem" and i["command"] == 16 for i in items)
    # the expanded items are the zone's lanes, start and end of each, at the survey altitude
    radius = turn_radius(max(a.cruise_speed for a in m.aircraft), 35.0)
    lanes = polygon_lanes(m.zone(m.surveys[0]), m.surveys[0].spacing, radius, turn_radius=radius)
    o = GeoOrigin(m.home.lat, m.home.lon, m.home.alt)
    want = [o.to_int(*p) for ln in lanes for p in (ln.start, ln.end)]
    assert [(round(i["params"][4] * 1e7), round(i["params"][5] * 1e7)) for i in items] == want
    assert all(i["params"][6] == 90 and i["frame"] == 3 for i in items)
    assert back["geoFence"]["polygons"][0]["polygon"] == [
        pytest.approx(p, abs=DEG) for p in plan_json["geoFence"]["polygons"][0]["polygon"]]
    assert back["geoFence"]["circles"][0]["circle"]["radius"] == 80
    assert back["geoFence"]["circles"][0]["inclusion"] is False
    assert back["rallyPoints"]["points"] == [pytest.approx(p, abs=DEG) for p in plan_json["rallyPoints"]["points"]]
    # and it converts again into the same mission
    again = tmp_path / "again.xml"
    r = convert(str(tmp_path / "field.plan"), str(again), "--aircraft", "red:1:fixedwing",
                "--aircraft", "blue:2:fixedwing:14")
    assert r.returncode == 0, r.stderr
    m2 = load_mission(again)
    assert [global_of(m2, v) for v in m2.surveys[0].vertices] == [
        pytest.approx(global_of(m, v), abs=DEG) for v in m.surveys[0].vertices]
    assert m2.surveys[0].spacing == m.surveys[0].spacing
    assert len(m2.geofence) == len(m.geofence) and len(m2.rally) == len(m.rally)


def test_kml_polygon_and_point_with_fleet_from_a_mission(tmp_path):
    out = tmp_path / "kml.xml"
    r = convert(str(DATA / "zones.kml"), str(out), "--fleet", "missions/paper.xml", "--spacing", "75")
    assert r.returncode == 0, r.stderr
    m, paper = load_mission(out), load_mission(ROOT / "missions" / "paper.xml")
    [task] = m.surveys
    assert task.name == "north_field" and task.spacing == 75
    # KML is lon,lat: the first vertex is 1.2690 E, 43.4660 N; the closing vertex is dropped
    corners = [global_of(m, v) for v in task.vertices]
    assert len(corners) == 4
    assert corners[0] == pytest.approx((43.4660, 1.2690), abs=DEG)
    mast = m.waypoint("mast")
    assert global_of(m, "mast") == pytest.approx((43.4640, 1.2745), abs=DEG) and mast.alt == 60
    # the fleet, its standby points on the same spot of ground, its landing and settings
    assert [(a.name, a.sysid, a.type) for a in m.aircraft] == [(a.name, a.sysid, a.type) for a in paper.aircraft]
    for a in paper.aircraft:
        assert global_of(m, a.standby) == pytest.approx(global_of(paper, a.standby), abs=DEG)
    assert (m.landing_approach, m.landing_touchdown) == (paper.landing_approach, paper.landing_touchdown)
    assert m.tcas == paper.tcas and m.priority_weight == paper.priority_weight


def test_geojson_polygon_is_lon_lat_and_spacing_from_properties(tmp_path):
    out = tmp_path / "g.xml"
    r = convert(str(DATA / "zones.geojson"), str(out), "--origin", "43.46223,1.27289,185",
                "--aircraft", "a:1:multirotor", "--aircraft", "b:2:multirotor:6")
    assert r.returncode == 0, r.stderr
    m = load_mission(out)
    [task] = m.surveys
    assert task.name == "east_strip" and task.spacing == 50
    assert task.aircraft_type.value == "multirotor"
    assert global_of(m, task.vertices[0]) == pytest.approx((43.4600, 1.2740), abs=DEG)
    assert global_of(m, "gate") == pytest.approx((43.4610, 1.2700), abs=DEG)
    # no rally points: standby points on a ring around home
    for a in m.aircraft:
        wp = m.waypoint(a.standby)
        assert math.hypot(wp.x, wp.y) == pytest.approx(250.0, abs=0.01)


def _bad(tmp_path, name: str, text: str, *extra: str) -> tuple[subprocess.CompletedProcess, object]:
    src = tmp_path / name
    src.write_text(text)
    out = tmp_path / "out.xml"
    out.write_text("previous content")
    r = convert(str(src), str(out), "--aircraft", "a:1:fixedwing", *extra)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    assert out.read_text() == "previous content"      # nothing half-written
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.xml")]
    return r, src


def test_json_syntax_error_names_the_line(tmp_path):
    r, src = _bad(tmp_path, "broken.plan", '{\n  "fileType": "Plan",\n  "version": 1,\n  oops\n}\n')
    assert f"{src}:4: JSON syntax" in r.stderr


def test_wrong_file_type_and_versions_name_the_json_path(tmp_path, plan_json):
    doc = json.loads(json.dumps(plan_json))
    doc["fileType"] = "Mission"
    doc["mission"]["version"] = 3
    r, src = _bad(tmp_path, "wrong.plan", json.dumps(doc))
    assert f'{src}: fileType: is "Mission", expected "Plan"' in r.stderr
    assert f"{src}: mission.version: is 3" in r.stderr


def test_bad_item_values_name_the_item(tmp_path, plan_json):
    doc = json.loads(json.dumps(plan_json))
    doc["mission"]["items"][1]["params"] = [0, 0, 0]
    doc["mission"]["items"][3]["polygon"][2] = [143.0, 1.27]
    r, src = _bad(tmp_path, "items.plan", json.dumps(doc))
    assert f"{src}: mission.items[1].params: expected 7 values" in r.stderr
    assert f"{src}: mission.items[3].polygon[2]: latitude 143.0" in r.stderr


def test_concave_survey_zone_is_refused_at_its_item(tmp_path, plan_json):
    doc = json.loads(json.dumps(plan_json))
    doc["mission"]["items"][3]["polygon"] = [[43.4690, 1.2670], [43.4690, 1.2770], [43.4672, 1.2720],
                                             [43.4650, 1.2770], [43.4650, 1.2665]]
    r, src = _bad(tmp_path, "concave.plan", json.dumps(doc))
    assert f"{src}: mission.items[3]: survey zone 'survey1':" in r.stderr
    assert "not convex" in r.stderr


def test_kml_bad_coordinates_name_the_line(tmp_path):
    text = (DATA / "zones.kml").read_text().replace("1.2760,43.4660,0", "43.4660;1.2760")
    r, src = _bad(tmp_path, "bad.kml", text)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "<coordinates>" in ln)
    assert f"{src}:{line}: <coordinates>: tuple 2 '43.4660;1.2760' is not lon,lat[,alt]" in r.stderr


def test_geojson_swapped_coordinates_and_holes_are_refused(tmp_path):
    doc = json.loads((DATA / "zones.geojson").read_text())
    ring = doc["features"][0]["geometry"]["coordinates"][0]
    doc["features"][0]["geometry"]["coordinates"] = [[[lat, lon] for lon, lat in ring]]
    r, src = _bad(tmp_path, "swapped.geojson", json.dumps(doc), "--origin", "43.46223,1.27289,185")
    assert f"{src}: features[0].geometry.coordinates: zone 'east strip' is " in r.stderr
    assert "latitude and longitude swapped?" in r.stderr
    doc = json.loads((DATA / "zones.geojson").read_text())
    doc["features"][0]["geometry"]["coordinates"].append(ring[:])
    r, src = _bad(tmp_path, "hole.geojson", json.dumps(doc), "--origin", "43.46223,1.27289,185")
    assert f"{src}: features[0].geometry.coordinates: a polygon with 1 hole(s)" in r.stderr


def test_options_errors_exit_2(tmp_path):
    out = tmp_path / "o.xml"
    for args, msg in [((str(PLAN), str(out)), "no fleet"),
                      ((str(PLAN), str(out), "--aircraft", "x:0:fixedwing"), "sysid '0' must be 1..254"),
                      ((str(PLAN), str(out), "--aircraft", "x:1:blimp"), "type 'blimp'"),
                      ((str(DATA / "zones.kml"), str(out), "--aircraft", "x:1:fixedwing"), "give --origin"),
                      ((str(PLAN), str(tmp_path / "o.txt"), "--aircraft", "x:1:fixedwing"), "must be a .xml")]:
        r = convert(*args)
        assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
        assert not out.exists()


def test_overview_of_an_existing_mission_keeps_its_waypoints():
    """export of a hand-written mission: standby and landing points are
    SimpleItems, each survey a ComplexItem, home the plannedHomePosition."""
    m = load_mission(ROOT / "missions" / "polygon.xml")
    doc = mission_overview(m)
    simple = [i for i in doc["mission"]["items"] if i["type"] == "SimpleItem"]
    names = [n for n in m.waypoints if n != "HOME" and n not in m.surveys[0].vertices]
    assert len(simple) == len(names)
    for name, item in zip(names, simple):
        assert tuple(item["params"][4:6]) == pytest.approx(global_of(m, name), abs=1e-7)
    jump_ids = [i["doJumpId"] for i in simple] + [
        s["doJumpId"] for i in doc["mission"]["items"] if i["type"] == "ComplexItem"
        for s in i["TransectStyleComplexItem"]["Items"]]
    assert sorted(jump_ids) == list(range(1, len(jump_ids) + 1))


def test_geofence_and_rally_references_are_checked_with_their_line():
    from planner.errors import MissionFileError
    from planner.mission.xmlio import parse_mission
    text = (ROOT / "missions" / "two-planes.xml").read_text().replace(
        "</mission>", """  <geofence>
    <polygon vertices="Z1 Z2 NOPE"/>
    <circle center="SB1" radius="-5" inclusion="false"/>
  </geofence>
  <rally points="SB2 GONE"/>
</mission>""")
    with pytest.raises(MissionFileError) as exc:
        parse_mission(text.encode(), "m.xml")
    lines = text.splitlines()
    at = {tag: next(i for i, ln in enumerate(lines, 1) if tag in ln) for tag in ("<polygon", "<circle", "<rally")}
    msg = str(exc.value)
    assert f"m.xml:{at['<polygon']}: <geofence> polygon: vertex waypoint 'NOPE' is not declared" in msg
    assert f"m.xml:{at['<circle']}: <circle>: radius=-5 must be > 0" in msg
    assert f"m.xml:{at['<rally']}: <rally>: point waypoint 'GONE' is not declared" in msg
    good = parse_mission(text.replace("NOPE", "AF").replace('"-5"', '"40"').replace(" GONE", "").encode(), "m.xml")
    assert [(z.vertices, z.center, z.radius, z.inclusion) for z in good.geofence] == [
        (("Z1", "Z2", "AF"), "", 0.0, True), ((), "SB1", 40.0, False)]
    assert good.rally == ("SB2",)


def test_waypoint_file_converts_home_and_waypoints(tmp_path):
    """A Mission Planner / MAVProxy waypoint file: home from line 0, the
    positioned items as waypoints (relative and AMSL altitudes), DO_ items dropped."""
    src = tmp_path / "route.waypoints"
    src.write_text("QGC WPL 110\n"
                   "0\t1\t0\t16\t0\t0\t0\t0\t43.46223\t1.27289\t185.0\t1\n"
                   "1\t0\t3\t22\t15\t0\t0\t0\t0\t0\t40\t1\n"
                   "2\t0\t3\t16\t0\t0\t0\t0\t43.4650\t1.2700\t80\t1\n"
                   "3\t0\t3\t178\t1\t16\t-1\t0\t0\t0\t0\t1\n"
                   "4\t0\t0\t16\t0\t0\t0\t0\t43.4660\t1.2760\t275.5\t1\n")
    out = tmp_path / "route.xml"
    r = convert(str(src), str(out), "--aircraft", "a:1:fixedwing")
    assert r.returncode == 0, r.stderr
    m = load_mission(out)
    assert (m.home.lat, m.home.lon, m.home.alt) == (43.46223, 1.27289, 185.0)
    assert [n for n in m.waypoints if n.startswith("WP")] == ["WP1", "WP2"]
    assert global_of(m, "WP1") == pytest.approx((43.4650, 1.2700), abs=DEG) and m.waypoint("WP1").alt == 80
    assert m.waypoint("WP2").alt == pytest.approx(90.5)
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t43.46\t1.27\t185\t1\n1\t0\t3\t16\t0\t0\n")
    r = convert(str(bad), str(out), "--aircraft", "a:1:fixedwing")
    assert r.returncode == 2 and f"{bad}:3: expected 12 fields, found 6" in r.stderr
