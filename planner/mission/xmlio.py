"""Read a mission XML file into a :class:`Mission` (the paper's Algorithm 3,
step 1), or say everything that is wrong with it.

This is the file-facing edge of the mission model. The reading is done in
four passes, each reporting every problem it can find before giving up, so a
user fixes a file in one go:

1. bytes: readable, not empty, UTF-8 text, no DOCTYPE (entities are never
   expanded: a DOCTYPE is refused before libxml2 sees it);
2. XML well-formedness, with a hardened parser (no DTD, no entities, no
   network, no huge trees);
3. the XSD schema (``schema/mission.xsd``): structure, required attributes,
   number syntax, enums, sysid range;
4. what a schema cannot say: finite numbers, positive values, unique names
   and sysids, waypoint references, non-degenerate rectangles, convex
   polygons, exactly one zone form and one spacing form per survey, tasks
   that some aircraft of the fleet can do (type and capabilities).

Pass 4 runs even when pass 3 failed, on whatever could be read, so schema
and semantic problems come out together.
"""

from __future__ import annotations

import difflib
import functools
import math
import os
import re
from pathlib import Path
from types import MappingProxyType

from lxml import etree

from planner.coverage import convexity_problem, spacing_from_footprint
from planner.errors import MissionFileError, Problem
from planner.mission.model import (
    DEFAULT_ENDURANCE,
    DEFAULT_RESERVE,
    AircraftSpec,
    AircraftType,
    FenceZone,
    Home,
    InspectTask,
    Mission,
    Objective,
    SurveyTask,
    TcasSettings,
    Waypoint,
    default_color,
)

SCHEMA_PATH: Path = Path(__file__).with_name("schema") / "mission.xsd"

# Mission files are a few kilobytes; refuse anything absurd before parsing.
MAX_FILE_BYTES: int = 4 * 1024 * 1024

# Defaults of the optional <settings> attributes.
DEFAULT_CRUISE_ALTITUDE = 80.0
DEFAULT_LOITER_RADIUS = 60.0
DEFAULT_LAUNCH_INTERVAL = 10.0
DEFAULT_HEARTBEAT_TIMEOUT = 5.0
DEFAULT_PRIORITY_WEIGHT = 60.0
DEFAULT_OBJECTIVE = Objective.MINISUM
# A <survey hfov=...> without side_overlap gets QGroundControl's default.
DEFAULT_SIDE_OVERLAP = 0.70

_XS_DOUBLE = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?INF|NaN")
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_ENCODING_DECL = re.compile(r"\A<\?xml[^>]*?encoding\s*=\s*[\"']([^\"']*)[\"']")
_PROLOG = re.compile(r"(?:\s+|<\?.*?\?>|<!--.*?-->)*", re.DOTALL)
_UTF8_NAMES = frozenset({"utf-8", "utf8", "us-ascii", "ascii"})


def _hardened_parser() -> etree.XMLParser:
    """A parser that cannot be made to expand entities, read files or reach
    the network, whatever the document says."""
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=False,
    )


