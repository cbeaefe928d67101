"""Autopilot profiles: how each autopilot family is told to do the few things
the planner needs (launch, start a mission, change altitude now, land),
chosen from the vehicle's own HEARTBEAT. The built-in SITL presents itself as
ArduPilot (or PX4 with `--autopilot px4`) and is flown through the same
profiles as a real autopilot.
"""
from __future__ import annotations

from dataclasses import dataclass

from pymavlink import mavutil

from .link.command_client import CommandTransaction
from .link.wire import AUTOPILOT_COMPID, MAV, MissionItem


@dataclass(frozen=True)
class Here:
    """Where a vehicle is, for commands that must name a position."""

    lat_e7: int
    lon_e7: int
    home_amsl: float


@dataclass(frozen=True)
class AutopilotProfile:
    """ArduPlane's way, the base for the others."""

    name: str
    auto_mode: int           # custom_mode for mission flight
    loiter_mode: int
    home_at_seq0: bool       # ArduPilot stores home as mission item 0
    # True when the vehicle must be flown up in GUIDED before AUTO (ArduCopter
    # refuses to arm in AUTO); the controller waits for the climb, then starts.
    climbs_before_mission: bool = False
    # Modes the planner itself puts the vehicle in (mission, loiter, the
    # advisories' and take-off's modes). Any other mode in flight means the
    # vehicle left the planner's mission on its own: its failsafe (RTL, LAND),
    # a pilot or another ground station took it.
    planner_modes: frozenset[int] = frozenset({10, 12, 13, 15})   # AUTO LOITER TAKEOFF GUIDED
    # True when an advisory takes the vehicle out of its mission (ArduCopter
    # to GUIDED, PX4 to AUTO.LOITER), so that a mission start would end the
    # advisory: the controller starts a task only once it is over. ArduPlane
    # changes altitude within AUTO, and the advisory is re-asserted after a start.
    advises_outside_mission: bool = False

    def mode_name(self, custom_mode: int) -> str:
        return mavutil.mode_mapping_apm.get(custom_mode, f"mode {custom_mode}")

    def left_mission(self, base_mode: int, custom_mode: int) -> str:
        """The mode's name when it is not one the planner flies in, else ""."""
        if not base_mode & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or custom_mode in self.planner_modes:
            return ""
        return self.mode_name(custom_mode)

    def _cmd(self, sysid: int, command: int, *params: float, **kw) -> CommandTransaction:
        return CommandTransaction(sysid, AUTOPILOT_COMPID, command, params, **kw)

    def set_mode(self, sysid: int, custom_mode: int) -> CommandTransaction:
        return self._cmd(sysid, MAV.MAV_CMD_DO_SET_MODE,
                         MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def arm(self, sysid: int) -> CommandTransaction:
        return self._cmd(sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def first_item(self) -> int:
        """Mission seq of the first real item."""
        return 1 if self.home_at_seq0 else 0

    def wrap_mission(self, home: MissionItem, items: list[MissionItem]) -> list[MissionItem]:
        return [home, *items] if self.home_at_seq0 else list(items)

    def launch(self, sysid: int, takeoff_altitude: float,
               first_seq: int | None = None) -> list[CommandTransaction]:
        """Commands that start an uploaded mission from the ground (ArduPlane
        arms in AUTO and flies the mission's NAV_TAKEOFF). From `first_seq`
        when given: a vehicle that has flown keeps its mission's current item
        through a new upload (ArduPilot resumes there with MIS_RESTART 0), so
        a plane relaunched after a landing started at its old Land item and
        disarmed at once (the soak, seed 100124)."""
        start = [] if first_seq is None else [self._cmd(sysid, MAV.MAV_CMD_DO_SET_MISSION_CURRENT, first_seq)]
        return start + [self.set_mode(sysid, self.auto_mode), self.arm(sysid)]

    def start_mission(self, sysid: int, seq: int) -> list[CommandTransaction]:
        """Commands that make an airborne vehicle fly a new mission from `seq`."""
        return [self._cmd(sysid, MAV.MAV_CMD_DO_SET_MISSION_CURRENT, seq),
                self.set_mode(sysid, self.auto_mode)]

    def change_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        """Fly at `altitude` (metres above home) now, keeping to the mission.

        ArduPlane retargets the current waypoint's altitude and the next
        waypoint brings its own back, so the planner re-asserts an advisory
        when MISSION_CURRENT moves on."""
        return [self._cmd(sysid, MAV.MAV_CMD_DO_CHANGE_ALTITUDE, altitude,
                          MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT)]

    def resume_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        """Back to the planned altitude after an advisory."""
        return self.change_altitude(sysid, altitude, here)

    def land(self, sysid: int) -> list[CommandTransaction]:
        """Land now: a fixed wing through its mission's DO_LAND_START sequence
        (ArduPlane has no LAND mode)."""
        return [self._cmd(sysid, MAV.MAV_CMD_DO_LAND_START)]

    def clear_battery_failure(self, sysid: int) -> CommandTransaction:
        return self._cmd(sysid, MAV.MAV_CMD_INJECT_FAILURE,
                         MAV.FAILURE_UNIT_SYSTEM_BATTERY, MAV.FAILURE_TYPE_OK, 0)

    def inject_battery_failure(self, sysid: int) -> CommandTransaction:
        return self._cmd(sysid, MAV.MAV_CMD_INJECT_FAILURE,
                         MAV.FAILURE_UNIT_SYSTEM_BATTERY, MAV.FAILURE_TYPE_OFF, 0)


COPTER_GUIDED, COPTER_LAND = 4, 9


@dataclass(frozen=True)
class ArduCopterProfile(AutopilotProfile):
    """ArduCopter: arm and take off in GUIDED, then AUTO. It has no
    DO_CHANGE_ALTITUDE handler (UNSUPPORTED), so "change altitude now" is a
    DO_REPOSITION to where it is, with the change-mode flag (it takes GUIDED;
    without the flag it is DENIED outside GUIDED), and the end of an advisory
    puts it back in AUTO, which resumes the current mission item."""

    climbs_before_mission: bool = True
    planner_modes: frozenset[int] = frozenset({3, 4, 5})         # AUTO GUIDED LOITER

    def mode_name(self, custom_mode: int) -> str:
        return mavutil.mode_mapping_acm.get(custom_mode, f"mode {custom_mode}")

    def launch(self, sysid: int, takeoff_altitude: float,
               first_seq: int | None = None) -> list[CommandTransaction]:
        # the mission is started from plan.first_seq once climbed (start_mission)
        return [self.set_mode(sysid, COPTER_GUIDED), self.arm(sysid),
                self._cmd(sysid, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, takeoff_altitude)]

    def change_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        return [self._cmd(sysid, MAV.MAV_CMD_DO_REPOSITION, -1.0,
                          MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, float("nan"),
                          here.lat_e7, here.lon_e7, altitude, use_int=True,
                          frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)]

    def resume_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        return [self.set_mode(sysid, self.auto_mode)]

    def land(self, sysid: int) -> list[CommandTransaction]:
        return [self.set_mode(sysid, COPTER_LAND)]


@dataclass(frozen=True)
class Px4Profile(AutopilotProfile):
    """PX4: custom_mode is main<<16 | sub<<24, set by DO_SET_MODE with the
    main and sub modes in p2/p3; mission seq 0 is the first real item.
    DO_CHANGE_ALTITUDE (p1 AMSL, whatever p2 says) switches PX4 to
    AUTO.LOITER at that altitude (Commander.cpp, navigator_main.cpp), so an
    advisory leaves the mission and its end resumes it in AUTO.MISSION."""

    def mode_name(self, custom_mode: int) -> str:
        return mavutil.interpret_px4_mode(MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def set_mode(self, sysid: int, custom_mode: int) -> CommandTransaction:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return self._cmd(sysid, MAV.MAV_CMD_DO_SET_MODE,
                         MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def change_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        return [self._cmd(sysid, MAV.MAV_CMD_DO_CHANGE_ALTITUDE, here.home_amsl + altitude,
                          MAV.MAV_FRAME_GLOBAL)]

    def resume_altitude(self, sysid: int, altitude: float, here: Here) -> list[CommandTransaction]:
        return [self.set_mode(sysid, self.auto_mode)]

    def land(self, sysid: int) -> list[CommandTransaction]:
        return [self._cmd(sysid, MAV.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), 0, 0, float("nan"))]


def px4_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


ARDUPLANE = AutopilotProfile("ArduPlane", auto_mode=10, loiter_mode=12, home_at_seq0=True)
ARDUCOPTER = ArduCopterProfile("ArduCopter", auto_mode=3, loiter_mode=5, home_at_seq0=True,
                               advises_outside_mission=True)
PX4 = Px4Profile("PX4", auto_mode=px4_mode(4, 4), loiter_mode=px4_mode(4, 3), home_at_seq0=False,
                 planner_modes=frozenset({px4_mode(4, 2), px4_mode(4, 3), px4_mode(4, 4)}),
                 advises_outside_mission=True)

MULTIROTORS = (MAV.MAV_TYPE_QUADROTOR, MAV.MAV_TYPE_HEXAROTOR, MAV.MAV_TYPE_OCTOROTOR,
               MAV.MAV_TYPE_TRICOPTER)


class UnsupportedAutopilot(Exception):
    pass


def profile_for(autopilot: int, vehicle_type: int) -> AutopilotProfile:
    """Pick the profile from HEARTBEAT.autopilot and HEARTBEAT.type."""
    if autopilot == MAV.MAV_AUTOPILOT_PX4 and (
            vehicle_type == MAV.MAV_TYPE_FIXED_WING or vehicle_type in MULTIROTORS):
        return PX4
    if autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
        if vehicle_type == MAV.MAV_TYPE_FIXED_WING:
            return ARDUPLANE
        if vehicle_type in MULTIROTORS:
            return ARDUCOPTER
    raise UnsupportedAutopilot(
        f"no autopilot profile for autopilot {autopilot}, type {vehicle_type}")
