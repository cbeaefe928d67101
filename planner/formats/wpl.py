"""`QGC WPL 110` waypoint files, as MAVProxy's `wp load`, Mission Planner and
pymavlink's `mavwp.MAVWPLoader` read them: a header line, then one item a
line, 12 tab-separated fields

    INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE

Line 0 is home (ArduPilot's seq 0). Latitude and longitude are degrees in the
file and degE7 integers on the wire. Seven decimals are not enough: MAVProxy
turns degrees back into degE7 with int(x * 1e7), which truncates, and about
6 % of 7-decimal values come back one degE7 short (float error below the
integer). So each coordinate is written a quarter of a degE7 step away from
zero, with 9 decimals: readers that round (MAVSDK, QGroundControl) and
readers that truncate (MAVProxy) both get the exact integer back. Every
other number is written with Python's shortest round-trip repr (pymavlink's
own writer keeps only 6 decimals).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import MissionFileError, Problem
from ..link.wire import MAV, MissionItem

HEADER = "QGC WPL 110"

# The *_INT frames carry degE7 on the wire; a text file holds degrees, in the
# frame without the suffix, as MAVProxy and Mission Planner write it.
_TEXT_FRAME = {MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
               MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
               MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT}
_WIRE_FRAME = {v: k for k, v in _TEXT_FRAME.items()}
_LOCAL_FRAMES = {MAV.MAV_FRAME_MISSION, MAV.MAV_FRAME_LOCAL_NED, MAV.MAV_FRAME_LOCAL_ENU}


@dataclass(frozen=True)
class WplItem:
    """One line of a waypoint file, in the file's own terms (degrees)."""

    index: int
    current: int
    frame: int
    command: int
    params: tuple[float, float, float, float]
    lat: float
    lon: float
    alt: float
    autocontinue: int

    def to_mission_item(self) -> MissionItem:
        frame = _WIRE_FRAME.get(self.frame, self.frame)
        scale = 1 if self.frame in _LOCAL_FRAMES else 1e7
        return MissionItem(self.command, frame, *self.params, x=round(self.lat * scale),
                           y=round(self.lon * scale), z=self.alt, autocontinue=self.autocontinue)


def text_frame(frame: int) -> int:
    """The frame a file (WPL or .plan) writes for a wire frame."""
    return _TEXT_FRAME.get(frame, frame)


def _quarters(value: int) -> tuple[str, int]:
    """degE7 -> (sign, |value| in quarter-degE7 steps, a quarter step away from zero)."""
    return ("-" if value < 0 else ""), 4 * abs(value) + 1


def degrees(item: MissionItem) -> tuple[float, float]:
    """An item's x, y as a file holds them: degrees (see the module doc for
    the quarter step), or as-is for local frames."""
    if item.frame in _LOCAL_FRAMES:
        return float(item.x), float(item.y)
    return deg_value(item.x), deg_value(item.y)


def deg_value(value: int) -> float:
    sign, q = _quarters(value)
    return (-1 if sign else 1) * q / 4e7


def _deg(value: int) -> str:
    """degE7 integer -> decimal degrees, 9 decimals (module doc)."""
    sign, q = _quarters(value)
    whole, frac = divmod(q, 40_000_000)
    return f"{sign}{whole}.{frac * 25:09d}"


def _num(value: float) -> str:
    """Shortest text that reads back as the same double ('nan' for NaN)."""
    return repr(float(value))


def format_wpl(items: Sequence[MissionItem], home: tuple[float, float, float] | None = None) -> str:
    """The file for a mission as it is uploaded. With ``home`` (lat, lon, alt
    AMSL) the mission's seq 0 is written as ArduPilot holds home: frame
    GLOBAL with the AMSL altitude, CURRENT 1 (as MAVProxy's `wp save` does)."""
    lines = [HEADER]
    for seq, it in enumerate(items):
        frame, x, y, z = text_frame(it.frame), it.x, it.y, it.z
        current = 0
        if seq == 0 and home is not None:
            frame, current = MAV.MAV_FRAME_GLOBAL, 1
            x, y, z = round(home[0] * 1e7), round(home[1] * 1e7), home[2]
        if it.frame in _LOCAL_FRAMES:
            lat, lon = _num(x), _num(y)
        else:
            lat, lon = _deg(x), _deg(y)
        fields = [str(seq), str(current), str(frame), str(it.command),
                  _num(it.param1), _num(it.param2), _num(it.param3), _num(it.param4),
                  lat, lon, _num(z), str(it.autocontinue)]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def parse_wpl(text: str, source: str = "<string>") -> list[WplItem]:
    """Read a waypoint file; every bad line is reported as FILE:LINE."""
    lines = text.splitlines()
    if not lines or not lines[0].startswith("QGC WPL "):
        raise MissionFileError([Problem(source, 1, f"not a waypoint file: the first line must be "
                                                   f"{HEADER!r}")])
    if lines[0].split()[2:3] != ["110"]:
        raise MissionFileError([Problem(source, 1, f"unsupported version {lines[0]!r} "
                                                   f"(only {HEADER!r})")])
    items: list[WplItem] = []
    problems: list[Problem] = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 12:
            problems.append(Problem(source, number, f"expected 12 fields, found {len(fields)}"))
            continue
        try:
            ints = [int(fields[i]) for i in (0, 1, 2, 3, 11)]
            floats = [float(f) for f in fields[4:11]]
        except ValueError as exc:
            problems.append(Problem(source, number, f"bad number: {exc}"))
            continue
        if ints[0] != len(items):
            problems.append(Problem(source, number, f"index {ints[0]}, expected {len(items)}"))
        items.append(WplItem(ints[0], ints[1], ints[2], ints[3], tuple(floats[:4]),  # type: ignore[arg-type]
                             floats[4], floats[5], floats[6], ints[4]))
    if problems:
        raise MissionFileError(problems)
    return items
