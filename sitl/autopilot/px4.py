"""PX4 personality, pure part: custom_mode encoding, the PX4 mode <-> internal-behaviour
map, HEARTBEAT.base_mode as PX4 derives it, PX4's battery warning levels and
COM_LOW_BAT_ACT reactions, and the PX4 wording of STATUSTEXTs.

The autopilot core (`autopilot.py`) keeps flying with its ArduPilot-numbered internal
modes; a PX4 vehicle presents them on the wire as PX4 main/sub modes. Checked against
PX4-Autopilot:

- src/modules/commander/px4_custom_mode.h: custom_mode = main_mode << 16 | sub_mode << 24;
  main MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4, ACRO 5, OFFBOARD 6, STABILIZED 7; AUTO sub
  READY 1, TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6, (RTGS 7), FOLLOW_TARGET 8, PRECLAND 9.
- src/modules/commander/Commander.cpp handle_command(): DO_SET_MODE with
  CUSTOM_MODE_ENABLED uses p2 main / p3 sub (AUTO with sub 0 = MISSION, an unknown
  AUTO sub-mode -> "Unsupported auto mode"); without it AUTO flag -> MISSION, MANUAL_INPUT
  + GUIDED -> POSCTL, + STABILIZE -> STABILIZED, else MANUAL. A refused switch answers
  TEMPORARILY_REJECTED.
- src/modules/mavlink/streams/HEARTBEAT.hpp: base_mode = CUSTOM_MODE_ENABLED, | SAFETY_ARMED
  when armed, | MANUAL_INPUT when manual control is on, | STABILIZE when attitude control
  is on, | AUTO|GUIDED|STABILIZE in the auto modes; system_status ACTIVE armed, CRITICAL
  armed in failsafe, STANDBY disarmed.
- src/modules/commander/failsafe/failsafe.cpp fromBatteryWarningActParam(): LOW is always a
  warning; CRITICAL: Return/ReturnOrLand -> RTL, Land -> Land, Warning -> warn;
  EMERGENCY: Return -> RTL, ReturnOrLand/Land -> Land, Warning -> warn.
  commander_params.c: COM_LOW_BAT_ACT 0 Warning, 2 Land, 3 Return at critical / land at
  emergency (1 Return in some versions); the firmware default is 0.
- Battery message wording from the pre-1.14 Commander (battery_failsafe()): "Low battery
  level! Return advised", "Critical battery level!, executing RTL" / ", landing" /
  ", landing advised", "Dangerous battery level!, landing" / ", please land!",
  "Battery failure detected". (1.14+ reports these through the events interface.)

Divergences kept on purpose:
- The SITL ships COM_LOW_BAT_ACT = 3 (not PX4's 0) so a draining battery ends in RTL then
  a landing, which is what the planner's dead-aircraft logic is tested against; set it to
  0 for the firmware's warn-only behaviour.
- A failed battery (MAV_CMD_INJECT_FAILURE) always lands: the simulated airframe has no
  power left, whatever COM_LOW_BAT_ACT says (PX4 itself only warns "battery unhealthy").
- FOLLOW_TARGET and READY are refused (there is nothing to follow); PRECLAND lands
  without a target, as PX4 does when no beacon is seen; ACRO flies as STABILIZED.
"""
from __future__ import annotations

from .modes import FLAG_ARMED, FLAG_AUTO, FLAG_CUSTOM, FLAG_GUIDED, FLAG_MANUAL_INPUT, FLAG_STABILIZE
from .modes import CopterMode as C
from .modes import PlaneMode as P

MAV_AUTOPILOT_PX4 = 12

MANUAL, ALTCTL, POSCTL, AUTO, ACRO, OFFBOARD, STABILIZED = 1, 2, 3, 4, 5, 6, 7
READY, TAKEOFF, LOITER, MISSION, RTL, LAND, RTGS, FOLLOW_TARGET, PRECLAND = 1, 2, 3, 4, 5, 6, 7, 8, 9

MAIN_NAMES = {MANUAL: "MANUAL", ALTCTL: "ALTCTL", POSCTL: "POSCTL", AUTO: "AUTO", ACRO: "ACRO",
              OFFBOARD: "OFFBOARD", STABILIZED: "STABILIZED"}
SUB_NAMES = {READY: "READY", TAKEOFF: "TAKEOFF", LOITER: "LOITER", MISSION: "MISSION", RTL: "RTL",
             LAND: "LAND", RTGS: "RTGS", FOLLOW_TARGET: "FOLLOW_TARGET", PRECLAND: "PRECLAND"}

