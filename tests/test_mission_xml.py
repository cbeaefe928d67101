"""Mission XML: the paper's file loads as the paper describes, and every
broken file is refused with a located message (all problems at once)."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner import cli
from planner.errors import MavcoopError, MissionFileError, Problem
from planner.mission.model import (
    AircraftSpec,
    AircraftStatus,
    AircraftType,
    InspectTask,
    Objective,
    SurveyTask,
    TaskStatus,
    TcasSettings,
    can_do,
)
from planner.mission.xmlio import _hardened_parser, load_mission, parse_mission

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
BROKEN = DATA / "broken"
PAPER = REPO / "missions" / "paper.xml"
MIXED = REPO / "missions" / "mixed.xml"
POLYGON = REPO / "missions" / "polygon.xml"
MINIMAL = DATA / "minimal.xml"


def problems_of(path: Path | str) -> list[Problem]:
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    return info.value.problems


# --- the paper's mission -----------------------------------------------------

def test_paper_mission_contents():
    m = load_mission(PAPER)
    assert m.name == "paper"
    assert (m.home.lat, m.home.lon, m.home.alt) == (43.46223, 1.27289, 185.0)
    expected_wps = {
        "HOME": (0, 0, 0), "STDBY1": (0, 200, 80), "STDBY2": (150, 330, 80),
        "STDBY3": (0, -300, 80), "S1": (-320, 400, 80), "S2": (0, 800, 80),
        "S3": (320, 400, 80), "AF": (-400, 0, 40), "TD": (-100, 0, 0),
    }
    assert list(m.waypoints) == list(expected_wps)  # file order kept
    for name, xyz in expected_wps.items():
        wp = m.waypoint(name)
        assert (wp.x, wp.y, wp.alt) == xyz
        assert wp.line > 0
    assert [(a.name, a.sysid, a.standby, a.color) for a in m.aircraft] == [
        ("red", 1, "STDBY1", "red"), ("yellow", 2, "STDBY2", "yellow"), ("blue", 3, "STDBY3", "blue")]
    assert all(a.type is AircraftType.FIXED_WING and a.cruise_speed == 15.0 for a in m.aircraft)
    assert [(t.name, t.corner1, t.corner2, t.spacing, t.priority, t.altitude) for t in m.tasks] == [
        ("S1-S2", "S1", "S2", 80.0, 1.0, None), ("S2-S3", "S2", "S3", 80.0, 1.0, None)]
    assert all(t.aircraft_type is AircraftType.FIXED_WING for t in m.tasks)
    assert (m.landing_approach, m.landing_touchdown) == ("AF", "TD")
    assert (m.cruise_altitude, m.loiter_radius, m.launch_interval,
            m.heartbeat_timeout, m.priority_weight) == (80, 60, 10, 5, 60)
    assert m.tcas == TcasSettings(0.5, 10.0, 5.0, 10.0, 15.0, 1.5, 20.0, 150.0)
    assert m.source == str(PAPER)


def test_paper_red_and_yellow_wait_nearer_the_zones_than_blue():
    m = load_mission(PAPER)
    zone_centres = [(-160.0, 600.0), (160.0, 600.0)]  # S1-S2 and S2-S3 by hand

    def nearest(a):
        wp = m.waypoint(a.standby)
        return min(((wp.x - x) ** 2 + (wp.y - y) ** 2) ** 0.5 for x, y in zone_centres)

    red, yellow, blue = (nearest(m.aircraft_named(n)) for n in ("red", "yellow", "blue"))
    assert max(red, yellow) < blue


def test_lookups_and_immutability():
    m = load_mission(PAPER)
    assert m.aircraft_by_sysid(3).name == "blue"
    assert m.aircraft_by_sysid(200) is None
    assert m.aircraft_named("yellow").sysid == 2
    assert m.task_named("S2-S3").corner2 == "S3"
    with pytest.raises(KeyError):
        m.waypoint("NOPE")
    with pytest.raises(KeyError):
        m.aircraft_named("green")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        m.waypoints["X"] = m.waypoint("HOME")  # type: ignore[index]
    assert load_mission(PAPER) == m
    hash(m)


def test_statuses_are_the_papers():
    assert [s.value for s in AircraftStatus] == ["UNSTARTED", "WORKING", "ALIVE", "DEAD"]
    assert [s.value for s in TaskStatus] == ["UNALLOCATED", "ALLOCATED", "DONE", "FAILED"]
    assert AircraftType("fixedwing") is AircraftType.FIXED_WING
    assert AircraftType("multirotor") is AircraftType.MULTIROTOR


def test_minimal_defaults_and_colours():
    m = load_mission(MINIMAL)
    assert (m.cruise_altitude, m.loiter_radius, m.launch_interval,
            m.heartbeat_timeout, m.priority_weight) == (80, 60, 10, 5, 60)
    assert m.tcas == TcasSettings()
    assert (m.landing_approach, m.landing_touchdown) == (None, None)
    assert [a.color for a in m.aircraft] == ["red", "yellow"]
    renamed = MINIMAL.read_bytes().replace(b'name="yellow"', b'name="uav7"')
    m2 = parse_mission(renamed, "renamed.xml")
    colour = m2.aircraft_named("uav7").color
    assert colour.startswith("#") and len(colour) == 7


def test_every_tcas_threshold_is_read_from_the_file():
    tcas = ('<tcas period="0.25" tau_ta="12" tau_ra="6" dmod="20" alim="12" max_age="2" '
            'min_altitude="30" max_altitude="120" zthr="25" hmd="30" reversal_cycles="3" clear_cycles="4"/>')
    text = MINIMAL.read_text().replace("  <waypoints>", f"  {tcas}\n  <waypoints>", 1)
    m = parse_mission(text.encode(), "tcas.xml")
    assert m.tcas == TcasSettings(period=0.25, tau_ta=12.0, tau_ra=6.0, dmod=20.0, alim=12.0,
                                  max_age=2.0, min_altitude=30.0, max_altitude=120.0, zthr=25.0, hmd=30.0,
                                  reversal_cycles=3, clear_cycles=4)
    assert isinstance(m.tcas.reversal_cycles, int) and isinstance(m.tcas.clear_cycles, int)


def test_sections_in_any_order_and_optional_attributes():
    text = MINIMAL.read_text()
    head, rest = text.split("  <waypoints>", 1)
    wps, tail = rest.split("  </waypoints>\n", 1)
    fleet_start = tail.index("  <fleet>")
    # put the waypoints after the fleet
    reordered = head + tail[:fleet_start] + tail[fleet_start:].replace(
        "  </fleet>\n", "  </fleet>\n  <waypoints>" + wps + "  </waypoints>\n", 1)
    reordered = reordered.replace('aircraft_type="fixedwing"/>', 'aircraft_type="fixedwing" altitude="120"/>')
    m = parse_mission(reordered.encode(), "reordered.xml")
    assert m.tasks[0].altitude == 120.0
    assert len(m.waypoints) == 5


# --- the broken corpus ------------------------------------------------------
# file -> [(line, fragment of the message)], each one must be reported.
BROKEN_EXPECTED: dict[str, list[tuple[int, str]]] = {
    "malformed_mismatch.xml": [(10, "malformed XML: Opening and ending tag mismatch")],
    "malformed_attribute.xml": [(6, "malformed XML:")],
    "undefined_entity.xml": [(2, "malformed XML: Entity 'undefined' not defined")],
    "schema_missing_attribute.xml": [(12, "The attribute 'sysid' is required")],
    "schema_unknown_attribute.xml": [(12, "attribute 'cruise_sped' is not allowed")],
    "schema_sysid_range.xml": [(13, "maximum value allowed ('254')")],
    "schema_bad_type.xml": [(13, "'helicopter' is not an element of the set")],
    "schema_bad_number.xml": [(8, "'-320m' is not a valid value of the atomic type 'xs:double'")],
    "schema_wrong_root.xml": [(2, "Element 'plan'")],
    "schema_missing_fleet.xml": [(2, "Missing child element(s)")],
    "unknown_standby.xml": [(13, "standby waypoint 'STDBY9' is not declared (did you mean 'STDBY2'?)")],
    "unknown_corner.xml": [(16, "corner2 waypoint 'S4' is not declared")],
    "landing_unknown.xml": [(15, "approach waypoint 'AF' is not declared")],
    "duplicate_waypoint.xml": [(9, "duplicate waypoint name 'S1' (first declared at line 8)")],
    "duplicate_aircraft.xml": [(13, "duplicate aircraft name 'red' (first declared at line 12)")],
    "duplicate_sysid.xml": [(13, "duplicate sysid 1 (already used by aircraft 'red' at line 12)")],
    "duplicate_task.xml": [(17, "duplicate task name 'S1-S2' (first declared at line 16)")],
    "no_capable_aircraft.xml": [(16, "no aircraft in the fleet can do it (it needs a multirotor")],
    "nan_coordinate.xml": [(7, "waypoint 'STDBY2': y='NaN' is not a finite number")],
    "inf_speed.xml": [(12, "aircraft 'red': cruise_speed='INF' is not a finite number")],
    "zero_spacing.xml": [(16, "spacing=0 must be > 0")],
    "zero_max_aircraft.xml": [(16, "attribute 'max_aircraft': '0' is not a valid value")],
    "negative_speed.xml": [(13, "cruise_speed=-3 must be > 0")],
    "degenerate_rectangle.xml": [(16, "degenerate rectangle (320 m x 0 m)")],
    "bad_latitude.xml": [(3, "lat=143.5 must be within -90..90")],
    "tcas_order.xml": [(3, "tau_ra=8 must not exceed tau_ta=4")],
    "tcas_thresholds.xml": [(3, "zthr=10 must not be below alim=15"),
                            (3, "hmd=5 must be 0 (off) or not below dmod=10"),
                            (3, "reversal_cycles=2.5 must be a whole number >= 1"),
                            (3, "clear_cycles=0 must be a whole number >= 1")],
    "many_problems.xml": [
        (7, "'inf' is not a valid value of the atomic type 'xs:double'"),
        (12, "'fast' is not a valid value of the atomic type 'xs:double'"),
        (13, "standby waypoint 'STDBY3' is not declared"),
        (16, "spacing=-80 must be > 0"),
    ],
    "entity_bomb.xml": [(3, "DOCTYPE declarations are not allowed")],
    "external_entity.xml": [(2, "DOCTYPE declarations are not allowed")],
    "non_utf8.xml": [(3, "not UTF-8 text (byte 0xE9")],
    "latin1_declared.xml": [(1, "encoding 'ISO-8859-1'; mission files must be UTF-8")],
    "binary_junk.xml": [(1, "not UTF-8 text (byte 0x89")],
    "empty.xml": [(0, "file is empty")],
    "whitespace_only.xml": [(0, "file is empty")],
    # polygons, footprints, inspections, capabilities, objective, endurance
    "polygon_not_convex.xml": [(18, ("survey 'dart': the polygon is not convex "
                                    "(it turns the other way at vertex 'P4')"))],
    "polygon_two_vertices.xml": [(18, "survey 'line': a polygon needs at least 3 vertices, got 2")],
    "polygon_collinear.xml": [(18, "survey 'flat': vertex 'P4' is collinear with its neighbours")],
    "survey_corners_and_vertices.xml": [(18, ("give either corner1 and corner2 (a rectangle) "
                                             "or vertices (a convex polygon), not both"))],
    "survey_spacing_and_footprint.xml": [(18, ("survey 'both': give either spacing or a sensor "
                                              "footprint (hfov, side_overlap), not both"))],
    "survey_no_spacing.xml": [(18, ("survey 'neither': no lane spacing; set spacing (m) or a sensor "
                                   "footprint with hfov"))],
    "inspect_unknown_point.xml": [(18, "inspect 'look': point waypoint 'TOWER' is not declared")],
    "inspect_zero_duration.xml": [(18, "inspect 'look': duration=0 must be > 0 s")],
    "missing_capability.xml": [
        (18, ("survey 'S1-S2': no aircraft in the fleet can do it (it needs a fixedwing aircraft "
             "with camera; no fixedwing aircraft has camera)")),
        (19, ("inspect 'look': no aircraft in the fleet can do it (it needs a multirotor aircraft "
             "with lidar; no multirotor aircraft has lidar)")),
    ],
    "bad_reserve.xml": [(14, "aircraft 'red': endurance=0 must be > 0 s"),
                        (14, "aircraft 'red': reserve=1.5 must be a fraction of the battery in [0, 1)")],
    "objective_typo.xml": [(4, "'minmax' is not an element of the set {'minisum', 'minimax'}")],
    # hostile or damaged files: cut short, nested deep, numbers too big, things to fetch
    "truncated_mid_element.xml": [(12, "malformed XML: Couldn't find end of Start Tag aircraft")],
    "truncated_unclosed.xml": [(11, "malformed XML: Premature end of data in tag mission")],
    "truncated_utf8.xml": [(4, "not UTF-8 text (byte 0xC3")],
    "deeply_nested.xml": [(259, "malformed XML: Excessive depth in document: 256")],
    "huge_number.xml": [(8, "waypoint 'S1': x='1e400' is not a finite number")],
    "huge_integer.xml": [(13, "'99999999999999999999999999' is not a valid value")],
    "dtd_network.xml": [(2, "DOCTYPE declarations are not allowed")],
    "parameter_entity.xml": [(2, "DOCTYPE declarations are not allowed")],
    "xinclude.xml": [(11, "Element '{http://www.w3.org/2001/XInclude}include': This element is not expected")],
    "utf16.xml": [(1, "not UTF-8 text (byte 0xFF at offset 0)")],
}


def test_every_broken_file_has_an_expectation():
    assert sorted(os.listdir(BROKEN)) == sorted(BROKEN_EXPECTED)


@pytest.mark.parametrize("name", sorted(BROKEN_EXPECTED))
def test_broken_file_is_refused_with_located_messages(name):
    path = BROKEN / name
    rendered = [str(p) for p in problems_of(path)]
    for line, fragment in BROKEN_EXPECTED[name]:
        prefix = f"{path}:{line}: "
        assert any(r.startswith(prefix) and fragment in r for r in rendered), (prefix, fragment, rendered)
    # every problem is located in this file, and sorted by line
    assert all(r.startswith(f"{path}:") for r in rendered)
    lines = [p.line for p in problems_of(path)]
    assert lines == sorted(lines)


def test_many_problems_are_reported_in_one_pass():
    assert len(problems_of(BROKEN / "many_problems.xml")) == 4


def test_facet_errors_are_not_said_twice():
    rendered = [str(p) for p in problems_of(BROKEN / "schema_sysid_range.xml")]
    assert len(rendered) == 1, rendered


def test_entity_bomb_is_refused_fast():
    start = time.perf_counter()
    problems_of(BROKEN / "entity_bomb.xml")
    assert time.perf_counter() - start < 2.0


def test_external_entity_is_never_read(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-MARKER")
    doc = tmp_path / "xxe.xml"
    doc.write_text(
        '<?xml version="1.0"?>\n'
        f'<!DOCTYPE mission [ <!ENTITY s SYSTEM "{secret.as_uri()}"> ]>\n'
        '<mission name="x"><waypoints>&s;</waypoints></mission>\n')
    problems = problems_of(doc)
    assert "TOP-SECRET-MARKER" not in "\n".join(map(str, problems))
    assert str(problems[0]).startswith(f"{doc}:2: DOCTYPE declarations are not allowed")
    # defence in depth: even past the DOCTYPE check, the parser itself
    # leaves the entity unexpanded.
    from lxml import etree
    root = etree.fromstring(doc.read_bytes(), _hardened_parser())
    assert b"TOP-SECRET-MARKER" not in etree.tostring(root)


def test_missing_file_and_directory(tmp_path):
    missing = tmp_path / "nope.xml"
    [p] = problems_of(missing)
    assert str(p).startswith(f"{missing}:0: cannot read: ")
    [p] = problems_of(tmp_path)
    assert str(p) == f"{tmp_path}:0: cannot read: is a directory"


def test_problem_and_error_rendering():
    p = Problem("a.xml", 7, "bad thing")
    assert str(p) == "a.xml:7: bad thing"
    err = MissionFileError([p, Problem("a.xml", 9, "worse")])
    assert str(err) == "a.xml:7: bad thing\na.xml:9: worse"
    assert isinstance(err, MavcoopError)


# --- the command line ------------------------------------------------------

def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "planner", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=60)


def test_cli_validate_ok():
    r = run_cli("validate", "missions/paper.xml")
    assert r.returncode == 0, r.stderr
    assert r.stdout == "missions/paper.xml: mission 'paper': 3 aircraft, 2 tasks, 9 waypoints: OK\n"
    assert r.stderr == ""


@pytest.mark.parametrize("path,summary", [
    ("missions/mixed.xml", "mission 'mixed': 4 aircraft, 6 tasks, 20 waypoints: OK"),
    ("missions/polygon.xml", "mission 'polygon': 2 aircraft, 1 task, 10 waypoints: OK"),
])
def test_cli_validate_new_missions(path, summary):
    r = run_cli("validate", path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"{path}: {summary}\n"
    assert r.stderr == ""


@pytest.mark.parametrize("name", ["many_problems.xml", "entity_bomb.xml", "non_utf8.xml",
                                  "empty.xml", "malformed_mismatch.xml", "binary_junk.xml"])
def test_cli_validate_broken(name):
    rel = f"tests/data/broken/{name}"
    r = run_cli("validate", rel)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stdout == ""
    for line, fragment in BROKEN_EXPECTED[name]:
        assert any(l.startswith(f"{rel}:{line}: ") and fragment in l
                   for l in r.stderr.splitlines()), r.stderr


def test_cli_refuses_the_whole_corpus_in_one_run():
    """Every broken file through the real command line: exit 2, no traceback,
    every stderr line FILE:LINE: message, every file reported."""
    rels = [f"tests/data/broken/{name}" for name in sorted(BROKEN_EXPECTED)]
    r = run_cli("validate", *rels)
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    located = re.compile(r"^(tests/data/broken/[a-z0-9_]+\.xml):(\d+): \S")
    seen = set()
    for line in r.stderr.splitlines():
        m = located.match(line)
        assert m, line
        seen.add(m.group(1))
    assert seen == set(rels)


def test_cli_bad_invocations_exit_2_without_traceback(tmp_path):
    for args in ([], ["frobnicate"], ["validate"], ["validate", str(tmp_path / "missing.xml")],
                 ["validate", str(tmp_path)]):
        r = run_cli(*args)
        assert r.returncode == 2, args
        assert "Traceback" not in r.stderr, args


def test_cli_reports_every_file():
    r = run_cli("validate", "missions/paper.xml", "tests/data/broken/empty.xml")
    assert r.returncode == 2
    assert "missions/paper.xml: mission 'paper'" in r.stdout
    assert "tests/data/broken/empty.xml:0: file is empty" in r.stderr


def test_main_turns_any_mavcoop_error_into_exit_2(monkeypatch, capsys):
    def add_boom(subparsers):
        p = subparsers.add_parser("boom")
        p.set_defaults(handler=lambda args: (_ for _ in ()).throw(MavcoopError("it broke")))

    monkeypatch.setattr(cli, "SUBCOMMANDS", [*cli.SUBCOMMANDS, add_boom])
    assert cli.main(["boom"]) == 2
    assert "it broke" in capsys.readouterr().err
    assert cli.main(["--help"]) == 0
    assert cli.main(["validate", str(PAPER)]) == 0


# --- polygons, footprints, inspections, capabilities, objective, endurance ----

def test_old_missions_get_the_new_defaults():
    m = load_mission(PAPER)
    assert m.objective is Objective.MINISUM and m.objective == "minisum"
    for a in m.aircraft:
        assert (a.capabilities, a.endurance, a.reserve) == (frozenset(), 1500.0, 0.2)
        assert a.all_capabilities == {"fixedwing"}
    for t in m.tasks:
        assert isinstance(t, SurveyTask) and not t.is_polygon
        assert (t.vertices, t.hfov, t.side_overlap, t.needs) == ((), None, None, frozenset())
        assert m.can_do(m.aircraft[0], t)
    assert m.surveys == m.tasks and m.inspections == ()
    assert m.zone(m.task_named("S1-S2")) == ((-320, 400), (0, 400), (0, 800), (-320, 800))
    assert m.task_point(m.task_named("S1-S2")) == (-160, 600)


def test_old_constructors_still_work():
    t = SurveyTask("z", "A", "B", 80.0, 1.0, AircraftType.FIXED_WING, None, 3)
    assert (t.vertices, t.needs, t.zone_waypoints) == ((), frozenset(), ("A", "B"))
    a = AircraftSpec("red", 1, AircraftType.MULTIROTOR, "SB", 8.0, "red", 2)
    assert a.full_endurance == 1200.0 and a.reserve == 0.2
    assert a.all_capabilities == {"multirotor", "hover"}
    assert a.usable_time() == pytest.approx(1200 * 0.8)
    assert a.usable_time(0.5) == pytest.approx(1200 * 0.3)
    assert a.usable_time(0.1) == 0.0
    i = InspectTask("look", "P", 30.0, 1.0)
    assert i.aircraft_type is AircraftType.MULTIROTOR and can_do(a, i)


def test_mixed_mission_contents():
    m = load_mission(MIXED)
    assert m.objective is Objective.MINIMAX
    fleet = {a.name: a for a in m.aircraft}
    assert fleet["red"].endurance == 1800.0 and fleet["blue"].endurance == 1500.0
    assert fleet["green"].endurance == 1200.0 and fleet["green"].reserve == 0.25
    assert fleet["orange"].capabilities == {"camera", "zoom"}
    assert fleet["orange"].all_capabilities == {"camera", "zoom", "hover", "multirotor"}
    assert [type(t).__name__ for t in m.tasks] == [
        "SurveyTask", "SurveyTask", "SurveyTask", "SurveyTask", "InspectTask", "InspectTask"]
    assert [t.name for t in m.surveys] == ["fields", "forest", "yard", "roof"]
    forest = m.task_named("forest")
    assert forest.vertices == ("FP1", "FP2", "FP3", "FP4") and (forest.corner1, forest.corner2) == ("", "")
    # 2 * 100 m * tan(30 deg) * (1 - 0.6)
    assert forest.spacing == pytest.approx(200 * math.tan(math.radians(30)) * 0.4)
    assert (forest.hfov, forest.side_overlap, forest.needs) == (60.0, 0.6, {"camera"})
    assert m.zone(forest) == ((180, 280), (520, 320), (540, 560), (260, 620))
    roof = m.task_named("roof")
    assert roof.spacing == pytest.approx(60 * math.tan(math.radians(35)) * 0.3)
    mast = m.task_named("mast")
    assert mast == InspectTask("mast", "MAST", 30.0, 3.0, AircraftType.MULTIROTOR,
                               frozenset({"hover", "zoom"}), None, mast.line)
    assert m.task_point(mast) == (350, -150)
    able = {t.name: sorted(a.name for a in m.aircraft if m.can_do(a, t)) for t in m.tasks}
    assert able == {"fields": ["blue", "red"], "forest": ["blue", "red"],
                    "yard": ["green", "orange"], "roof": ["green", "orange"],
                    "mast": ["orange"], "bridge": ["green", "orange"]}
    # the layout stays within ~800 m of home, standby points apart
    assert all(math.hypot(w.x, w.y) <= 800 for w in m.waypoints.values())
    sb = [m.waypoint(a.standby) for a in m.aircraft]
    assert min(math.dist(p.xy, q.xy) for p in sb for q in sb if p is not q) >= 2 * 60 * 0.99
    hash(m)


def test_polygon_mission_contents():
    m = load_mission(POLYGON)
    [t] = m.tasks
    assert t.is_polygon and t.vertices == ("P1", "P2", "P3", "P4", "P5") and t.spacing == 60.0
    assert len(m.aircraft) == 2 and all(a.type is AircraftType.FIXED_WING for a in m.aircraft)


def _one_task(task: str, extra_waypoints: str = "", fleet_extra: str = "") -> bytes:
    text = MINIMAL.read_text()
    text = text.replace('  </waypoints>', extra_waypoints + '  </waypoints>')
    text = text.replace('  </fleet>', fleet_extra + '  </fleet>')
    start = text.index("    <survey")
    end = text.index("  </tasks>")
    return (text[:start] + task + "\n" + text[end:]).encode()


def test_footprint_defaults_to_qgc_overlap_and_cruise_altitude():
    m = parse_mission(_one_task(
        '    <survey name="z" corner1="S1" corner2="S2" hfov="90" priority="1" aircraft_type="fixedwing"/>'))
    [t] = m.tasks
    assert t.side_overlap == 0.7 and t.spacing == pytest.approx(2 * 80 * 0.3)


def test_clockwise_polygon_is_accepted():
    wps = '    <waypoint name="P3" x="0" y="300" alt="80"/>\n'
    m = parse_mission(_one_task(
        '    <survey name="tri" vertices="S1 S2 P3" spacing="50" priority="1" aircraft_type="fixedwing"/>',
        wps))
    assert m.tasks[0].vertices == ("S1", "S2", "P3")
    assert m.zone(m.tasks[0]) == ((-320, 300), (0, 700), (0, 300))


def test_capability_needs_may_name_the_type_and_inspect_defaults():
    m = parse_mission(_one_task(
        '    <inspect name="look" point="S1" duration="12.5" priority="2" aircraft_type="fixedwing" '
        'needs="fixedwing camera"/>',
        fleet_extra='    <aircraft name="cam" sysid="9" type="fixedwing" standby="STDBY1" '
                    'cruise_speed="18" capabilities="camera"/>\n'))
    [t] = m.tasks
    assert isinstance(t, InspectTask) and t.duration == 12.5 and t.altitude is None
    assert [a.name for a in m.aircraft if m.can_do(a, t)] == ["cam"]


def test_new_problems_are_reported_together():
    text = _one_task(
        '    <survey name="a" vertices="S1 NOPE S2" spacing="10" priority="1" aircraft_type="fixedwing"/>\n'
        '    <survey name="b" corner1="S1" spacing="10" priority="1" aircraft_type="fixedwing"/>\n'
        '    <survey name="c" corner1="S1" corner2="S2" side_overlap="0.5" priority="1" '
        'aircraft_type="fixedwing"/>\n'
        '    <survey name="d" corner1="S1" corner2="S2" hfov="200" priority="1" aircraft_type="fixedwing"/>\n'
        '    <inspect name="e" point="S1" duration="5" priority="1"/>\n'
        '    <survey name="f" spacing="10" priority="1" aircraft_type="fixedwing"/>')
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, "t.xml")
    rendered = [str(p) for p in info.value.problems]
    assert any("survey 'a': vertex waypoint 'NOPE' is not declared" in r for r in rendered), rendered
    assert any("survey 'b': corner2 is missing" in r for r in rendered), rendered
    assert any("survey 'c': side_overlap needs hfov" in r for r in rendered), rendered
    assert any("survey 'd': hfov=200 must be in (0, 180) degrees" in r for r in rendered), rendered
    assert any("inspect 'e': no aircraft in the fleet can do it (it needs a multirotor" in r
               for r in rendered), rendered
    assert any("survey 'f': no zone given" in r for r in rendered), rendered
    assert len(rendered) == 6, rendered
