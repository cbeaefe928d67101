"""One simulated vehicle: autopilot + battery + the MAVLink servers that talk for it.

`handle(msg, now)` and `tick(now)` return the messages to send on every link; the
fleet owns physics (vectorised across vehicles) and the sockets.
"""
from __future__ import annotations

import math
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mav

from .autopilot.autopilot import SEV_CRITICAL, Autopilot, Kin
from .autopilot import failsafe
from .autopilot.modes import CopterMode, PlaneMode
from .geo import Geo
from .mavlink import messages, telemetry as T
from .mavlink.commands import CommandHandler, on_earth
from .mavlink.mission_server import MissionServer
from .mavlink.params import COPTER_DEFAULTS, PLANE_DEFAULTS, ParamServer, ParamStore
from .mission_item import frame_alt_to_rel
from .physics import battery as B

FS_GCS_TIMEOUT = 5.0   # s sim without link before the GCS failsafe acts (ArduPilot default 5 s)


class Vehicle:
    def __init__(self, sysid: int, kind: str, geo: Geo, xy: tuple[float, float],
                 unix_usec=lambda t: int(t * 1e6)) -> None:
        self.sysid = sysid
        self.kind = kind
        self.is_plane = kind == "fixedwing"
        self.geo = geo
        self.params = ParamStore(PLANE_DEFAULTS if self.is_plane else COPTER_DEFAULTS)
        self.params.set("SYSID_THISMAV", sysid)
        self.ap = Autopilot(self.is_plane, self.params, geo, xy)
        self.battery = B.BatteryState(capacity_mah=self.params.get("BATT_CAPACITY"))
        self.bmon = B.BatteryMonitor()
        self.telemetry = T.TelemetryScheduler(phase=((sysid - 1) * 0.6180339887) % 1.0)   # sysid 1: phase 0
        self.missions = MissionServer(sysid, self.ap.home_item)
        self.ap.rally_source = lambda: self.missions.rally
        self.param_server = ParamServer(sysid, self.params)
        self.commands = CommandHandler(self)
        self.clock_unix_usec = unix_usec
        self._mission_version = self.missions.version
        self.link_down = False
        self.link_down_since = 0.0
        self.link_until: float | None = None
        self._pending_link: tuple[float, float | None] | None = None
        # Traffic a GCS relays (ADSB_VEHICLE, by ICAO address) and conflicts it
        # reports (COLLISION, by the other's id): kept, the last of each, and
        # counted, never answered (ArduPilot's AP_ADSB stores them silently).
        self.traffic: dict[int, tuple[float, object]] = {}
        self.collisions: dict[int, tuple[float, object]] = {}
        self.heard = {"ADSB_VEHICLE": 0, "COLLISION": 0}
        self.worst_threat = 0

    # ------------------------------------------------------------------ state views
    @property
    def charge_state(self) -> int:
        return self.bmon.level

    def build(self, mid: int, now: float):
        return messages.build(self, mid, now)

    # ------------------------------------------------------------------ failures
    def fail_battery(self, now: float) -> None:
        if self.battery.failed:
            return
        self.battery = replace(self.battery, failed=True)
        self.bmon = B.monitor(self.bmon, self.battery, now, 0, 0)
        self.ap._text("Battery 1 failed: forced landing", SEV_CRITICAL)
        self.ap.on_battery_level(B.CHARGE_FAILED, 0, 0)

    def clear_battery(self, now: float) -> None:
        """Failure cleared = a fresh, full battery."""
        self.battery = B.BatteryState(capacity_mah=self.params.get("BATT_CAPACITY"))
        self.bmon = B.BatteryMonitor()
        self.ap.battery_failed = False
        self.ap.batt_failsafe = False
        self.ap.batt_level = B.CHARGE_OK

    def fail_link(self, now: float, duration: float | None) -> None:
        self._pending_link = (now, duration)

    def clear_link(self, now: float) -> None:
        self.link_down = False
        self.link_until = None
        self.ap.gcs_failsafe = False

    # ------------------------------------------------------------------ wire in
    def accepts(self, m) -> bool:
        """GCS_MAVLINK::accept_packet: with SYSID_ENFORCE set, only the GCS
        SYSID_MYGCS (and radios) is listened to; by default anyone is. What
        is addressed to another system is left by each server's target check."""
        if not self.params.get("SYSID_ENFORCE", 0):
            return True
        return m.get_type() in ("RADIO", "RADIO_STATUS") or m.get_srcSystem() == int(
            self.params.get("SYSID_MYGCS", 255))

    def handle(self, m, now: float) -> list:
        if self.link_down or not self.accepts(m):
            return []
        out = self.missions.handle(m, now)
        out += self.param_server.handle(m, now)
        out += self.commands.handle(m, now)
        out += self._handle_misc(m, now)
        if self.missions.version != self._mission_version:
            self._mission_version = self.missions.version
            self.ap.set_mission(self.missions.items)
        out += self._drain_events(now)
        self.handle_pending_link()       # after the ACK has been queued
        return out

    def handle_pending_link(self) -> None:
        if self._pending_link is not None:
            t0, dur = self._pending_link
            self._pending_link = None
            self.link_down, self.link_down_since = True, t0
            self.link_until = t0 + dur if dur else None

    def _for_us(self, m) -> bool:
        comp = getattr(m, "target_component", 1)
        return m.target_system in (self.sysid, 0) and comp in (0, 1)

    def traffic_heard(self) -> str:
        """One line on the traffic received, for the log at exit ('' if none)."""
        if not any(self.heard.values()):
            return ""
        icao = ",".join(f"0x{a:06x}" for a in sorted(self.traffic))
        ids = ",".join(str(i) for i in sorted(self.collisions))
        return (f"adsb_vehicle={self.heard['ADSB_VEHICLE']} icao={icao or '-'} "
                f"collision={self.heard['COLLISION']} collision_ids={ids or '-'} "
                f"worst_threat={self.worst_threat}")

    def _handle_misc(self, m, now: float) -> list:
        t = m.get_type()
        ap = self.ap
        if t == "ADSB_VEHICLE":
            self.traffic[int(m.ICAO_address)] = (now, m)
            self.heard[t] += 1
        elif t == "COLLISION":
            self.collisions[int(m.id)] = (now, m)
            self.heard[t] += 1
            self.worst_threat = max(self.worst_threat, int(m.threat_level))
        elif t == "SET_MODE" and m.target_system == self.sysid:
            ap.set_mode(int(m.custom_mode))
        elif t == "MISSION_SET_CURRENT" and self._for_us(m):
            if not ap.set_current(int(m.seq)):
                return []
            echo = self.build(T.MISSION_CURRENT, now)   # ArduPilot echoes the requested seq (even 0)
            echo.seq = int(m.seq)
            return [echo]
        elif t == "SET_POSITION_TARGET_GLOBAL_INT" and self._for_us(m):
            guided = PlaneMode.GUIDED if self.is_plane else CopterMode.GUIDED
            if ap.mode != guided:
                return []
            rel = frame_alt_to_rel(m.coordinate_frame, m.alt, ap.home_amsl)
            if rel is None or not (math.isfinite(rel) or m.type_mask & 4):
                return []
            if not m.type_mask & 3 == 3 and not on_earth(m.lat_int * 1e-7, m.lon_int * 1e-7):
                return []                 # ArduPilot's check_latlng
            g = ap.guided or ap.hold
            if m.type_mask & 3 == 3:      # position ignored: altitude only
                x, y = g[0], g[1]
            else:
                x, y = self.geo.to_enu(m.lat_int * 1e-7, m.lon_int * 1e-7)
            if m.type_mask & 4:
                rel = g[2]
            ap.goto(float(x), float(y), rel)
        return []

    # ------------------------------------------------------------------ time
    def step_battery(self, now: float, dt: float) -> None:
        """Integrate the battery and react to threshold crossings."""
        k = self.ap.kin
        cur = B.phase_current("plane" if self.is_plane else "copter", self.ap.armed, k.airborne, k.vz)
        capacity = self.params.get("BATT_CAPACITY")
        if capacity > 0 and capacity != self.battery.capacity_mah:
            # BATT_CAPACITY set in flight: the pack is re-rated, what was used stays used.
            self.battery = replace(self.battery, capacity_mah=float(capacity))
        self.battery = B.step(self.battery, cur, dt)
        p = self.params
        level0 = self.bmon.level
        self.bmon = B.monitor(self.bmon, self.battery, now, p.get("BATT_LOW_VOLT"), p.get("BATT_CRT_VOLT"),
                              p.get("BATT_LOW_MAH"), p.get("BATT_CRT_MAH"), p.get("BATT_LOW_TIMER", 10))
        if self.bmon.level != level0 and self.bmon.level in (B.CHARGE_LOW, B.CHARGE_CRITICAL):
            word = "low" if self.bmon.level == B.CHARGE_LOW else "critical"
            self.ap._text(f"Battery 1 is {word} {self.battery.voltage:.2f}V used "
                          f"{self.battery.consumed_mah:.0f} mAh", SEV_CRITICAL)
            self.ap.on_battery_level(self.bmon.level, p.get("BATT_FS_LOW_ACT"), p.get("BATT_FS_CRT_ACT"))

    def step_link(self, now: float) -> None:
        if not self.link_down:
            return
        if self.link_until is not None and now >= self.link_until:
            self.clear_link(now)
            return
        if not self.ap.gcs_failsafe and now - self.link_down_since >= FS_GCS_TIMEOUT:
            enabled = self.params.get("FS_GCS_ENABL" if self.is_plane else "FS_GCS_ENABLE", 1)
            self.ap.gcs_failsafe = True
            action = failsafe.gcs_action(self.is_plane, enabled)
            if self.ap.kin.airborne and self.ap.mode not in (PlaneMode.RTL if self.is_plane else CopterMode.RTL,
                                                             -1 if self.is_plane else CopterMode.LAND):
                self.ap.apply_action(action)

    def tick(self, now: float) -> list:
        """Telemetry, mission-server timers and autopilot events due at `now`."""
        out = self.missions.tick(now)
        for mid in self.telemetry.due(now):
            msg = self.build(mid, now)
            if msg is not None:
                out.append(msg)
        out += self._drain_events(now)
        return [] if self.link_down else out

    def _drain_events(self, now: float) -> list:
        out = []
        ev, self.ap.events = self.ap.events, []
        for e in ev:
            if e[0] == "text":
                out.append(mav.MAVLink_statustext_message(e[1], e[2][:50].encode(), 0, 0))
            elif e[0] == "reached":
                out.append(mav.MAVLink_mission_item_reached_message(e[1]))
            elif e[0] == "current":
                out.append(self.build(T.MISSION_CURRENT, now))
            elif e[0] == "home":
                out.append(self.build(T.HOME_POSITION, now))
        return out
