"""A simulated vehicle that presents itself as PX4 (`--autopilot px4`, `--vehicle KIND:px4`).

Same airframe physics, guidance and mission executor as the ArduPilot personality; what
differs is everything on the wire: HEARTBEAT (MAV_AUTOPILOT_PX4, PX4 base_mode and
main/sub custom_mode, see sitl/autopilot/px4.py), the mission protocol (seq 0 = first
item, sitl/mavlink/px4_mission.py), PX4 parameter names (sitl/mavlink/px4_params.py),
command answers, STATUSTEXT wording, battery and link failsafes, AUTOPILOT_VERSION.

Commands, as src/modules/commander/Commander.cpp handle_command() and
src/modules/navigator/navigator_main.cpp answer them:
- DO_SET_MODE: p1 base_mode (CUSTOM_MODE_ENABLED -> p2 main, p3 sub); refused ->
  TEMPORARILY_REJECTED. NAV_TAKEOFF -> AUTO.TAKEOFF (p7 AMSL, NaN -> MIS_TAKEOFF_ALT);
  NAV_LAND -> AUTO.LAND ("Landing at current position"); NAV_RETURN_TO_LAUNCH -> AUTO.RTL
  ("Returning to launch"); MISSION_START (p1 first item, -1..count-1) -> AUTO.MISSION and
  arms, DENIED without a mission ("Mission start denied! No valid mission").
- DO_REPOSITION: UNSUPPORTED unless p2 is exactly MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (1);
  then AUTO.LOITER, in any mode, at p5/p6/p7 (NaN / INT32_MAX = keep; COMMAND_LONG
  altitude is AMSL, COMMAND_INT follows its frame).
- DO_CHANGE_ALTITUDE: ACCEPTED, switches to AUTO.LOITER; when armed the loiter altitude
  becomes p1, read as AMSL whatever p2 says ("only supports MAV_FRAME_GLOBAL"), about the
  current setpoint (fixed wing) or the stopping point (multicopter).
- DO_LAND_START: jump to the mission landing, CANCELLED if the mission has none.
- ARM_DISARM: refused -> TEMPORARILY_REJECTED; p1 neither 0 nor 1 -> UNSUPPORTED.
- OFFBOARD is accepted only while SET_POSITION_TARGET_GLOBAL_INT keeps coming (within
  COM_OF_LOSS_T = 1 s), and position targets are flown only in OFFBOARD.

Mission progress: MISSION_ITEM_REACHED(seq) per item and MISSION_CURRENT(seq, total,
mission_state) about 1 Hz; like MavlinkMissionManager::send() the last reached item is
repeated with every periodic MISSION_CURRENT. After the last item the vehicle stays in
AUTO.MISSION and loiters there ("Mission finished, loitering"), also a fixed wing.

Divergences: no offboard-loss failsafe; NAV_LOITER_UNLIM as a command is UNSUPPORTED
(Commander has no handler); landing detection / auto-disarm is immediate (PX4 waits
COM_DISARM_LAND); "Takeoff detected" / "Landing detected" (Commander on land-detector
changes) and the "Armed by %s" / "Disarmed by %s" format are from memory of Commander.cpp
(the reason strings "external command", "mission start", "landing" were checked in
arm_disarm_reason_str()), as is the capability list; a fixed wing's AUTO.LAND flies the mission landing
if there is one, else the core's straight-in approach to home; RTL uses RTL_RETURN_ALT
and, for a fixed wing, loiters over home.
"""
from __future__ import annotations

import math
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mav

from .autopilot import px4 as X
from .autopilot.autopilot import MS_COMPLETE, MS_NO_MISSION, _Cursor
from .autopilot.modes import CopterMode, PlaneMode
from .mavlink import telemetry as T
from .mavlink.commands import (ACCEPTED, ARM_DISARM, DENIED, DO_CHANGE_ALTITUDE, DO_LAND_START, DO_REPOSITION,
                               DO_SET_MISSION_CURRENT, DO_SET_MODE, MISSION_START, NAV_LAND, NAV_LOITER_UNLIM, NAV_RTL,
                               NAV_TAKEOFF, TEMP_REJECTED, UNSUPPORTED, Cmd, CommandHandler, whole)
from .mavlink.messages import ACTIVE, CRITICAL, MAV_TYPE_FIXED_WING, MAV_TYPE_QUADROTOR, STANDBY
from .mavlink.px4_mission import INT32_MAX, Px4MissionServer
from .mavlink.px4_params import Px4ParamServer, Px4ParamStore
from .mission_item import frame_alt_to_rel
from .physics import battery as B
from .vehicle import Vehicle