Mode = tuple[int, int]          # (main, sub); sub is 0 outside AUTO

M_MANUAL, M_ALTCTL, M_POSCTL = (MANUAL, 0), (ALTCTL, 0), (POSCTL, 0)
M_ACRO, M_OFFBOARD, M_STAB = (ACRO, 0), (OFFBOARD, 0), (STABILIZED, 0)
M_TAKEOFF, M_LOITER, M_MISSION = (AUTO, TAKEOFF), (AUTO, LOITER), (AUTO, MISSION)
M_RTL, M_LAND, M_PRECLAND = (AUTO, RTL), (AUTO, LAND), (AUTO, PRECLAND)

# PX4 mode -> internal (ArduPilot-numbered) modes that fly it; the first one is entered.
_COPTER: dict[Mode, tuple[int, ...]] = {
    M_MANUAL: (C.STABILIZE,), M_ALTCTL: (C.ALT_HOLD,), M_POSCTL: (C.LOITER,), M_ACRO: (C.STABILIZE,),
    M_STAB: (C.STABILIZE,), M_OFFBOARD: (C.GUIDED,), M_TAKEOFF: (C.GUIDED,), M_LOITER: (C.GUIDED,),
    M_MISSION: (C.AUTO,), M_RTL: (C.RTL,), M_LAND: (C.LAND,), M_PRECLAND: (C.LAND,),
}
_PLANE: dict[Mode, tuple[int, ...]] = {
    M_MANUAL: (P.MANUAL,), M_ALTCTL: (P.FBWB,), M_POSCTL: (P.CRUISE,), M_ACRO: (P.STABILIZE,),
    M_STAB: (P.STABILIZE,), M_OFFBOARD: (P.GUIDED,), M_TAKEOFF: (P.TAKEOFF,), M_LOITER: (P.GUIDED, P.LOITER),
    M_MISSION: (P.AUTO,), M_RTL: (P.RTL,), M_LAND: (P.RTL, P.AUTO),
}
# internal mode -> the PX4 mode it shows when no more specific PX4 mode was asked for
_COPTER_BACK = {C.STABILIZE: M_STAB, C.ALT_HOLD: M_ALTCTL, C.LOITER: M_POSCTL, C.POSHOLD: M_POSCTL,
                C.GUIDED: M_LOITER, C.AUTO: M_MISSION, C.RTL: M_RTL, C.LAND: M_LAND}
_PLANE_BACK = {P.MANUAL: M_MANUAL, P.STABILIZE: M_STAB, P.FBWA: M_STAB, P.FBWB: M_ALTCTL, P.CRUISE: M_POSCTL,
               P.AUTO: M_MISSION, P.RTL: M_RTL, P.LOITER: M_LOITER, P.GUIDED: M_LOITER, P.TAKEOFF: M_TAKEOFF,
               P.CIRCLE: M_LOITER}
if hasattr(C, "AUTO_RTL"):                 # ArduCopter's mission-RTL sub-mode: PX4 shows Return
    _COPTER_BACK[C.AUTO_RTL] = M_RTL


def encode(mode: Mode) -> int:
    return (mode[0] << 16) | (mode[1] << 24)


def decode(custom_mode: int) -> Mode:
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def name(mode: Mode) -> str:
    main = MAIN_NAMES.get(mode[0], f"MAIN{mode[0]}")
    return f"{main}.{SUB_NAMES.get(mode[1], mode[1])}" if mode[0] == AUTO else main


def normalise(main: int, sub: int) -> Mode:
    """As Commander: AUTO with sub-mode 0 means MISSION; sub-modes only exist under AUTO
    (POSCTL's SLOW sub-mode is folded into POSCTL)."""
    if main == AUTO:
        return (AUTO, sub or MISSION)
    return (main, 0)


def from_base_mode(base_mode: int) -> Mode | None:
    """DO_SET_MODE / SET_MODE without CUSTOM_MODE_ENABLED (Commander.cpp)."""
    if base_mode & FLAG_AUTO:
        return M_MISSION
    if base_mode & FLAG_MANUAL_INPUT:
        if base_mode & FLAG_GUIDED:
            return M_POSCTL
        if base_mode & FLAG_STABILIZE:
            return M_STAB
        return M_MANUAL
    return None


def internal_modes(is_plane: bool, mode: Mode) -> tuple[int, ...]:
    """Internal modes flying PX4 `mode`; () if this airframe has no such mode."""
    return (_PLANE if is_plane else _COPTER).get(mode, ())


