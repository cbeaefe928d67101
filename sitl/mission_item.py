"""The stored form of a mission item, shared by the mission server (wire side) and
the mission executor (autopilot side). x/y are always degE7 integers."""
from __future__ import annotations

from dataclasses import dataclass

# MAV_CMD numbers used by the executor
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_LOITER_TURNS = 18
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_JUMP = 177
DO_CHANGE_SPEED = 178
DO_LAND_START = 189
NAV_CMDS = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME,
            NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF}

# names as AP_Mission::Mission_Command::type() prints them in "Mission: N <type>"
CMD_NAMES = {NAV_WAYPOINT: "WP", NAV_LOITER_UNLIM: "LoitUnlim", NAV_LOITER_TURNS: "LoitTurns",
             NAV_LOITER_TIME: "LoitTime", NAV_RETURN_TO_LAUNCH: "RTL", NAV_LAND: "Land",
             NAV_TAKEOFF: "Takeoff", DO_JUMP: "Jump", DO_CHANGE_SPEED: "ChangeSpeed",
             DO_LAND_START: "LandStart"}

FRAME_GLOBAL = 0
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11
ABSOLUTE_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_INT}
RELATIVE_FRAMES = {FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT,
                   FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT}  # flat world: terrain = home


@dataclass(frozen=True)
class MissionItem:
    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0      # lat degE7
    y: int = 0      # lon degE7
    z: float = 0.0  # altitude m in `frame`
    mission_type: int = 0

    def rel_alt(self, home_amsl: float) -> float:
        """Altitude above home, whatever the frame."""
        return self.z - home_amsl if self.frame in ABSOLUTE_FRAMES else self.z

    @property
    def has_position(self) -> bool:
        return self.x != 0 or self.y != 0


def frame_alt_to_rel(frame: int, alt: float, home_amsl: float) -> float | None:
    """An altitude given in a MAV_FRAME as metres above home; None if unsupported."""
    if frame in ABSOLUTE_FRAMES:
        return alt - home_amsl
    if frame in RELATIVE_FRAMES:
        return alt
    return None
