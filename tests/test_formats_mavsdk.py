"""The .plan files the planner writes, read by MAVSDK's own importer
(`MissionRaw.import_qgroundcontrol_mission`, MAVSDK 4.x). The importer is a
plugin method of a connected system (it needs the autopilot type: for
ArduPilot it puts plannedHomePosition back at seq 0), so a `python -m sitl`
vehicle is its system; the imported mission is then uploaded to that
vehicle and downloaded again, so it is not only parsed but accepted."""
from __future__ import annotations

import json

import pytest

from planner.coverage import polygon_lanes, turn_radius
from planner.formats.export import aircraft_plan, mission_overview
from planner.formats.qgcplan import dumps
from planner.formats.wpl import text_frame
from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUPLANE
from planner.runtime.missions import MissionBuilder

from .support import ROOT, need

need("mavsdk")
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402

from .test_interop_mavsdk import connect, run, start_sitl  # noqa: E402

MAV_FRAME_GLOBAL_INT = 5


def _survey_mission():
    m = load_mission(ROOT / "missions" / "paper.xml")
    task = m.surveys[0]
    r = turn_radius(15.0, 35.0)
    lanes = polygon_lanes(m.zone(task), task.spacing, r, turn_radius=r)
    plan = MissionBuilder(m, GeoOrigin(m.home.lat, m.home.lon, m.home.alt)).survey(
        m.aircraft[0], ARDUPLANE, lanes, 1, 80.0)
    return m, task, plan


def test_mavsdk_imports_a_survey_plan_and_the_vehicle_accepts_it(processes, tmp_path):
    m, task, plan = _survey_mission()
    items = list(plan.items)
    doc = aircraft_plan(m, m.aircraft[0], items, home_at_seq0=True, task=task,
                        lane_end_seqs=plan.lane_end_seq, altitude=80.0)
    path = tmp_path / "red.plan"
    path.write_text(dumps(doc))
    [survey] = [i for i in doc["mission"]["items"] if i["type"] == "ComplexItem"]
    lane_items = survey["TransectStyleComplexItem"]["Items"]
    assert len(lane_items) == 2 * (len(plan.lane_end_seq))      # start and end of each lane flown
    port = start_sitl(processes, "fixedwing")

    async def body():
        sdk, drone = await connect(port)
        try:
            mr = MissionRawAsync(drone)
            data = await mr.import_qgroundcontrol_mission(str(path))
            got = data.mission_items
            assert len(got) == len(items)
            home = got[0]
            assert (home.seq, home.command, home.frame) == (0, 16, MAV_FRAME_GLOBAL_INT)
            assert (home.x, home.y) == (round(m.home.lat * 1e7), round(m.home.lon * 1e7))
            assert home.z == pytest.approx(m.home.alt)
            for seq, (g, w) in enumerate(zip(got[1:], items[1:]), start=1):
                assert (g.seq, g.command, g.frame, g.x, g.y, g.autocontinue) == (
                    seq, w.command, text_frame(w.frame), w.x, w.y, w.autocontinue), seq
                assert g.z == pytest.approx(w.z, abs=1e-4)
                assert [g.param1, g.param2, g.param3, g.param4] == pytest.approx(
                    [w.param1, w.param2, w.param3, w.param4])
            await mr.upload_mission(got)
            down = await mr.download_mission()
            assert [(d.command, d.x, d.y) for d in down[1:]] == [(g.command, g.x, g.y) for g in got[1:]]
        finally:
            sdk.destroy()

    run(body(), 60)


def test_mavsdk_imports_the_mission_overview_with_fence_and_rally(processes, tmp_path):
    """`planner export`'s whole-mission plan (converted from a QGC plan with
    a geofence and rally points) imports with every fence vertex and rally point."""
    from planner.cli import main
    xml = tmp_path / "field.xml"
    assert main(["convert", str(ROOT / "tests/data/formats/field.plan"), str(xml),
                 "--aircraft", "red:1:fixedwing"]) == 0
    m = load_mission(xml)
    doc = mission_overview(m)
    path = tmp_path / "field.plan"
    path.write_text(dumps(doc))
    simple = sum(1 for i in doc["mission"]["items"] if i["type"] == "SimpleItem")
    expanded = sum(len(i["TransectStyleComplexItem"]["Items"])
                   for i in doc["mission"]["items"] if i["type"] == "ComplexItem")
    fence_vertices = sum(len(p["polygon"]) for p in doc["geoFence"]["polygons"]) + len(doc["geoFence"]["circles"])
    port = start_sitl(processes, "fixedwing")

    async def body():
        sdk, drone = await connect(port)
        try:
            data = await MissionRawAsync(drone).import_qgroundcontrol_mission(str(path))
            assert len(data.mission_items) == 1 + simple + expanded       # + home at seq 0
            assert len(data.geofence_items) == fence_vertices
            assert len(data.rally_items) == len(m.rally)
            rally = json.loads(path.read_text())["rallyPoints"]["points"]
            assert [(r.x, r.y) for r in data.rally_items] == [(round(a * 1e7), round(b * 1e7)) for a, b, _ in rally]
        finally:
            sdk.destroy()

    run(body(), 60)
