"""Amend a mission while it runs: the operator's `add` command.

A new waypoint or task goes through exactly the checks the mission file
went through (schema and meaning), by inserting it into the file's own XML
and parsing the whole document again. So a task added at run time can
reference the file's waypoints, is held to the same capability rules, and a
bad one changes nothing: the old mission stays as it was.
"""
from __future__ import annotations

import shlex
from dataclasses import dataclass

from lxml import etree

from ..errors import MavcoopError, MissionFileError
from .model import Mission
from .xmlio import _hardened_parser, parse_mission

# element kind -> the section of the mission file it belongs in
SECTIONS = {"waypoint": "waypoints", "survey": "tasks", "inspect": "tasks"}

USAGE = ("add waypoint NAME x=.. y=.. alt=.. | add survey NAME corner1=WP corner2=WP spacing=M "
         "[priority=P] [aircraft_type=T] | add survey NAME vertices=\"WP WP WP\" ... | "
         "add inspect NAME point=WP duration=S ...  (attributes as in the mission file)")


class AmendError(MavcoopError):
    """The operator's addition was refused; the mission is unchanged."""


@dataclass(frozen=True)
class Amendment:
    kind: str                   # waypoint, survey or inspect
    name: str
    attributes: dict[str, str]


def parse_add_command(text: str) -> Amendment:
    """`KIND NAME key=value ...` (shell quoting for values with spaces)."""
    try:
        words = shlex.split(text)
    except ValueError as exc:
        raise AmendError(f"add: {exc}") from None
    if len(words) < 2 or words[0] not in SECTIONS:
        raise AmendError(f"usage: {USAGE}")
    kind, name, *pairs = words
    attributes: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise AmendError(f"add {kind} {name}: {pair!r} is not key=value")
        if key == "name":
            raise AmendError(f"add {kind} {name}: the name is given once, before the attributes")
        attributes[key] = value
    return Amendment(kind, name, attributes)


def amend(document: bytes, source: str, change: Amendment) -> tuple[bytes, Mission]:
    """The document and mission with `change` added; AmendError (naming
    what is wrong with the addition) when the result would not be valid."""
    root = etree.fromstring(document, _hardened_parser())
    section = root.find(SECTIONS[change.kind])
    if section is None:
        section = etree.SubElement(root, SECTIONS[change.kind])
    element = etree.SubElement(section, change.kind, {"name": change.name, **change.attributes})
    element.tail = "\n"
    amended = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    try:
        mission = parse_mission(amended, source)
    except MissionFileError as exc:
        # The file's own lines were valid: only the addition can be at fault.
        reasons = "; ".join(p.message for p in exc.problems)
        raise AmendError(f"add {change.kind} {change.name} refused: {reasons}") from None
    return amended, mission
