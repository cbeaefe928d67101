"""Command microservice, vehicle side: COMMAND_LONG / COMMAND_INT -> COMMAND_ACK
(+ any messages the command triggers), with duplicate detection on resends.

Returns ArduPilot's answers: UNSUPPORTED for commands it has no handler for
(ArduCopter and DO_CHANGE_ALTITUDE), DENIED/FAILED where it refuses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..autopilot.modes import CopterMode, PlaneMode
from ..faults import FAULTS
from ..mission_item import frame_alt_to_rel
from . import telemetry as T

ACCEPTED, TEMP_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4

(NAV_LOITER_UNLIM, NAV_RTL, NAV_LAND, NAV_TAKEOFF, DO_SET_MODE, DO_CHANGE_SPEED, DO_SET_HOME,
 DO_CHANGE_ALTITUDE, DO_LAND_START, DO_REPOSITION, DO_SET_MISSION_CURRENT, MISSION_START, ARM_DISARM,
 GET_HOME_POSITION, INJECT_FAILURE, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE, REQUEST_CAPABILITIES) = (
    17, 20, 21, 22, 176, 178, 179, 186, 189, 192, 224, 300, 400, 410, 420, 511, 512, 520)
FORCE_MAGIC = 21196
FAILURE_UNIT_BATTERY, FAILURE_UNIT_MAVLINK = 100, 105
FAILURE_OK, FAILURE_OFF = 0, 1


class NotANumber(ValueError):
    """A parameter the command needs as a number is NaN: the command is DENIED."""


def number(x: float) -> float:
    if math.isnan(x):
        raise NotANumber
    return x


def whole(x: float) -> int:
    """A parameter the autopilot casts to an integer (mode, seq, message id)."""
    return int(number(x))


INT32_MAX = 2**31 - 1


def on_earth(lat: float | None, lon: float | None) -> bool:
    """ArduPilot's check_latlng: a position the vehicle could fly to."""
    return lat is None or (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0)


@dataclass
class Cmd:
    """COMMAND_LONG and COMMAND_INT in one shape; lat/lon in degrees (None if absent)."""
    command: int
    p: tuple[float, ...]          # param1..param4
    lat: float | None
    lon: float | None
    alt: float
    frame: int
    confirmation: int
    is_int: bool

    @staticmethod
    def from_msg(m) -> "Cmd":
        if m.get_type() == "COMMAND_INT":
            # INT32_MAX is COMMAND_INT's "not set" (PX4 reads it as NaN: keep the current position)
            has = (m.x != 0 or m.y != 0) and INT32_MAX not in (m.x, m.y)
            return Cmd(m.command, (m.param1, m.param2, m.param3, m.param4),
                       m.x * 1e-7 if has else None, m.y * 1e-7 if has else None, m.z, m.frame, 0, True)
        has = not (math.isnan(m.param5) or math.isnan(m.param6)) and (m.param5 != 0 or m.param6 != 0)
        return Cmd(m.command, (m.param1, m.param2, m.param3, m.param4),
                   m.param5 if has else None, m.param6 if has else None, m.param7, 3, m.confirmation, False)

    def key(self) -> tuple:
        return (self.command, self.p, self.lat, self.lon, self.alt)

    def sane(self) -> bool:
        """No infinities (NaN may mean "unset", infinity never does) and a position on Earth."""
        return not any(math.isinf(q) for q in (*self.p, self.alt)) and on_earth(self.lat, self.lon)


