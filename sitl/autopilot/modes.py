"""ArduPlane / ArduCopter mode numbers and how ArduPilot fills HEARTBEAT.base_mode."""
from __future__ import annotations

from enum import IntEnum


class PlaneMode(IntEnum):
    MANUAL = 0
    CIRCLE = 1
    STABILIZE = 2
    FBWA = 5
    FBWB = 6
    CRUISE = 7
    AUTO = 10
    RTL = 11
    LOITER = 12
    TAKEOFF = 13
    GUIDED = 15


class CopterMode(IntEnum):
    STABILIZE = 0
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    POSHOLD = 16
    BRAKE = 17
    AUTO_RTL = 27     # ArduCopter >= 4.3: AUTO flying a mission NAV_RETURN_TO_LAUNCH (ModeAuto::mode_number)


FLAG_CUSTOM = 1
FLAG_AUTO = 4
FLAG_GUIDED = 8
FLAG_STABILIZE = 16
FLAG_MANUAL_INPUT = 64
FLAG_ARMED = 128

_PLANE_GUIDED = {PlaneMode.AUTO, PlaneMode.RTL, PlaneMode.LOITER, PlaneMode.GUIDED,
                 PlaneMode.CIRCLE, PlaneMode.TAKEOFF}
_COPTER_GUIDED = {CopterMode.AUTO, CopterMode.RTL, CopterMode.LOITER, CopterMode.GUIDED,
                  CopterMode.CIRCLE, CopterMode.POSHOLD, CopterMode.BRAKE, CopterMode.AUTO_RTL}


def base_mode(is_plane: bool, mode: int, armed: bool) -> int:
    """As ArduPilot's GCS_MAVLINK_{Plane,Copter}::base_mode(): GUIDED flag in the
    navigating modes, never AUTO; STABILIZE except plane MANUAL; RC input; custom."""
    bm = FLAG_CUSTOM | FLAG_MANUAL_INPUT
    if is_plane:
        if mode != PlaneMode.MANUAL:
            bm |= FLAG_STABILIZE
        if mode in _PLANE_GUIDED:
            bm |= FLAG_GUIDED
    else:
        bm |= FLAG_STABILIZE
        if mode in _COPTER_GUIDED:
            bm |= FLAG_GUIDED
    if armed:
        bm |= FLAG_ARMED
    return bm


def mode_name(is_plane: bool, mode: int) -> str:
    enum = PlaneMode if is_plane else CopterMode
    try:
        return enum(mode).name
    except ValueError:
        return f"Mode({mode})"


def valid_mode(is_plane: bool, mode: int) -> bool:
    enum = PlaneMode if is_plane else CopterMode
    return mode in enum._value2member_map_