CANCELLED = 6
OFFBOARD_LOSS_S = 1.0        # COM_OF_LOSS_T default
# MISSION_FLOAT | PARAM_FLOAT | MISSION_INT | COMMAND_INT | PARAM_ENCODE_BYTEWISE |
# SET_POSITION_TARGET_GLOBAL_INT | MAVLINK2 | MISSION_FENCE | MISSION_RALLY: what this SITL implements
# of the set PX4's Mavlink::send_autopilot_capabilities() announces
PX4_CAPABILITIES = 1 | 2 | 4 | 8 | 16 | 256 | 8192 | 16384 | 32768
FIRMWARE_VERSION_TYPE_OFFICIAL = 255
PX4_VERSION = (1, 15, 0)     # flight_sw_version = major<<24 | minor<<16 | patch<<8 | type


def make_vehicle(sysid: int, kind: str, geo, xy, unix_usec=lambda t: int(t * 1e6)) -> Vehicle:
    """`kind` is "fixedwing" / "multirotor", optionally suffixed ":px4" or ":ardupilot"."""
    base, _, family = kind.partition(":")
    if family == "px4":
        return Px4Vehicle(sysid, base, geo, xy, unix_usec)
    return Vehicle(sysid, base, geo, xy, unix_usec)


class Px4Vehicle(Vehicle):
    autopilot_family = "px4"

    def __init__(self, sysid: int, kind: str, geo, xy, unix_usec=lambda t: int(t * 1e6)) -> None:
        super().__init__(sysid, kind, geo, xy, unix_usec)
        self.params = Px4ParamStore(self.is_plane)
        self.params.set("MAV_SYS_ID", sysid)
        self.ap.p = self.params
        self.battery = B.BatteryState(capacity_mah=self.params.get("BATT_CAPACITY"))
        self.missions = Px4MissionServer(sysid, self.ap.home_item, self.wire_current)
        self._mission_version = self.missions.version
        self.param_server = Px4ParamServer(sysid, self.params)
        self.commands = Px4CommandHandler(self)
        self.wanted: X.Mode | None = X.M_POSCTL          # PX4 boots in Position mode
        self.ap.mode = X.internal_modes(self.is_plane, X.M_POSCTL)[0]
        self.px4_level = X.CHARGE_OK
        self.pending_takeoff: float | None = None
        self.last_reached = -1
        self.arm_reason = "external command"
        self.disarm_reason = "external command"
        self._offboard_t = -1e9
        self._was_airborne = False

    # ------------------------------------------------------------------ views
    @property
    def px4_mode(self) -> X.Mode:
        m = X.shown_mode(self.is_plane, self.ap.mode, self.wanted)
        if m == X.M_TAKEOFF and self.ap.takeoff_alt is None and self.pending_takeoff is None:
            m = X.M_LOITER                               # takeoff done: PX4 goes to Hold
        return m

    @property
    def charge_state(self) -> int:
        return self.px4_level

    def wire_current(self) -> int:
        return max(self.ap.current - 1, 0)

    def build(self, mid: int, now: float):
        ap = self.ap
        if mid == T.HEARTBEAT:
            mode = self.px4_mode
            if ap.armed:
                status = CRITICAL if ap.in_failsafe else ACTIVE
            else:
                status = STANDBY
            return mav.MAVLink_heartbeat_message(MAV_TYPE_FIXED_WING if self.is_plane else MAV_TYPE_QUADROTOR,
                                                 X.MAV_AUTOPILOT_PX4, X.base_mode(self.is_plane, mode, ap.armed),
                                                 X.encode(mode), status, 3)
        if mid == T.MISSION_CURRENT:
            total = max(len(ap.mission) - 1, 0)
            state = ap.mission_state if total else MS_NO_MISSION
            return mav.MAVLink_mission_current_message(self.wire_current() if total else 0, total, state, 0)
        if mid == T.AUTOPILOT_VERSION:
            major, minor, patch = PX4_VERSION
            sw = (major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_VERSION_TYPE_OFFICIAL
            return mav.MAVLink_autopilot_version_message(PX4_CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                         0, 0, 0x5058340000 + self.sysid, [0] * 18)
        return super().build(mid, now)

    # ------------------------------------------------------------------ modes
    def set_px4_mode(self, mode: X.Mode, now: float, alt: float | None = None) -> bool:
        """Switch to PX4 `mode` (as Commander's user-mode-intention change): False if it cannot run."""
        ap, plane = self.ap, self.is_plane
        internal = X.internal_modes(plane, mode)
        if not internal:
            return False
        if mode == X.M_MISSION and len(ap.mission) <= 1:
            return False                                  # auto_mission_missing
        if mode == X.M_OFFBOARD and now - self._offboard_t > OFFBOARD_LOSS_S:
            return False                                  # no offboard setpoints
        self.pending_takeoff = None
        if mode == X.M_TAKEOFF:
            rel = alt if alt is not None else self.params.get("MIS_TAKEOFF_ALT", 2.5)
            if plane:
                ap.takeoff(rel)
            else:
                ap.set_mode(CopterMode.GUIDED)
                if ap.armed and not ap.kin.airborne:
                    ap.takeoff(rel)
                elif ap.kin.airborne:
                    ap.goto(ap.kin.x, ap.kin.y, max(rel, ap.kin.z))
                else:
                    self.pending_takeoff = rel            # climbs once armed
        elif mode == X.M_LAND and plane:
            if not ap.start_landing_sequence():
                ap.direct_landing()
        else:
            ap.set_mode(internal[0])
        self.wanted = mode
        return True

    def on_armed(self) -> None:
        if self.pending_takeoff is not None and self.px4_mode == X.M_TAKEOFF:
            alt, self.pending_takeoff = self.pending_takeoff, None
            self.ap.takeoff(alt)

    def failsafe(self, action: str) -> None:
        """A PX4 failsafe action on this airframe: "rtl", "land", "hold"."""
        ap = self.ap
        if action == "none" or not ap.armed or not ap.kin.airborne:
            return
        if action == "rtl" and self.px4_mode not in (X.M_RTL, X.M_LAND):
            self.set_px4_mode(X.M_RTL, 0.0)
        elif action == "land" and self.px4_mode != X.M_LAND:
            self.set_px4_mode(X.M_LAND, 0.0)
        elif action == "hold":
            self.set_px4_mode(X.M_LOITER, 0.0)

    # ------------------------------------------------------------------ wire in
    def handle(self, m, now: float) -> list:
        if self.link_down:
            return []
        out = super().handle(m, now)
        pc = self.missions.pending_current
        if pc is not None:
            self.missions.pending_current = None
            if len(self.ap.mission) > 1:
                self.ap.set_current(pc + 1)
            self.last_reached = -1
            out += self._drain_events(now)
        return out

    def _handle_misc(self, m, now: float) -> list:
        t = m.get_type()
        if t == "SET_MODE":
            if m.target_system == self.sysid:
                if m.base_mode & 1:
                    self.set_px4_mode(X.normalise(*X.decode(int(m.custom_mode))), now)
                else:
                    mode = X.from_base_mode(int(m.base_mode))
                    if mode is not None:
                        self.set_px4_mode(mode, now)
            return []
        if t == "MISSION_SET_CURRENT":
            if self._for_us(m) and 0 <= m.seq < len(self.ap.mission) - 1:
                self.ap.set_current(int(m.seq) + 1)
            return []
        if t == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._for_us(m):
                self._offboard_t = now
                if self.px4_mode == X.M_OFFBOARD:
                    return super()._handle_misc(m, now)
            return []
        return super()._handle_misc(m, now)

    # ------------------------------------------------------------------ time
    def tick(self, now: float) -> list:
        out = super().tick(now)
        if self.link_down:
            return out
        k = self.ap.kin
        if k.airborne != self._was_airborne:
            self._was_airborne = k.airborne
            if k.airborne:
                out.append(mav.MAVLink_statustext_message(6, b"Takeoff detected", 0, 0))
            else:
                out.append(mav.MAVLink_statustext_message(6, b"Landing detected", 0, 0))
        if self.last_reached >= 0 and any(msg.get_type() == "MISSION_CURRENT" for msg in out) \
                and not any(msg.get_type() == "MISSION_ITEM_REACHED" for msg in out):
            out.append(mav.MAVLink_mission_item_reached_message(self.last_reached))
        return out

    def step_battery(self, now: float, dt: float) -> None:
        k = self.ap.kin
        cur = B.phase_current("plane" if self.is_plane else "copter", self.ap.armed, k.airborne, k.vz)
        self.battery = B.step(self.battery, cur, dt)
        p = self.params
        level = X.battery_level(self.battery.soc, self.battery.failed, p.get("BAT_LOW_THR"), p.get("BAT_CRIT_THR"),
                                p.get("BAT_EMERGEN_THR"))
        if level > self.px4_level:
            self._battery_worse(level)

    def _battery_worse(self, level: int) -> None:
        self.px4_level = level
        ap = self.ap
        ap.batt_level = level
        ap.battery_failed = level >= X.CHARGE_FAILED
        action, text, sev = X.battery_reaction(level, self.params.get("COM_LOW_BAT_ACT"))
        ap.batt_failsafe = ap.batt_failsafe or action != "none"    # vehicle_status.failsafe
        if text:
            ap._text(text, sev)
        self.failsafe(action)

    def fail_battery(self, now: float) -> None:
        if self.battery.failed:
            return
        self.battery = replace(self.battery, failed=True)
        self._battery_worse(X.CHARGE_FAILED)

    def clear_battery(self, now: float) -> None:
        super().clear_battery(now)
        self.px4_level = X.CHARGE_OK

    def step_link(self, now: float) -> None:
        """Data link loss after COM_DL_LOSS_T, then NAV_DLL_ACT (0 off, 1 hold, 2 RTL, 3 land)."""
        if not self.link_down:
            return
        if self.link_until is not None and now >= self.link_until:
            self.clear_link(now)
            return
        if not self.ap.gcs_failsafe and now - self.link_down_since >= self.params.get("COM_DL_LOSS_T", 10):
            act = int(self.params.get("NAV_DLL_ACT", 0))
            if act == 0:
                return
            self.ap.gcs_failsafe = True
            self.failsafe({1: "hold", 2: "rtl", 3: "land"}.get(act, "rtl"))

    def _drain_events(self, now: float) -> list:
        out = []
        for _ in range(4):                     # reactions below may queue more events
            ev, self.ap.events = self.ap.events, []
            if not ev:
                break
            for e in ev:
                out += self._event(e, now)
        return out

    def _event(self, e: tuple, now: float) -> list:
        kind = e[0]
        if kind == "text":
            text = e[2]
            if text.startswith("Mission complete"):
                return self._mission_finished()
            if text == "Landed" and self.px4_mode == X.M_MISSION:
                self.disarm_reason = "landing"
                return [mav.MAVLink_statustext_message(6, b"Mission finished, landed", 0, 0)]
            if text == "Landed":
                self.disarm_reason = "landing"
            px4 = X.translate_text(text, self.arm_reason, self.disarm_reason)
            if text in ("Disarming motors", "Throttle disarmed"):
                self.disarm_reason = "external command"
            if text in ("Arming motors", "Throttle armed"):
                self.arm_reason = "external command"
            if px4 is None:
                return []
            return [mav.MAVLink_statustext_message(e[1], px4[:50].encode(), 0, 0)]
        if kind == "reached":
            self.last_reached = e[1] - 1
            return [mav.MAVLink_mission_item_reached_message(e[1] - 1)]
        if kind == "current":
            return [self.build(T.MISSION_CURRENT, now)]
        if kind == "home":
            return [self.build(T.HOME_POSITION, now)]
        return []

    def _mission_finished(self) -> list:
        """PX4 stays in AUTO.MISSION and loiters at the last setpoint; the core plane would RTL."""
        ap = self.ap
        if self.is_plane and ap.mode == PlaneMode.RTL:
            ap.mode = PlaneMode.AUTO
            ap.cur = _Cursor(items=ap.mission, index=len(ap.mission), started=True, complete=True)
            ap.mission_state = MS_COMPLETE
        ap.hold = (ap.prev[0], ap.prev[1], ap.prev[2])     # loiter at the last setpoint, not where it turned
        return [mav.MAVLink_statustext_message(6, b"Mission finished, loitering", 0, 0)]


class Px4CommandHandler(CommandHandler):
    def execute(self, c: Cmd, now: float, extra: list) -> int:
        v: Px4Vehicle = self.v           # type: ignore[assignment]
        ap = v.ap
        p1, p2, p3, _ = c.p
        cmd = c.command
        if cmd == ARM_DISARM:
            if not (abs(p1) < 1e-6 or abs(p1 - 1) < 1e-6):
                v.ap._text(f"Unsupported ARM_DISARM param: {p1:.3f}", X.SEV_CRITICAL)
                return UNSUPPORTED
            force = abs(p2 - 21196) < 0.5
            if p1 >= 0.5:
                ok, _ = ap.arm(force)
                if ok:
                    v.on_armed()
                return ACCEPTED if ok else TEMP_REJECTED
            return ACCEPTED if ap.disarm(force) else TEMP_REJECTED
        if cmd == DO_SET_MODE:
            if whole(p1) & 1:
                mode = X.normalise(whole(p2), whole(p3))
                if mode[0] == X.AUTO and mode[1] not in X.SUB_NAMES:
                    ap._text("Unsupported auto mode", X.SEV_CRITICAL)
                    return TEMP_REJECTED
            else:
                mode = X.from_base_mode(whole(p1))
                if mode is None:
                    return ACCEPTED                        # nothing asked: TRANSITION_NOT_CHANGED
            return ACCEPTED if v.set_px4_mode(mode, now) else TEMP_REJECTED
        if cmd == NAV_TAKEOFF:
            alt = None
            if not math.isnan(c.alt) and (c.is_int or c.alt != 0):
                rel = frame_alt_to_rel(c.frame if c.is_int else 0, c.alt, ap.home_amsl)
                alt = rel if rel is not None and rel > 0 else None
            return ACCEPTED if v.set_px4_mode(X.M_TAKEOFF, now, alt) else TEMP_REJECTED
        if cmd == NAV_LAND:
            if v.set_px4_mode(X.M_LAND, now):
                ap._text("Landing at current position")
                return ACCEPTED
            return TEMP_REJECTED
        if cmd == NAV_RTL:
            if v.set_px4_mode(X.M_RTL, now):
                ap._text("Returning to launch")
                return ACCEPTED
            return TEMP_REJECTED
        if cmd == MISSION_START:
            total = len(ap.mission) - 1
            if total <= 0:
                ap._text("Mission start denied! No valid mission", X.SEV_CRITICAL)
                return DENIED
            if math.isnan(p1) or not -1 <= p1 < total:
                return DENIED
            if p1 >= 0:
                ap.current = int(p1) + 1
            if not v.set_px4_mode(X.M_MISSION, now):
                return TEMP_REJECTED
            if not ap.armed:                              # MISSION_START also arms
                v.arm_reason = "mission start"
                ok, _ = ap.arm(False)
                if not ok:
                    return TEMP_REJECTED
            return ACCEPTED
        if cmd == DO_SET_MISSION_CURRENT:
            if not 0 <= p1 < len(ap.mission) - 1:
                return DENIED
            return ACCEPTED if ap.set_current(int(p1) + 1) else DENIED
        if cmd == DO_REPOSITION:
            return self._reposition(c)
        if cmd == DO_CHANGE_ALTITUDE:
            v.set_px4_mode(X.M_LOITER, now)
            if ap.armed and ap.kin.airborne:
                rel = ap.kin.z if math.isnan(p1) else p1 - ap.home_amsl
                if v.is_plane:
                    x, y = ap.nav.bx, ap.nav.by
                else:
                    x, y = ap.kin.x, ap.kin.y
                ap.goto(float(x), float(y), rel)
            return ACCEPTED
        if cmd == DO_LAND_START:
            return ACCEPTED if ap.start_landing_sequence() else CANCELLED
        if cmd == NAV_LOITER_UNLIM:
            return UNSUPPORTED
        return super().execute(c, now, extra)

    def _reposition(self, c: Cmd) -> int:
        v: Px4Vehicle = self.v           # type: ignore[assignment]
        ap = v.ap
        flags = int(c.p[1]) if not math.isnan(c.p[1]) else 0
        if flags != 1:
            return UNSUPPORTED                        # mode switch not requested / unsupported bits
        g = ap.guided if (ap.guided is not None and v.px4_mode == X.M_LOITER) else None
        lat, lon = c.lat, c.lon
        if c.is_int and lat is not None and abs(lat * 1e7 - INT32_MAX) < 1 and abs(lon * 1e7 - INT32_MAX) < 1:
            lat = lon = None
        if lat is not None and not (math.isnan(lat) or math.isnan(lon)):
            x, y = (float(q) for q in v.geo.to_enu(lat, lon))
        elif g is not None:
            x, y = g[0], g[1]
        else:
            x, y = ap.kin.x, ap.kin.y
        if math.isnan(c.alt):
            rel = g[2] if g is not None and lat is None else ap.kin.z
        else:
            rel = frame_alt_to_rel(c.frame if c.is_int else 0, c.alt, ap.home_amsl)
            if rel is None:
                return DENIED
        v.set_px4_mode(X.M_LOITER, 0.0)
        if ap.armed:
            radius = c.p[2] if not math.isnan(c.p[2]) and c.p[2] > 0 else None
            ap.goto(x, y, rel, radius)
        return ACCEPTED