def shown_mode(is_plane: bool, internal: int, wanted: Mode | None) -> Mode:
    """The PX4 mode to report: the one asked for while the internal mode still flies it,
    else the PX4 equivalent of whatever the autopilot switched to on its own (failsafe,
    mission RTL item, takeoff finished)."""
    if wanted is not None and internal in internal_modes(is_plane, wanted):
        return wanted
    back = _PLANE_BACK if is_plane else _COPTER_BACK
    return back.get(internal, M_LOITER)


def base_mode(is_plane: bool, mode: Mode, armed: bool) -> int:
    """HEARTBEAT.hpp from vehicle_control_mode: manual modes have MANUAL_INPUT, attitude
    control gives STABILIZE (not in ACRO, nor in fixed-wing MANUAL), AUTO modes add
    AUTO|GUIDED|STABILIZE."""
    bm = FLAG_CUSTOM
    main = mode[0]
    if main in (MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED):
        bm |= FLAG_MANUAL_INPUT
    if main in (ALTCTL, POSCTL, STABILIZED, OFFBOARD) or (main == MANUAL and not is_plane):
        bm |= FLAG_STABILIZE
    if main == AUTO:
        bm |= FLAG_AUTO | FLAG_GUIDED | FLAG_STABILIZE
    if armed:
        bm |= FLAG_ARMED
    return bm


# ---------------------------------------------------------------- battery (charge_state numbers)
CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY, CHARGE_FAILED = 1, 2, 3, 4, 5
SEV_EMERGENCY, SEV_CRITICAL = 0, 2


def battery_level(soc: float, failed: bool, low_thr: float, crit_thr: float, emerg_thr: float) -> int:
    """PX4 battery.cpp determineWarning(): state of charge below BAT_EMERGEN_THR /
    BAT_CRIT_THR / BAT_LOW_THR (fractions)."""
    if failed:
        return CHARGE_FAILED
    if soc < emerg_thr:
        return CHARGE_EMERGENCY
    if soc < crit_thr:
        return CHARGE_CRITICAL
    if soc < low_thr:
        return CHARGE_LOW
    return CHARGE_OK


def battery_reaction(level: int, low_bat_act: int) -> tuple[str, str, int]:
    """(action, STATUSTEXT, severity) for a new, worse battery level; action is
    "none", "rtl" or "land"."""
    act = int(low_bat_act)
    if level == CHARGE_LOW:
        return "none", "Low battery level! Return advised", SEV_CRITICAL
    if level == CHARGE_CRITICAL:
        if act in (1, 3):
            return "rtl", "Critical battery level!, executing RTL", SEV_CRITICAL
        if act == 2:
            return "land", "Critical battery level!, landing", SEV_EMERGENCY
        return "none", "Critical battery level!, landing advised", SEV_CRITICAL
    if level == CHARGE_EMERGENCY:
        if act == 1:
            return "rtl", "Dangerous battery level!, executing RTL", SEV_CRITICAL
        if act in (2, 3):
            return "land", "Dangerous battery level!, landing", SEV_EMERGENCY
        return "none", "Dangerous battery level!, please land!", SEV_EMERGENCY
    if level == CHARGE_FAILED:
        return "land", "Battery failure detected", SEV_EMERGENCY
    return "none", "", SEV_CRITICAL


# ---------------------------------------------------------------- STATUSTEXT wording
# The core autopilot speaks ArduPilot; these are dropped on a PX4 vehicle (PX4 announces
# neither mode changes nor mission item progress in text) ...
_DROP_PREFIXES = ("Mode ", "Mission: ", "Reached ", "Takeoff to ", "Takeoff complete", "Landing approach",
                  "Battery 1 ", "Mission complete")
_DROP = {"Landing", "Landed"}


def translate_text(text: str, arm_reason: str, disarm_reason: str) -> str | None:
    """PX4 wording for a core STATUSTEXT, None to drop it, the text itself if unknown
    (e.g. fence/rally messages)."""
    if text in ("Arming motors", "Throttle armed"):
        return f"Armed by {arm_reason}"              # Commander.cpp arm(): "Armed by %s"
    if text in ("Disarming motors", "Throttle disarmed"):
        return f"Disarmed by {disarm_reason}"
    if text.startswith("PreArm: "):
        return "Arming denied: " + text[len("PreArm: "):]
    if text in _DROP or text.startswith(_DROP_PREFIXES):
        return None
    return text