@functools.lru_cache(maxsize=1)
def _schema() -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMA_PATH), _hardened_parser()))


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read and check the mission file at ``path``.

    Raises MissionFileError listing every problem found, each located
    ``FILE:LINE``; line 0 means the file as a whole.
    """
    file = os.fspath(path)
    try:
        with open(file, "rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except IsADirectoryError:
        raise MissionFileError([Problem(file, 0, "cannot read: is a directory")]) from None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise MissionFileError([Problem(file, 0, f"cannot read: {reason}")]) from None
    if len(data) > MAX_FILE_BYTES:
        raise MissionFileError(
            [Problem(file, 0, f"file is larger than {MAX_FILE_BYTES} bytes; not a mission file")]
        )
    return parse_mission(data, file)


def parse_mission(data: bytes, source: str = "<string>") -> Mission:
    """Parse mission XML from bytes; ``source`` names it in problems.

    No file or network access: the I/O-free half of :func:`load_mission`.
    """
    problems = _check_bytes(data, source)
    if problems:
        raise MissionFileError(problems)

    parser = _hardened_parser()
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise MissionFileError(_syntax_problems(exc, parser, source)) from None

    schema = _schema()
    try:
        schema_ok = schema.validate(root.getroottree())
    except etree.XMLSchemaValidateError as exc:   # e.g. an unexpanded entity reference in the tree
        raise MissionFileError([Problem(source, 0, f"cannot be checked against the schema: {exc}")]) from None
    problems = _schema_problems(schema.error_log, source) if not schema_ok else []

    builder = _Builder(source)
    mission = builder.build(root)
    problems.extend(builder.problems)
    if schema_ok:
        # Only a schema that passed can have let these through; otherwise
        # they repeat what the schema already said.
        problems.extend(builder.syntax_problems)
    if problems or mission is None:
        if not problems:  # pragma: no cover - defensive, a bug if reached
            problems = [Problem(source, 0, "mission could not be read")]
        raise MissionFileError(sorted(problems, key=lambda p: p.line))
    return mission


# --- pass 1: bytes ---------------------------------------------------------

def _line_at(data: bytes | str, offset: int) -> int:
    newline = b"\n" if isinstance(data, bytes) else "\n"
    return data[:offset].count(newline) + 1  # type: ignore[arg-type]


def _check_bytes(data: bytes, file: str) -> list[Problem]:
    if not data.strip():
        return [Problem(file, 0, "file is empty; expected a <mission> XML document")]
    body = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = body[exc.start]
        return [Problem(file, _line_at(body, exc.start),
                        f"not UTF-8 text (byte 0x{bad:02X} at offset {exc.start}); "
                        "mission files must be UTF-8 encoded XML")]
    control = _CONTROL.search(text)
    if control:
        return [Problem(file, _line_at(text, control.start()),
                        f"binary data (control character U+{ord(control.group()):04X}); "
                        "mission files must be UTF-8 encoded XML text")]
    declared = _ENCODING_DECL.match(text)
    if declared and declared.group(1).strip().lower() not in _UTF8_NAMES:
        return [Problem(file, 1, f"the XML declaration says encoding {declared.group(1)!r}; "
                                 "mission files must be UTF-8")]
    prolog_end = _PROLOG.match(text, _xml_decl_end(text)).end()
    if text.startswith("<!DOCTYPE", prolog_end):
        return [Problem(file, _line_at(text, prolog_end),
                        "DOCTYPE declarations are not allowed in mission files "
                        "(no DTD is loaded and no entity is ever expanded); remove it")]
    return []


def _xml_decl_end(text: str) -> int:
    if text.startswith("<?xml"):
        end = text.find("?>")
        return end + 2 if end >= 0 else 0
    return 0


# --- pass 2 and 3: libxml2 -------------------------------------------------

def _syntax_problems(exc: etree.XMLSyntaxError, parser: etree.XMLParser,
                     file: str) -> list[Problem]:
    problems: list[Problem] = []
    seen: set[tuple[int, str]] = set()
    for entry in parser.error_log:
        if entry.level < etree.ErrorLevels.ERROR:
            continue
        key = (entry.line, entry.message.strip())
        if key not in seen:
            seen.add(key)
            problems.append(Problem(file, max(entry.line, 0), f"malformed XML: {key[1]}"))
    if not problems:
        line = exc.lineno or 0
        problems.append(Problem(file, line, f"malformed XML: {exc.msg}"))
    return problems


def _schema_problems(log: etree._ListErrorLog, file: str) -> list[Problem]:
    # libxml2 reports a facet violation twice: the facet, then "not a valid
    # value of the atomic type"; keep the first, it says more.
    problems: list[Problem] = []
    facet_lines: set[int] = set()
    for entry in log:
        message = entry.message.strip()
        if "[facet '" in message:
            facet_lines.add(entry.line)
        elif "is not a valid value of the atomic type" in message and entry.line in facet_lines:
            continue
        problems.append(Problem(file, max(entry.line, 0), message))
    return problems


# --- pass 4: meaning -------------------------------------------------------

class _Builder:
    """Reads the (possibly schema-invalid) tree tolerantly into a Mission,
    collecting the problems a schema cannot detect."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.problems: list[Problem] = []
        # Syntax errors the schema normally reports itself (kept apart so
        # they are not said twice).
        self.syntax_problems: list[Problem] = []

    def _add(self, el: etree._Element, message: str) -> None:
        self.problems.append(Problem(self.file, el.sourceline or 0, message))

    @staticmethod
    def _what(el: etree._Element) -> str:
        name = el.get("name")
        return f"{el.tag} {name!r}" if name is not None else f"<{el.tag}>"

    def _num(self, el: etree._Element, attr: str, default: float | None = None) -> float | None:
        raw = el.get(attr)
        if raw is None:
            return default
        text = raw.strip()
        if not _XS_DOUBLE.fullmatch(text):
            self.syntax_problems.append(Problem(
                self.file, el.sourceline or 0, f"{self._what(el)}: {attr}={raw!r} is not a number"))
            return None
        value = float(text)
        if not math.isfinite(value):
            self._add(el, f"{self._what(el)}: {attr}={raw!r} is not a finite number")
            return None
        return value

    def _check(self, el: etree._Element, attr: str, value: float | None,
               ok: bool, rule: str) -> None:
        if value is not None and not ok:
            self._add(el, f"{self._what(el)}: {attr}={value:g} must be {rule}")

    def _ref(self, el: etree._Element, attr: str, known: dict[str, Waypoint],
             role: str) -> str | None:
        name = el.get(attr)
        if name is None:
            return None
        if name not in known:
            hint = difflib.get_close_matches(name, list(known), n=1)
            suffix = f" (did you mean {hint[0]!r}?)" if hint else ""
            self._add(el, f"{self._what(el)}: {role} waypoint {name!r} is not declared{suffix}")
        return name

    def _type(self, el: etree._Element, attr: str) -> AircraftType | None:
        raw = el.get(attr)
        try:
            return AircraftType(raw) if raw is not None else None
        except ValueError:
            return None  # the schema's enumeration reports it

    def build(self, root: etree._Element) -> Mission | None:
        if root.tag != "mission":
            return None  # the schema says what the root should be
        home = self._home(root.find("home"))
        settings = self._settings(root.find("settings"))
        tcas = self._tcas(root.find("tcas"))
        objective = self._objective(root.find("settings"))
        waypoints = self._waypoints(root.findall("waypoints/waypoint"))
        aircraft = self._fleet(root.findall("fleet/aircraft"), waypoints)
        landing = self._landing(root.find("landing"), waypoints)
        cruise = settings["cruise_altitude"] if settings is not None else None
        tasks = self._tasks([el for el in root.findall("tasks/*") if el.tag in ("survey", "inspect")],
                            waypoints, aircraft, cruise)
        geofence = self._geofence(root.findall("geofence/*"), waypoints)
        rally = self._rally(root.find("rally"), waypoints)
        name = root.get("name")
        if (self.problems or self.syntax_problems or home is None or settings is None
                or tcas is None or name is None or None in aircraft or None in tasks
                or objective is None):
            return None
        return Mission(
            name=" ".join(name.split()),
            home=home,
            waypoints=MappingProxyType(dict(waypoints)),
            aircraft=tuple(aircraft),  # type: ignore[arg-type]
            tasks=tuple(tasks),  # type: ignore[arg-type]
            cruise_altitude=settings["cruise_altitude"],
            loiter_radius=settings["loiter_radius"],
            launch_interval=settings["launch_interval"],
            heartbeat_timeout=settings["heartbeat_timeout"],
            priority_weight=settings["priority_weight"],
            landing_approach=landing[0],
            landing_touchdown=landing[1],
            tcas=tcas,
            source=self.file,
            objective=objective,
            geofence=geofence,
            rally=rally,
            separated_departures=self._departures(root.find("settings")),
        )

    def _home(self, el: etree._Element | None) -> Home | None:
        if el is None:
            return None
        lat, lon, alt = (self._num(el, a) for a in ("lat", "lon", "alt"))
        self._check(el, "lat", lat, lat is not None and -90.0 <= lat <= 90.0, "within -90..90 degrees")
        self._check(el, "lon", lon, lon is not None and -180.0 <= lon <= 180.0,
                    "within -180..180 degrees")
        if lat is None or lon is None or alt is None:
            return None
        return Home(lat, lon, alt)

    def _settings(self, el: etree._Element | None) -> dict[str, float] | None:
        defaults = {
            "cruise_altitude": DEFAULT_CRUISE_ALTITUDE,
            "loiter_radius": DEFAULT_LOITER_RADIUS,
            "launch_interval": DEFAULT_LAUNCH_INTERVAL,
            "heartbeat_timeout": DEFAULT_HEARTBEAT_TIMEOUT,
            "priority_weight": DEFAULT_PRIORITY_WEIGHT,
        }
        if el is None:
            return defaults
        values = {k: self._num(el, k, d) for k, d in defaults.items()}
        for key in ("cruise_altitude", "loiter_radius", "heartbeat_timeout"):
            v = values[key]
            self._check(el, key, v, v is not None and v > 0, "> 0")
        for key in ("launch_interval", "priority_weight"):
            v = values[key]
            self._check(el, key, v, v is not None and v >= 0, ">= 0")
        if any(v is None for v in values.values()):
            return None
        return values  # type: ignore[return-value]

    @staticmethod
    def _departures(el: etree._Element | None) -> bool:
        """settings departures: "separated" (the default) or "free" (the
        schema's enumeration reports anything else)."""
        return el is None or el.get("departures", "separated") != "free"

    def _objective(self, el: etree._Element | None) -> Objective | None:
        raw = el.get("objective") if el is not None else None
        if raw is None:
            return DEFAULT_OBJECTIVE
        try:
            return Objective(raw)
        except ValueError:
            return None  # the schema's enumeration reports it

    def _tcas(self, el: etree._Element | None) -> TcasSettings | None:
        base = TcasSettings()
        if el is None:
            return base
        names = ("period", "tau_ta", "tau_ra", "dmod", "alim", "max_age",
                 "min_altitude", "max_altitude", "zthr", "hmd", "reversal_cycles", "clear_cycles")
        values = {k: self._num(el, k, getattr(base, k)) for k in names}
        self._check(el, "hmd", values["hmd"], values["hmd"] is not None and values["hmd"] >= 0, ">= 0")
        for key in ("period", "tau_ta", "tau_ra", "alim", "max_age", "zthr"):
            v = values[key]
            self._check(el, key, v, v is not None and v > 0, "> 0")
        for key in ("reversal_cycles", "clear_cycles"):
            v = values[key]
            self._check(el, key, v, v is not None and v >= 1 and v == int(v), "a whole number >= 1")
            if v is not None:
                values[key] = int(v)
        z, alim = values["zthr"], values["alim"]
        if z is not None and alim is not None and z < alim:
            self._add(el, f"<tcas>: zthr={z:g} must not be below alim={alim:g} "
                          "(the alert must come before separation is lost)")
        hmd, dmod = values["hmd"], values["dmod"]
        if hmd is not None and dmod is not None and 0 < hmd < dmod:
            self._add(el, f"<tcas>: hmd={hmd:g} must be 0 (off) or not below dmod={dmod:g} "
                          "(a pair that will pass within dmod must be resolved)")
        v = values["dmod"]
        self._check(el, "dmod", v, v is not None and v >= 0, ">= 0")
        ta, ra = values["tau_ta"], values["tau_ra"]
        if ta is not None and ra is not None and ra > ta:
            self._add(el, f"<tcas>: tau_ra={ra:g} must not exceed tau_ta={ta:g} "
                          "(the resolution advisory comes after the traffic advisory)")
        lo, hi = values["min_altitude"], values["max_altitude"]
        if lo is not None and hi is not None and lo >= hi:
            self._add(el, f"<tcas>: min_altitude={lo:g} must be below max_altitude={hi:g}")
        if any(v is None for v in values.values()):
            return None
        return TcasSettings(**values)  # type: ignore[arg-type]

    def _waypoints(self, elements: list[etree._Element]) -> dict[str, Waypoint]:
        # Every declared name is registered, even with bad coordinates, so a
        # bad coordinate does not also produce "unknown waypoint" elsewhere.
        known: dict[str, Waypoint] = {}
        first_line: dict[str, int] = {}
        for el in elements:
            name = el.get("name")
            x, y, alt = (self._num(el, a) for a in ("x", "y", "alt"))
            if name is None:
                continue
            line = el.sourceline or 0
            if name in first_line:
                self._add(el, f"duplicate waypoint name {name!r} (first declared at line {first_line[name]})")
                continue
            first_line[name] = line
            known[name] = Waypoint(name, x if x is not None else math.nan,
                                   y if y is not None else math.nan,
                                   alt if alt is not None else math.nan, line)
        return known

    def _fleet(self, elements: list[etree._Element],
               waypoints: dict[str, Waypoint]) -> list[AircraftSpec | None]:
        fleet: list[AircraftSpec | None] = []
        names: dict[str, int] = {}
        sysids: dict[int, tuple[str, int]] = {}
        for index, el in enumerate(elements):
            line = el.sourceline or 0
            name = el.get("name")
            if name is not None:
                if name in names:
                    self._add(el, f"duplicate aircraft name {name!r} (first declared at line {names[name]})")
                else:
                    names[name] = line
            sysid = _int_or_none(el.get("sysid"))
            if sysid is not None:
                if sysid in sysids:
                    other, other_line = sysids[sysid]
                    self._add(el, f"{self._what(el)}: duplicate sysid {sysid} "
                                  f"(already used by aircraft {other!r} at line {other_line})")
                else:
                    sysids[sysid] = (name or "?", line)
            kind = self._type(el, "type")
            standby = self._ref(el, "standby", waypoints, "standby")
            speed = self._num(el, "cruise_speed")
            self._check(el, "cruise_speed", speed, speed is not None and speed > 0, "> 0 m/s")
            endurance = self._num(el, "endurance")
            self._check(el, "endurance", endurance, endurance is not None and endurance > 0,
                        "> 0 s of flight on a full battery")
            reserve = self._num(el, "reserve", DEFAULT_RESERVE)
            self._check(el, "reserve", reserve, reserve is not None and 0.0 <= reserve < 1.0,
                        "a fraction of the battery in [0, 1)")
            capabilities = frozenset((el.get("capabilities") or "").split())
            if None in (name, sysid, kind, standby, speed, reserve) or (
                    el.get("endurance") is not None and endurance is None):
                fleet.append(None)
                continue
            if endurance is None:
                endurance = DEFAULT_ENDURANCE[kind]  # type: ignore[index]
            color = el.get("color") or default_color(name, index)  # type: ignore[arg-type]
            fleet.append(AircraftSpec(name, sysid, kind, standby, speed, color, line,  # type: ignore[arg-type]
                                      capabilities, endurance, reserve))  # type: ignore[arg-type]
        return fleet

    def _landing(self, el: etree._Element | None,
                 waypoints: dict[str, Waypoint]) -> tuple[str | None, str | None]:
        if el is None:
            return (None, None)
        approach = self._ref(el, "approach", waypoints, "approach")
        touchdown = self._ref(el, "touchdown", waypoints, "touchdown")
        if approach is not None and approach == touchdown:
            self._add(el, f"<landing>: approach and touchdown are the same waypoint {approach!r}")
        return (approach, touchdown)

    def _geofence(self, elements: list[etree._Element],
                  waypoints: dict[str, Waypoint]) -> tuple[FenceZone, ...]:
        zones = []
        for el in elements:
            inclusion = el.get("inclusion", "true").strip() in ("true", "1")
            if el.tag == "polygon":
                names = tuple((el.get("vertices") or "").split())
                for n in names:
                    if n not in waypoints:
                        self._add(el, f"<geofence> polygon: vertex waypoint {n!r} is not declared")
                if len(set(names)) < 3:
                    self._add(el, f"<geofence> polygon: needs 3 or more distinct vertices, got {len(set(names))}")
                zones.append(FenceZone(inclusion, vertices=names))
            elif el.tag == "circle":
                center = self._ref(el, "center", waypoints, "center")
                radius = self._num(el, "radius")
                self._check(el, "radius", radius, radius is not None and radius > 0, "> 0")
                zones.append(FenceZone(inclusion, center=center or "", radius=radius or 0.0))
        return tuple(zones)

    def _rally(self, el: etree._Element | None, waypoints: dict[str, Waypoint]) -> tuple[str, ...]:
        if el is None:
            return ()
        names = tuple((el.get("points") or "").split())
        for n in names:
            if n not in waypoints:
                self._add(el, f"<rally>: point waypoint {n!r} is not declared")
        return names

    def _tasks(self, elements: list[etree._Element], waypoints: dict[str, Waypoint],
               fleet: list[AircraftSpec | None],
               cruise_altitude: float | None) -> list[SurveyTask | InspectTask | None]:
        tasks: list[SurveyTask | InspectTask | None] = []
        names: dict[str, int] = {}
        for el in elements:
            line = el.sourceline or 0
            name = el.get("name")
            if name is not None:
                if name in names:
                    self._add(el, f"duplicate task name {name!r} (first declared at line {names[name]})")
                else:
                    names[name] = line
            if el.tag == "survey":
                tasks.append(self._survey(el, name, waypoints, fleet, cruise_altitude))
            else:
                tasks.append(self._inspect(el, name, waypoints, fleet))
        return tasks

    def _capable(self, el: etree._Element, kind: AircraftType | None, needs: frozenset[str],
                 fleet: list[AircraftSpec | None]) -> None:
        """Report a task no aircraft of the fleet can do (wrong type, or
        missing capabilities)."""
        # Aircraft that could not be read still count: do not claim "no
        # aircraft can do it" because of an unrelated error. An empty fleet
        # is the schema's to report, not every task's.
        if kind is None or not fleet or any(spec is None for spec in fleet):
            return
        specs = [spec for spec in fleet if spec is not None]
        fleet_types = {spec.type for spec in specs}
        if kind not in fleet_types:
            self._add(el, f"{self._what(el)}: no aircraft in the fleet can do it "
                          f"(it needs a {kind.value} aircraft; the fleet has "
                          f"{', '.join(sorted(t.value for t in fleet_types)) or 'none'})")
            return
        of_type = [spec for spec in specs if spec.type is kind]
        if not any(needs <= spec.all_capabilities for spec in of_type):
            have = set().union(*(spec.all_capabilities for spec in of_type))
            lacking = sorted(needs - have)
            detail = (f"no {kind.value} aircraft has {', '.join(lacking)}" if lacking else
                      f"no single {kind.value} aircraft has all of them")
            self._add(el, f"{self._what(el)}: no aircraft in the fleet can do it "
                          f"(it needs a {kind.value} aircraft with {', '.join(sorted(needs))}; "
                          f"{detail})")

    def _survey(self, el: etree._Element, name: str | None, waypoints: dict[str, Waypoint],
                fleet: list[AircraftSpec | None],
                cruise_altitude: float | None) -> SurveyTask | None:
        what = self._what(el)
        bad = False
        # -- the zone: corner1 + corner2, or vertices
        vertex_names = tuple((el.get("vertices") or "").split())
        has_vertices = el.get("vertices") is not None
        has_corner = el.get("corner1") is not None or el.get("corner2") is not None
        c1 = self._ref(el, "corner1", waypoints, "corner1")
        c2 = self._ref(el, "corner2", waypoints, "corner2")
        if has_vertices and has_corner:
            self._add(el, f"{what}: give either corner1 and corner2 (a rectangle) or vertices "
                          "(a convex polygon), not both")
            bad = True
        elif has_vertices:
            bad = not self._polygon(el, vertex_names, waypoints) or bad
        elif (c1 is None) != (c2 is None):
            missing = "corner2" if c2 is None else "corner1"
            self._add(el, f"{what}: {missing} is missing (a rectangle needs corner1 and corner2)")
            bad = True
        elif c1 is None:
            self._add(el, f"{what}: no zone given; set corner1 and corner2 (a rectangle) or "
                          "vertices=\"A B C ...\" (a convex polygon of waypoints)")
            bad = True
        elif c1 in waypoints and c2 in waypoints:
            a, b = waypoints[c1], waypoints[c2]  # type: ignore[index]
            width, height = abs(b.x - a.x), abs(b.y - a.y)
            if width == 0 or height == 0:  # NaN compares False: skipped
                self._add(el, f"{what}: corners {c1!r} and {c2!r} give a degenerate "
                              f"rectangle ({width:g} m x {height:g} m); they must differ in both x and y")
        # -- altitude, then the lane spacing: spacing, or hfov (+ side_overlap)
        altitude = self._num(el, "altitude")
        self._check(el, "altitude", altitude, altitude is not None and altitude > 0,
                    "> 0 m above home")
        spacing = self._num(el, "spacing")
        self._check(el, "spacing", spacing, spacing is not None and spacing > 0, "> 0 m")
        hfov = self._num(el, "hfov")
        self._check(el, "hfov", hfov, hfov is not None and 0 < hfov < 180, "in (0, 180) degrees")
        overlap = self._num(el, "side_overlap")
        self._check(el, "side_overlap", overlap, overlap is not None and 0 <= overlap < 1,
                    "a fraction in [0, 1)")
        given_spacing = el.get("spacing") is not None
        given_footprint = el.get("hfov") is not None
        if given_spacing and (given_footprint or el.get("side_overlap") is not None):
            self._add(el, f"{what}: give either spacing or a sensor footprint (hfov, side_overlap), "
                          "not both")
            bad = True
        elif not given_spacing and not given_footprint:
            if el.get("side_overlap") is not None:
                self._add(el, f"{what}: side_overlap needs hfov (the camera's horizontal field of view)")
            else:
                self._add(el, f"{what}: no lane spacing; set spacing (m) or a sensor footprint "
                              "with hfov (degrees) and optionally side_overlap")
            bad = True
        elif given_footprint:
            alt = altitude if el.get("altitude") is not None else cruise_altitude
            if overlap is None and el.get("side_overlap") is None:
                overlap = DEFAULT_SIDE_OVERLAP
            try:
                spacing = spacing_from_footprint(alt, hfov, overlap)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                spacing = None  # a bad number, already reported
        # -- who can do it
        priority = self._num(el, "priority")
        kind = self._type(el, "aircraft_type")
        needs = frozenset((el.get("needs") or "").split())
        self._capable(el, kind, needs, fleet)
        if bad or None in (name, spacing, priority, kind) or (
                el.get("altitude") is not None and altitude is None):
            return None
        if vertex_names:
            c1 = c2 = ""
        return SurveyTask(name, c1, c2, spacing, priority, kind,  # type: ignore[arg-type]
                          altitude, el.sourceline or 0, vertex_names,
                          hfov if given_footprint else None,
                          overlap if given_footprint else None, needs,
                          _int_or_none(el.get("max_aircraft")) or 1)

    def _polygon(self, el: etree._Element, vertex_names: tuple[str, ...],
                 waypoints: dict[str, Waypoint]) -> bool:
        what = self._what(el)
        if len(vertex_names) < 3:
            self._add(el, f"{what}: a polygon needs at least 3 vertices, got {len(vertex_names)}")
            return False
        seen: set[str] = set()
        ok = True
        for v in vertex_names:
            if v in seen:
                self._add(el, f"{what}: vertex waypoint {v!r} is listed twice")
                ok = False
            seen.add(v)
            if v not in waypoints:
                hint = difflib.get_close_matches(v, list(waypoints), n=1)
                suffix = f" (did you mean {hint[0]!r}?)" if hint else ""
                self._add(el, f"{what}: vertex waypoint {v!r} is not declared{suffix}")
                ok = False
        if not ok:
            return False
        points = [waypoints[v].xy for v in vertex_names]
        if not all(math.isfinite(c) for p in points for c in p):
            return False  # a bad coordinate, already reported
        problem = convexity_problem(points)
        if problem is not None:
            # say it with waypoint names rather than vertex numbers
            problem = re.sub(r"vertex (\d+)", lambda m: f"vertex {vertex_names[int(m.group(1)) - 1]!r}",
                             problem)
            problem = re.sub(r"vertices (\d+) and (\d+)",
                             lambda m: f"vertices {vertex_names[int(m.group(1)) - 1]!r} and "
                                       f"{vertex_names[int(m.group(2)) - 1]!r}", problem)
            self._add(el, f"{what}: {problem}; a survey polygon must be convex, its vertices "
                          "listed in order around it")
            return False
        return True

    def _inspect(self, el: etree._Element, name: str | None, waypoints: dict[str, Waypoint],
                 fleet: list[AircraftSpec | None]) -> InspectTask | None:
        point = self._ref(el, "point", waypoints, "point")
        duration = self._num(el, "duration")
        self._check(el, "duration", duration, duration is not None and duration > 0, "> 0 s")
        priority = self._num(el, "priority")
        altitude = self._num(el, "altitude")
        self._check(el, "altitude", altitude, altitude is not None and altitude > 0,
                    "> 0 m above home")
        kind = self._type(el, "aircraft_type") if el.get("aircraft_type") is not None \
            else AircraftType.MULTIROTOR
        needs = frozenset((el.get("needs") or "").split())
        self._capable(el, kind, needs, fleet)
        if None in (name, point, duration, priority, kind) or (
                el.get("altitude") is not None and altitude is None):
            return None
        return InspectTask(name, point, duration, priority, kind, needs,  # type: ignore[arg-type]
                           altitude, el.sourceline or 0)


def _int_or_none(raw: str | None) -> int | None:
    if raw is None:
        return None
    text = raw.strip()
    # int() would also take "1_0"; the schema would not.
    return int(text) if re.fullmatch(r"[+-]?\d+", text) else None
