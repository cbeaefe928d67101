"""Per-vehicle autopilot logic: modes, arming, mission execution, failsafe reactions.

Pure with respect to I/O and time: `update(now, kin)` takes the sim time and the
vehicle's kinematic state and returns the NavTarget that guidance flies. Anything a
pilot should see is queued in `events` as ("text", severity, str), ("reached", seq),
("current",), ("home",) for the MAVLink layer to turn into messages.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..mission_item import (CMD_NAMES, DO_CHANGE_SPEED, DO_JUMP, DO_LAND_START, NAV_CMDS, NAV_LAND,
                            NAV_LOITER_TIME, NAV_LOITER_TURNS, NAV_LOITER_UNLIM,
                            NAV_RETURN_TO_LAUNCH, NAV_TAKEOFF, NAV_WAYPOINT, MissionItem)
from ..geo import Geo
from . import failsafe
from .modes import CopterMode, PlaneMode, mode_name, valid_mode
from .nav import Kind, NavTarget

SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4
MS_NO_MISSION, MS_NOT_STARTED, MS_ACTIVE, MS_PAUSED, MS_COMPLETE = 1, 2, 3, 4, 5


@dataclass
class Kin:
    """Kinematic snapshot of one vehicle (ENU metres about the fleet origin)."""
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    heading: float = 0.0
    airspeed: float = 0.0
    airborne: bool = False
    roll: float = 0.0
    pitch: float = 0.0
    yawspeed: float = 0.0

    @property
    def groundspeed(self) -> float:
        return math.hypot(self.vx, self.vy)


@dataclass
class _Cursor:
    """Where mission execution is: the item list (real or synthetic) and the active item."""
    items: list[MissionItem]
    synthetic: bool = False
    index: int = 1
    started: bool = False
    cmd: int = 0
    bx: float = 0.0
    by: float = 0.0
    alt: float = 0.0
    radius: float = 60.0
    direction: float = 1.0
    hold_s: float = 0.0
    arrived_t: float | None = None
    reached: bool = False
    course: float = 0.0
    complete: bool = False
    angle: float = 0.0          # LOITER_TURNS: angle flown around the centre so far (rad)
    last_bearing: float | None = None


class Autopilot:
    def __init__(self, is_plane: bool, params, geo: Geo, home_xy: tuple[float, float], heading: float = 0.0):
        self.is_plane = is_plane
        self.p = params
        self.geo = geo
        self.home_x, self.home_y = home_xy
        self.home_amsl = geo.alt0
        self.mode: int = PlaneMode.MANUAL if is_plane else CopterMode.STABILIZE
        self.armed = False
        self.events: list[tuple] = []
        self.kin = Kin(x=home_xy[0], y=home_xy[1], heading=heading)
        self.now = 0.0
        self.mission: list[MissionItem] = []
        self.current = 1
        self.cur = _Cursor(items=[])
        self.prev = (home_xy[0], home_xy[1], 0.0)
        self.hold = (home_xy[0], home_xy[1], 0.0)
        self.guided: tuple[float, float, float] | None = None
        self.guided_radius: float | None = None
        self.takeoff_alt: float | None = None    # pending GUIDED / TAKEOFF-mode climb
        self.alt_override: float | None = None   # DO_CHANGE_ALTITUDE: next_WP_loc.alt
        self.speed_override: float | None = None
        self.rtl_phase = "climb"
        self.battery_failed = False
        self.batt_level = 1
        self.batt_failsafe = False
        self.gcs_failsafe = False
        self.mission_state = MS_NO_MISSION
        self.nav = NavTarget(Kind.IDLE, throttle=False)
        self.jumps: dict[int, int] = {}          # DO_JUMP seq -> times run (AP_Mission jump tracking)
        self.rally_source = lambda: []           # stored rally items (MissionItem), set by the vehicle
        self.rtl_target: tuple[float, float, float | None] | None = None   # rally point or home, chosen on RTL entry

    # ------------------------------------------------------------------ helpers
    def _text(self, text: str, sev: int = SEV_INFO) -> None:
        self.events.append(("text", sev, text))

    def _param(self, name: str, default: float) -> float:
        return float(self.p.get(name, default))

    @property
    def cruise(self) -> float:
        if self.speed_override:
            return self.speed_override
        if self.is_plane:
            return self._param("AIRSPEED_CRUISE", 15.0)
        return self._param("WPNAV_SPEED", 1000.0) / 100.0

    @property
    def loiter_radius(self) -> float:
        return abs(self._param("WP_LOITER_RAD", 60.0)) or 60.0

    @property
    def in_failsafe(self) -> bool:
        return self.batt_failsafe or self.gcs_failsafe or self.battery_failed

    @property
    def landed_state(self) -> int:
        k = self.kin
        if not k.airborne:
            return LANDED_ON_GROUND
        if self.nav.kind == Kind.TAKEOFF:
            return LANDED_TAKEOFF
        if self.nav.kind == Kind.LAND:
            return LANDED_LANDING
        return LANDED_IN_AIR

    def _here(self, alt: float | None = None) -> tuple[float, float, float]:
        return (self.kin.x, self.kin.y, self.kin.z if alt is None else alt)

    def _item_xy(self, it: MissionItem) -> tuple[float, float]:
        if it.has_position:
            return self.geo.from_e7(it.x, it.y)
        return self.kin.x, self.kin.y

    def home_e7(self) -> tuple[int, int]:
        return self.geo.to_e7(self.home_x, self.home_y)

    def home_item(self) -> MissionItem:
        lat, lon = self.home_e7()
        return MissionItem(0, 0, NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, lat, lon, self.home_amsl)

    def land_start_index(self) -> int | None:
        for it in self.mission[1:]:
            if it.command == DO_LAND_START:
                return it.seq
        return None

    # ------------------------------------------------------------------ modes & arming
    def set_mode(self, mode: int, reason: str = "GCS") -> bool:
        if not valid_mode(self.is_plane, mode):
            return False
        if not self.is_plane and mode == CopterMode.AUTO_RTL:
            return False      # only entered from a mission RTL item here (see report)
        changed = mode != self.mode
        self.mode = int(mode)
        self.hold = self._here()
        self.alt_override = None
        self.takeoff_alt = None
        if self.is_plane and mode == PlaneMode.TAKEOFF:
            self.takeoff_alt = self._param("TKOFF_ALT", 50.0)
        if mode == (CopterMode.GUIDED if not self.is_plane else PlaneMode.GUIDED):
            self.guided = None
        if mode == (PlaneMode.RTL if self.is_plane else CopterMode.RTL):
            self.rtl_phase = "climb"
            self.rtl_target = self.best_rally_or_home()
            self.cur = _Cursor(items=[]) if not self.cur.synthetic else self.cur
        if mode == (PlaneMode.AUTO if self.is_plane else CopterMode.AUTO):
            self.cur = _Cursor(items=self.mission, index=max(self.current, 1))
            self.prev = self._here()
            if self.mission_state != MS_NO_MISSION:
                self.mission_state = MS_ACTIVE
        elif self.mission_state == MS_ACTIVE:
            self.mission_state = MS_PAUSED
        if changed:
            self._text(f"Mode {mode_name(self.is_plane, mode)}")
            self.events.append(("current",))
        return True

    def prearm_ok(self) -> bool:
        """The pre-arm checks we model: a healthy battery above its low/critical failsafe
        (AP_BattMonitor::arming_checks)."""
        return not self.battery_failed and self.batt_level < 2

    def arm(self, force: bool = False) -> tuple[bool, str]:
        if self.armed:
            return True, ""
        if self.battery_failed and not force:
            self._text("PreArm: Battery 1 unhealthy", SEV_CRITICAL)
            return False, "battery"
        if self.batt_level >= 2 and not force:
            self._text("PreArm: Battery 1 low voltage failsafe", SEV_CRITICAL)
            return False, "battery"
        self.armed = True
        if not self.kin.airborne:
            # ArduPilot sets home to the current location when it arms
            self.home_x, self.home_y = self.kin.x, self.kin.y
            self.events.append(("home",))
        self._text("Throttle armed" if self.is_plane else "Arming motors")
        if self.mode == (PlaneMode.AUTO if self.is_plane else CopterMode.AUTO):
            self.set_mode(self.mode)
        return True, ""

    def disarm(self, force: bool = False) -> bool:
        if not self.armed:
            return True
        if self.kin.airborne and not force:
            return False
        self.armed = False
        self._text("Throttle disarmed" if self.is_plane else "Disarming motors")
        return True

    def best_rally_or_home(self) -> tuple[float, float, float | None]:
        """AP_Rally::calc_best_rally_or_home_location: the nearest rally point; home instead
        when RALLY_INCL_HOME and home is nearer, or when every rally point is further than
        RALLY_LIMIT_KM and home is nearer. Returns (x, y, rel alt or None for the mode's own)."""
        home = (self.home_x, self.home_y, None)
        best, best_d = None, float("inf")
        for it in self.rally_source():
            x, y = self.geo.from_e7(it.x, it.y)
            d = math.hypot(float(x) - self.kin.x, float(y) - self.kin.y)
            if d < best_d:
                best, best_d = (float(x), float(y), it.rel_alt(self.home_amsl)), d
        if best is None:
            return home
        d_home = math.hypot(self.home_x - self.kin.x, self.home_y - self.kin.y)
        limit = self._param("RALLY_LIMIT_KM", 0.3) * 1000.0
        if self._param("RALLY_INCL_HOME", 0.0 if self.is_plane else 1.0) >= 0.5 and d_home < best_d:
            return home
        if limit > 0 and best_d > limit and d_home < best_d:
            return home
        return best

    # ------------------------------------------------------------------ commands from the MAVLink layer
    def set_current(self, seq: int, reset: bool = False) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT (p2 = 1 also resets jump counters)."""
        if not 0 <= seq < max(len(self.mission), 1) or (seq == 0 and len(self.mission) <= 1):
            return False
        if reset:
            self.jumps = {}
        self.current = max(seq, 1) if len(self.mission) > 1 else seq
        auto = PlaneMode.AUTO if self.is_plane else CopterMode.AUTO
        if self.mode in (auto, CopterMode.AUTO_RTL if not self.is_plane else auto) and self.armed:
            if self.mode != auto:
                self.mode = auto
            self.cur = _Cursor(items=self.mission, index=self.current)
            self.prev = self._here()
            self.mission_state = MS_ACTIVE
        elif self.mission_state == MS_COMPLETE:
            self.mission_state = MS_NOT_STARTED      # AP_Mission: a completed mission becomes stopped
        self.events.append(("current",))
        return True

    def set_mission(self, items: list[MissionItem]) -> None:
        """A new mission was accepted: keep the current index (ArduPilot does)."""
        self.mission = list(items)
        self.jumps = {}
        if len(self.mission) <= 1:
            self.current = 0
            self.mission_state = MS_NO_MISSION
        else:
            if not 1 <= self.current < len(self.mission):
                self.current = 1
            if self.mission_state in (MS_NO_MISSION, MS_COMPLETE):
                self.mission_state = MS_NOT_STARTED
        if self.cur.items is not self.mission and not self.cur.synthetic:
            if self.mode == (PlaneMode.AUTO if self.is_plane else CopterMode.AUTO):
                idx = self.current if self.mission_state != MS_NO_MISSION else 1
                self.cur = _Cursor(items=self.mission, index=idx)
        self.events.append(("current",))

    def change_altitude(self, rel_alt: float) -> None:
        """DO_CHANGE_ALTITUDE, ArduPlane semantics: overwrite the altitude of the current
        target (next_WP_loc) only; the next waypoint brings its own altitude back."""
        self.alt_override = rel_alt
        if self.guided is not None:
            self.guided = (self.guided[0], self.guided[1], rel_alt)

    def takeoff(self, alt: float) -> bool:
        if self.is_plane:
            self.set_mode(PlaneMode.TAKEOFF)
            self.takeoff_alt = alt if alt > 0 else self._param("TKOFF_ALT", 50.0)
            return True
        if self.mode != CopterMode.GUIDED or not self.armed or self.kin.airborne:
            return False
        self.takeoff_alt = alt
        self.guided = (self.kin.x, self.kin.y, alt)
        self._text(f"Takeoff to {alt:.0f}m")
        return True

    def goto(self, x: float, y: float, alt: float, radius: float | None = None) -> None:
        self.guided = (x, y, alt)
        self.guided_radius = radius
        self.alt_override = None

    def start_landing_sequence(self) -> bool:
        """Jump to DO_LAND_START (ArduPilot jump_to_landing_sequence)."""
        idx = self.land_start_index()
        if idx is None:
            return False
        self.current = idx
        self.set_mode(PlaneMode.AUTO if self.is_plane else CopterMode.AUTO)
        self.cur = _Cursor(items=self.mission, index=idx)
        self.prev = self._here()
        self.events.append(("current",))
        return True

    def direct_landing(self) -> None:
        """No landing sequence: approach fix 400 m from home on our side, 30 m, then land at home."""
        dx, dy = self.kin.x - self.home_x, self.kin.y - self.home_y
        d = math.hypot(dx, dy)
        ux, uy = (dx / d, dy / d) if d > 1 else (0.0, -1.0)
        fx, fy = self.home_x + 400 * ux, self.home_y + 400 * uy
        alt = min(max(self.kin.z, 20.0), 30.0)
        flat, flon = self.geo.to_e7(fx, fy)
        hlat, hlon = self.home_e7()
        items = [self.home_item(),
                 MissionItem(-1, 3, NAV_WAYPOINT, x=flat, y=flon, z=alt),
                 MissionItem(-1, 3, NAV_LAND, x=hlat, y=hlon, z=0.0)]
        self.set_mode(PlaneMode.RTL, "failsafe")
        self.cur = _Cursor(items=items, synthetic=True, index=1)
        self.prev = self._here()
        self._text("Landing approach to home", SEV_NOTICE)

    def apply_action(self, action: str) -> None:
        if action == "none" or not self.armed:
            return
        if not self.is_plane:
            if action == "rtl":
                self.set_mode(CopterMode.RTL, "failsafe")
            else:
                self.set_mode(CopterMode.LAND, "failsafe")
            return
        if action == "rtl":
            self.set_mode(PlaneMode.RTL, "failsafe")
        elif action == "land":
            if not self.start_landing_sequence():
                self.set_mode(PlaneMode.RTL, "failsafe")
        elif action == "forced_land":
            if not self.start_landing_sequence():
                self.direct_landing()

    def on_battery_level(self, level: int, action_low: int, action_crt: int) -> None:
        """Battery monitor reported a new level (charge_state)."""
        if level == self.batt_level:
            return
        worse = level > self.batt_level
        self.batt_level = level
        self.battery_failed = level >= 5
        if not worse:
            if level <= 1:
                self.batt_failsafe = False
            return
        if level >= 2:
            self.batt_failsafe = True
        if self.kin.airborne:
            self.apply_action(failsafe.battery_action(self.is_plane, level, action_low, action_crt))

    # ------------------------------------------------------------------ the loop
    def update(self, now: float, kin: Kin) -> NavTarget:
        self.now, self.kin = now, kin
        if not self.armed:
            self.nav = NavTarget(Kind.IDLE, kin.x, kin.y, kin.x, kin.y, throttle=False)
            return self.nav
        self.nav = self._plane() if self.is_plane else self._copter()
        return self.nav

    def _tgt(self, kind: Kind, b: tuple[float, float, float], a: tuple | None = None, **kw) -> NavTarget:
        a = a or b
        alt = b[2] if self.alt_override is None or kind in (Kind.LAND, Kind.TAKEOFF) else self.alt_override
        return NavTarget(kind, a[0], a[1], b[0], b[1], alt, a[2], kw.pop("radius", self.loiter_radius),
                         kw.pop("direction", 1.0), kw.pop("speed", self.cruise), kw.pop("course", self.kin.heading))

    def _plane(self) -> NavTarget:
        m, k = self.mode, self.kin
        if m == PlaneMode.AUTO:
            return self._auto()
        if m == PlaneMode.RTL:
            if self.cur.synthetic:
                return self._auto()
            alt_cm = self._param("ALT_HOLD_RTL", 10000.0)
            alt = self.hold[2] if alt_cm < 0 else alt_cm / 100.0
            tx, ty, talt = self.rtl_target or (self.home_x, self.home_y, None)
            return self._tgt(Kind.LOITER, (tx, ty, alt if talt is None else talt))
        if m in (PlaneMode.LOITER, PlaneMode.CIRCLE):
            return self._tgt(Kind.LOITER, self.hold)
        if m == PlaneMode.GUIDED:
            g = self.guided or self.hold
            r = self.guided_radius or self.loiter_radius
            return self._tgt(Kind.LOITER, g, radius=r)
        if m == PlaneMode.TAKEOFF:
            if self.takeoff_alt is not None:
                if k.z >= self.takeoff_alt - 1.0:
                    self._text(f"Takeoff complete at {k.z:.2f}m")
                    self.hold = self._here(self.takeoff_alt)
                    self.takeoff_alt = None
                else:
                    return self._tgt(Kind.TAKEOFF, (k.x, k.y, self.takeoff_alt), course=self.hold_course())
            return self._tgt(Kind.LOITER, self.hold)
        # MANUAL / FBWA / ...: no pilot here, hold wings level, heading and altitude
        if not k.airborne:
            return NavTarget(Kind.IDLE, k.x, k.y, k.x, k.y)
        far = (self.hold[0] + 1e4 * math.sin(k.heading), self.hold[1] + 1e4 * math.cos(k.heading), self.hold[2])
        return self._tgt(Kind.LEG, far, a=self.hold)

    def hold_course(self) -> float:
        return self.kin.heading if self.kin.airborne else self._course0

    @property
    def _course0(self) -> float:
        return self.kin.heading

    def _copter(self) -> NavTarget:
        m, k = self.mode, self.kin
        if m in (CopterMode.AUTO, CopterMode.AUTO_RTL):
            return self._auto()
        if m == CopterMode.GUIDED:
            if self.takeoff_alt is not None:
                if k.z >= self.takeoff_alt - 0.5:
                    self._text(f"Reached takeoff altitude {k.z:.0f}m")
                    self.takeoff_alt = None
                else:
                    return self._tgt(Kind.TAKEOFF, (self.guided or self.hold)[:2] + (self.takeoff_alt,))
            if self.guided is not None:
                return self._tgt(Kind.LEG, self.guided)
            return self._hover()
        if m == CopterMode.LAND:
            return self._land_copter(self.hold)
        if m == CopterMode.RTL:
            return self._copter_rtl()
        return self._hover()

    def _hover(self) -> NavTarget:
        if not self.kin.airborne:
            return NavTarget(Kind.IDLE, self.kin.x, self.kin.y, self.kin.x, self.kin.y)
        return self._tgt(Kind.LOITER, self.hold)

    def _land_copter(self, at: tuple[float, float, float], seq: int | None = None) -> NavTarget:
        k = self.kin
        if not k.airborne and k.z <= 0.01:
            if seq is not None and seq >= 0:
                self.events.append(("reached", seq))
            self._text("Landed")
            self.disarm(force=True)
            return NavTarget(Kind.IDLE, k.x, k.y, k.x, k.y, throttle=False)
        return self._tgt(Kind.LAND, (at[0], at[1], 0.0))

    def _copter_rtl(self, seq: int | None = None) -> NavTarget:
        k = self.kin
        hx, hy, _ = self.rtl_target or (self.home_x, self.home_y, None)
        rtl_alt = max(self._param("RTL_ALT", 1500.0) / 100.0, 0.0)
        if not k.airborne and self.rtl_phase != "land":
            self.rtl_phase = "land"
        if self.rtl_phase == "climb":
            tgt = max(rtl_alt, self.hold[2])
            self.hold = (self.hold[0], self.hold[1], tgt)
            if k.z >= tgt - 1.0:
                self.rtl_phase = "return"
            return self._tgt(Kind.LOITER, self.hold)
        if self.rtl_phase == "return":
            home = (hx, hy, self.hold[2])
            if math.hypot(k.x - hx, k.y - hy) < 2.0:
                self.rtl_phase = "land"
            return self._tgt(Kind.LEG, home)
        return self._land_copter((hx, hy, 0.0), seq=seq)

    # ------------------------------------------------------------------ mission execution
    def _start(self, c: _Cursor) -> None:
        """Run DO items up to the next NAV item and set it up (AP_Mission::advance_current_nav_cmd)."""
        idx = max(c.index, 1)
        first_jump = None
        while idx < len(c.items) and c.items[idx].command not in NAV_CMDS:
            it = c.items[idx]
            if it.command == DO_JUMP and not c.synthetic:
                # AP_Mission::get_next_cmd: p1 target, p2 repeat count (-1 forever); a jump
                # reached twice in one search with no NAV item in between is an endless loop
                if first_jump == idx:
                    idx = len(c.items)
                    break
                first_jump = idx if first_jump is None else first_jump
                target, times = int(it.param1), int(it.param2)
                run = self.jumps.get(idx, 0)
                if 1 <= target < len(c.items) and (times == -1 or run < times):
                    if times != -1:
                        self.jumps[idx] = run + 1
                        self._text(f"Mission: {idx} Jump {run + 1}/{times}")
                    idx = target
                else:
                    idx += 1
                continue
            if not c.synthetic:
                self._text(f"Mission: {idx} {CMD_NAMES.get(it.command, str(it.command))}")
            if it.command == DO_CHANGE_SPEED and it.param2 > 0:
                self.speed_override = it.param2
            idx += 1
        c.index, c.started, c.arrived_t, c.reached = idx, True, None, False
        if idx >= len(c.items):
            c.complete = True
            if not c.synthetic:
                self.mission_state = MS_COMPLETE
                self.events.append(("current",))
                flying = self.kin.airborne and self.armed
                self._text("Mission complete" + (", changing mode to RTL" if self.is_plane and flying else ""))
                if self.is_plane and flying:
                    self.set_mode(PlaneMode.RTL, "mission end")
                else:
                    self.hold = self._here()
                if not self.is_plane and self.mode == CopterMode.AUTO_RTL:
                    self.mode = CopterMode.AUTO
            return
        it = c.items[idx]
        if not c.synthetic:
            self.current = idx
            self.mission_state = MS_ACTIVE
            self.events.append(("current",))
            self._text(f"Mission: {idx} {CMD_NAMES.get(it.command, str(it.command))}")
        self.alt_override = None
        c.cmd = it.command
        c.bx, c.by = self._item_xy(it)
        c.alt = it.rel_alt(self.home_amsl)
        c.course = self.kin.heading
        c.direction = 1.0
        c.radius = self.loiter_radius
        c.hold_s = 0.0
        if it.command == NAV_TAKEOFF:
            c.bx, c.by = self.kin.x, self.kin.y
            self._text(f"Takeoff to {c.alt:.0f}m")
        elif it.command in (NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LOITER_TURNS):
            if not it.has_position:
                c.alt = self.kin.z if c.alt == 0 else c.alt
            if abs(it.param3) > 0.5:
                c.radius, c.direction = abs(it.param3), (1.0 if it.param3 > 0 else -1.0)
            if it.command == NAV_LOITER_TIME:
                c.hold_s = max(it.param1, 0.0)
            elif it.command == NAV_LOITER_TURNS:
                if not self.is_plane and abs(it.param3) <= 0.5:
                    c.radius = 0.0            # ArduCopter: radius 0 turns in place
                c.hold_s = max(it.param1, 0.0) * 2 * math.pi   # angle to fly, rad
                c.angle, c.last_bearing = 0.0, None
        elif it.command == NAV_WAYPOINT:
            c.hold_s = 0.0 if self.is_plane else max(it.param1, 0.0)
        elif it.command == NAV_LAND:
            c.alt = 0.0
            if self.is_plane:
                self._text(f"Landing approach start at {self.prev[2]:.1f}m", SEV_NOTICE)
            else:
                self._text("Landing", SEV_NOTICE)
        elif it.command == NAV_RETURN_TO_LAUNCH:
            if self.is_plane:
                self.set_mode(PlaneMode.RTL, "mission")
            else:
                # ArduCopter ModeAuto::do_RTL: RTL as a sub-mode of AUTO, reported as AUTO_RTL (27)
                self.mode = CopterMode.AUTO_RTL
                self.rtl_phase = "climb"
                self.hold = self._here()
                self.rtl_target = self.best_rally_or_home()

    def _advance(self, c: _Cursor, seq: int, msg: str | None = None) -> None:
        if not c.synthetic:
            self.events.append(("reached", seq))
            if msg:
                self._text(msg)
        c.index = seq + 1
        c.started = False

    def _auto(self) -> NavTarget:
        c, k = self.cur, self.kin
        if not c.items:
            c.items = self.mission
        if not c.started:
            self._start(c)
            if self.cur is not c:      # the item changed mode (RTL item, mission end)
                return self._plane() if self.is_plane else self._copter()
        if c.complete or c.index >= len(c.items):
            if self.is_plane:
                return self._tgt(Kind.LOITER, self.hold)
            return self._hover()
        if self.mode not in (PlaneMode.AUTO, PlaneMode.RTL) if self.is_plane else self.mode not in (CopterMode.AUTO,
                                                                                                  CopterMode.AUTO_RTL):
            return self._plane() if self.is_plane else self._copter()
        seq = c.index
        tgt = (c.bx, c.by, c.alt)
        d = math.hypot(k.x - c.bx, k.y - c.by)
        if c.cmd == NAV_TAKEOFF:
            done = k.z >= c.alt - (1.0 if self.is_plane else 0.5)
            if done:
                self.prev = self._here(c.alt)
                self._text(f"Takeoff complete at {k.z:.2f}m" if self.is_plane else f"Reached command #{seq}")
                self._advance(c, seq)
                return self._auto()
            return self._tgt(Kind.TAKEOFF, tgt, course=c.course)
        if c.cmd == NAV_WAYPOINT:
            if self.is_plane:
                ax, ay = self.prev[0], self.prev[1]
                L = math.hypot(c.bx - ax, c.by - ay)
                along = ((k.x - ax) * (c.bx - ax) + (k.y - ay) * (c.by - ay)) / L if L > 1 else 0.0
                arrived = d <= self._param("WP_RADIUS", 20.0) or (L > 1 and along >= L)
            else:
                arrived = math.hypot(d, k.z - c.alt) <= self._param("WPNAV_RADIUS", 200.0) / 100.0
            if arrived and c.arrived_t is None:
                c.arrived_t = self.now
            if c.arrived_t is not None and self.now - c.arrived_t >= c.hold_s:
                self.prev = tgt
                self._advance(c, seq, f"Reached waypoint #{seq} dist {d:.0f}m" if self.is_plane
                              else f"Reached command #{seq}")
                return self._auto()
            if not self.is_plane and c.arrived_t is not None:
                return self._tgt(Kind.LOITER, tgt)
            return self._tgt(Kind.LEG, tgt, a=self.prev)
        if c.cmd == NAV_LOITER_TURNS:
            return self._loiter_turns(c, seq, d)
        if c.cmd == NAV_RETURN_TO_LAUNCH and not self.is_plane:
            nt = self._copter_rtl(seq=-1 if c.synthetic else seq)
            if not self.armed:
                self._landed_in_mission(c, seq)
            return nt
        if c.cmd in (NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LOITER_TURNS):
            arrived = d <= (c.radius + 15.0 if self.is_plane else 2.0)
            if arrived and c.arrived_t is None:
                c.arrived_t = self.now
                if c.cmd == NAV_LOITER_UNLIM and not c.synthetic and not c.reached:
                    # deviation: ArduPilot never "reaches" LOITER_UNLIM; we report arrival once so a planner sees it on station
                    c.reached = True
                    self.events.append(("reached", seq))
            if c.cmd != NAV_LOITER_UNLIM and c.arrived_t is not None and self.now - c.arrived_t >= c.hold_s:
                self.prev = tgt
                self._advance(c, seq, f"Reached waypoint #{seq}")
                return self._auto()
            return self._tgt(Kind.LOITER, tgt, radius=c.radius, direction=c.direction)
        if c.cmd == NAV_LAND:
            if self.is_plane:
                if not k.airborne and k.airspeed < 0.5 and self.now > 0:
                    if not c.synthetic:
                        self.events.append(("reached", seq))
                    self._text("Landed")
                    self.disarm(force=True)
                    self._landed_in_mission(c, seq)
                    return NavTarget(Kind.IDLE, k.x, k.y, k.x, k.y, throttle=False)
                return self._tgt(Kind.LAND, (c.bx, c.by, 0.0), a=self.prev,
                                 speed=max(self._param("AIRSPEED_MIN", 10.0) + 2.0, 0.8 * self.cruise))
            nt = self._land_copter((c.bx, c.by, 0.0), seq=-1 if c.synthetic else seq)
            if not self.armed:
                self._landed_in_mission(c, seq)
            return nt
        # unknown NAV command: skip it
        self._advance(c, seq)
        return self._auto()

    def _landed_in_mission(self, c: _Cursor, seq: int) -> None:
        """Landed on a mission item (NAV_LAND, copter RTL): the item is done; move on so a
        mission that ends here reports MISSION_STATE_COMPLETE (ArduCopter verify_land /
        verify_RTL then exit_mission; see the report for ArduPlane)."""
        if c.synthetic:
            c.complete = True
            return
        c.index, c.started = seq + 1, False
        self._start(c)

    def _loiter_turns(self, c: _Cursor, seq: int, d: float) -> NavTarget:
        """NAV_LOITER_TURNS p1 turns, p3 radius (sign = direction): counts the angle flown
        around the centre once on the circle (ArduPlane verify_loiter_turns sums the heading
        change; ArduCopter flies AC_Circle at CIRCLE_RATE, default 20 deg/s)."""
        k = self.kin
        R = c.radius
        bearing = math.atan2(k.x - c.bx, k.y - c.by)
        if self.is_plane:
            if c.arrived_t is None and d <= R + 15.0:
                c.arrived_t = self.now
            if c.arrived_t is not None:
                if c.last_bearing is not None:
                    c.angle += abs((bearing - c.last_bearing + math.pi) % (2 * math.pi) - math.pi)
                c.last_bearing = bearing
            target = self._tgt(Kind.LOITER, (c.bx, c.by, c.alt), radius=R, direction=c.direction)
        else:
            if c.arrived_t is None:
                ux, uy = ((k.x - c.bx) / d, (k.y - c.by) / d) if d > 1.0 else (0.0, 1.0)
                edge = (c.bx + R * ux, c.by + R * uy, c.alt)
                if math.hypot(k.x - edge[0], k.y - edge[1]) <= 2.0 and abs(k.z - c.alt) <= 2.0:
                    c.arrived_t, c.last_bearing = self.now, math.atan2(ux, uy)
                    c.course = self.now            # last angle update time
                return self._tgt(Kind.LEG, edge)
            rate = math.radians(self._param("CIRCLE_RATE", 20.0))
            if R >= 1.0:
                rate = min(rate, self.cruise / R)
            c.angle += rate * max(self.now - c.course, 0.0)
            c.course = self.now
            th = c.last_bearing + c.direction * c.angle
            target = self._tgt(Kind.LEG, (c.bx + R * math.sin(th), c.by + R * math.cos(th), c.alt))
        if c.angle >= c.hold_s:
            self.prev = (c.bx, c.by, c.alt)
            self._advance(c, seq, f"Reached command #{seq}" if not self.is_plane else f"Reached waypoint #{seq}")
            return self._auto()
        return target