class CommandHandler:
    def __init__(self, vehicle) -> None:
        self.v = vehicle
        self._last: dict[tuple[int, int], tuple[tuple, int]] = {}

    def handle(self, m, now: float) -> list:
        if m.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            return []
        if m.target_system not in (self.v.sysid, 0) or m.target_component not in (1, 0):
            return []
        src = (m.get_srcSystem(), m.get_srcComponent())
        c = Cmd.from_msg(m)
        extra: list = []
        last = self._last.get(src)
        if c.confirmation > 0 and last is not None and last[0] == c.key():
            result = last[1]                      # duplicate resend: ACK again, do not re-execute
        else:
            try:
                result = self.execute(c, now, extra) if c.sane() else DENIED
            except NotANumber:
                result, extra = DENIED, []
            if result == UNSUPPORTED and FAULTS.wrong_ack_result:
                result = ACCEPTED                 # test-only fault: claims to have done it
            self._last[src] = (c.key(), result)
        ack = mav.MAVLink_command_ack_message(c.command, result, 0, 0, src[0], src[1])
        return [ack] + extra

    # ------------------------------------------------------------------
    def execute(self, c: Cmd, now: float, extra: list) -> int:
        v, ap = self.v, self.v.ap
        plane = v.is_plane
        p1, p2, p3, p4 = c.p
        cmd = c.command
        if cmd == ARM_DISARM:
            force = abs(p2 - FORCE_MAGIC) < 0.5
            if p1 >= 0.5:
                ok, _ = ap.arm(force)
                return ACCEPTED if ok else DENIED
            return ACCEPTED if ap.disarm(force) else DENIED
        if cmd == DO_SET_MODE:
            return ACCEPTED if ap.set_mode(whole(p2)) else DENIED
        if cmd == NAV_TAKEOFF:
            if plane:
                return ACCEPTED if ap.takeoff(number(c.alt)) else DENIED
            return ACCEPTED if ap.takeoff(number(c.alt)) else FAILED
        if cmd == NAV_LOITER_UNLIM:
            return ACCEPTED if ap.set_mode(PlaneMode.LOITER if plane else CopterMode.LOITER) else FAILED
        if cmd == NAV_RTL:
            return ACCEPTED if ap.set_mode(PlaneMode.RTL if plane else CopterMode.RTL) else FAILED
        if cmd == NAV_LAND:
            if plane:
                return ACCEPTED if ap.start_landing_sequence() else DENIED
            return ACCEPTED if ap.set_mode(CopterMode.LAND) else FAILED
        if cmd == DO_LAND_START:
            return ACCEPTED if ap.start_landing_sequence() else FAILED
        if cmd == MISSION_START:
            if len(ap.mission) <= 1:
                return FAILED
            if not plane and not ap.armed:
                return FAILED
            if p1 >= 1:
                ap.current = whole(p1)
            return ACCEPTED if ap.set_mode(PlaneMode.AUTO if plane else CopterMode.AUTO) else FAILED
        if cmd == DO_SET_MISSION_CURRENT:
            # GCS_MAVLINK::handle_command_do_set_mission_current: p2 = 1 resets the mission's
            # jump counters; a bad seq is FAILED; success volunteers MISSION_CURRENT
            return ACCEPTED if ap.set_current(whole(p1), reset=p2 == 1) else FAILED
        if cmd == DO_CHANGE_ALTITUDE:
            if not plane:
                return UNSUPPORTED          # ArduCopter has no handler for it
            rel = frame_alt_to_rel(whole(p2), number(p1), ap.home_amsl)
            if rel is None:
                return DENIED
            ap.change_altitude(rel)
            return ACCEPTED
        if cmd == DO_REPOSITION:
            return self._reposition(c)
        if cmd == DO_CHANGE_SPEED:
            if p2 > 0:
                ap.speed_override = float(p2)
            return ACCEPTED
        if cmd == DO_SET_HOME:
            if p1 >= 0.5:
                ap.home_x, ap.home_y = ap.kin.x, ap.kin.y
            elif c.lat is not None:
                ap.home_x, ap.home_y = v.geo.to_enu(c.lat, c.lon)
                ap.home_x, ap.home_y = float(ap.home_x), float(ap.home_y)
            else:
                return DENIED
            ap.events.append(("home",))
            return ACCEPTED
        if cmd == SET_MESSAGE_INTERVAL:
            return ACCEPTED if v.telemetry.set_interval(whole(p1), number(p2), now) else DENIED
        if cmd == REQUEST_MESSAGE:
            msg = v.build(whole(p1), now)
            if msg is None:
                return DENIED
            extra.append(msg)
            return ACCEPTED
        if cmd == REQUEST_CAPABILITIES:
            extra.append(v.build(T.AUTOPILOT_VERSION, now))
            return ACCEPTED
        if cmd == GET_HOME_POSITION:
            extra.append(v.build(T.HOME_POSITION, now))
            return ACCEPTED
        if cmd == INJECT_FAILURE:
            return self._inject(whole(p1), whole(p2), p4, now)
        return UNSUPPORTED

    def _reposition(self, c: Cmd) -> int:
        """DO_REPOSITION (COMMAND_INT): GUIDED goto; outside GUIDED only with the change-mode flag."""
        v, ap = self.v, self.v.ap
        guided = PlaneMode.GUIDED if v.is_plane else CopterMode.GUIDED
        if ap.mode != guided and not (whole(c.p[1]) & 1):
            return DENIED
        if c.lat is None:
            return FAILED
        rel = frame_alt_to_rel(c.frame, c.alt, ap.home_amsl) if not math.isnan(c.alt) else ap.kin.z
        if rel is None:
            return DENIED
        if ap.mode != guided:
            ap.set_mode(guided)
        x, y = v.geo.to_enu(c.lat, c.lon)
        ap.goto(float(x), float(y), rel, c.p[2] if c.p[2] > 0 else None)
        return ACCEPTED

    def _inject(self, unit: int, ftype: int, p4: float, now: float) -> int:
        v = self.v
        if unit == FAILURE_UNIT_BATTERY:
            if ftype == FAILURE_OFF:
                v.fail_battery(now)
                return ACCEPTED
            if ftype == FAILURE_OK:
                v.clear_battery(now)
                return ACCEPTED
            return UNSUPPORTED
        if unit == FAILURE_UNIT_MAVLINK:
            if ftype == FAILURE_OFF:
                v.fail_link(now, p4 if p4 > 0 else None)
                return ACCEPTED
            if ftype == FAILURE_OK:
                v.clear_link(now)
                return ACCEPTED
            return UNSUPPORTED
        return UNSUPPORTED
