"""The operator's `add`: a waypoint or task joins the running mission only
if the whole mission, with it, passes the file's own checks."""
from __future__ import annotations

import pytest

from planner.mission.amend import AmendError, amend, parse_add_command
from planner.mission.model import InspectTask, SurveyTask
from planner.mission.xmlio import parse_mission

from .support import ROOT

FILE = ROOT / "missions" / "two-planes.xml"
MIXED = ROOT / "missions" / "mixed.xml"


def _add(document: bytes, text: str, source: str = str(FILE)):
    return amend(document, source, parse_add_command(text))


def test_a_waypoint_then_a_survey_on_it_are_added():
    doc = FILE.read_bytes()
    doc, mission = _add(doc, "waypoint Z3 x=300 y=500 alt=80")
    assert mission.waypoint("Z3").x == 300 and mission.waypoint("Z3").y == 500
    doc, mission = _add(doc, "survey east corner1=Z2 corner2=Z3 spacing=60 priority=3 aircraft_type=fixedwing")
    east = next(t for t in mission.tasks if t.name == "east")
    assert isinstance(east, SurveyTask) and east.priority == 3 and east.spacing == 60
    assert [t.name for t in mission.tasks] == ["zone", "east"]
    # the amended document is a mission file in its own right
    assert parse_mission(doc, str(FILE)) == mission


def test_polygon_vertices_and_inspections_take_quoted_lists():
    doc = MIXED.read_bytes()
    _, mission = _add(doc, 'survey tri vertices="MT1 MT2 MT3" spacing=30 priority=1 aircraft_type=multirotor',
                      str(MIXED))
    assert next(t for t in mission.tasks if t.name == "tri").vertices == ("MT1", "MT2", "MT3")
    _, mission = _add(doc, "inspect mast2 point=MAST duration=20 priority=2 needs=zoom", str(MIXED))
    mast2 = next(t for t in mission.tasks if t.name == "mast2")
    assert isinstance(mast2, InspectTask) and mast2.needs == frozenset({"zoom"})


@pytest.mark.parametrize("text, reason", [
    ("survey zone corner1=Z1 corner2=Z2 spacing=80", "zone"),                 # name taken
    ("survey east corner1=Z1 corner2=NOWHERE spacing=80", "NOWHERE"),         # unknown waypoint
    ("survey east corner1=Z1 corner2=Z2", "spacing"),                         # no spacing
    ("survey east corner1=Z1 corner2=Z2 spacing=-5", "spacing"),
    ("survey east corner1=Z1 corner2=Z2 spacing=80 colour=red", "colour"),    # unknown attribute
    ("inspect pole point=Z1 duration=30 aircraft_type=multirotor", "multirotor"),  # nobody can
    ("waypoint W x=1 y=nan alt=80", "y"),
])
def test_a_bad_addition_is_refused_with_its_reason_and_changes_nothing(text, reason):
    doc = FILE.read_bytes()
    with pytest.raises(AmendError) as caught:
        _add(doc, text)
    message = str(caught.value)
    assert message.startswith(f"add {text.split()[0]} {text.split()[1]} refused:") and reason in message
    assert doc == FILE.read_bytes()


@pytest.mark.parametrize("text", ["", "task x", "survey", "survey east spacing", "survey east name=x",
                                  'survey east vertices="A B'])
def test_malformed_commands_get_the_usage_or_their_fault(text):
    with pytest.raises(AmendError) as caught:
        parse_add_command(text)
    assert str(caught.value)
