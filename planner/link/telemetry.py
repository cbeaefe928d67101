"""What the planner knows of each vehicle, from what the vehicle itself says on
the wire. Liveness (time of the last heartbeat) is owned here, in one place."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..geo import GeoOrigin
from .wire import AUTOPILOT_COMPID, MAV


@dataclass
class VehicleState:
    sysid: int
    autopilot: int = -1
    vehicle_type: int = -1
    base_mode: int = 0
    custom_mode: int = -1
    system_status: int = -1
    heard: float = -1.0          # mission time of the last heartbeat
    seen: float = -1.0           # mission time of the last message of any kind (liveness)
    # position, local metres about the mission's HOME; alt relative to home
    x: float = float("nan")
    y: float = float("nan")
    alt: float = float("nan")
    vx: float = 0.0   # east m/s
    vy: float = 0.0   # north m/s
    vz: float = 0.0   # up m/s
    heading: float = float("nan")   # degrees from north (GLOBAL_POSITION_INT.hdg; NaN: not given)
    position_time: float = -1.0
    battery_remaining: int = -1
    battery_time: int = 0        # BATTERY_STATUS.time_remaining, s (0 = not estimated)
    charge_state: int = 0
    landed_state: int = MAV.MAV_LANDED_STATE_UNDEFINED
    mission_seq: int = -1
    reached: list[int] = field(default_factory=list)
    alert: str = ""              # the last STATUSTEXT of severity CRITICAL or worse
    alert_time: float = -1.0

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def has_position(self) -> bool:
        return self.position_time >= 0

    @property
    def airborne(self) -> bool:
        if self.landed_state in (MAV.MAV_LANDED_STATE_IN_AIR, MAV.MAV_LANDED_STATE_TAKEOFF,
                                 MAV.MAV_LANDED_STATE_LANDING):
            return True
        if self.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND:
            return False
        return self.armed and self.alt > 2.0

    @property
    def battery_failing(self) -> bool:
        """The vehicle says its battery cannot carry on (CRITICAL or worse)."""
        return self.charge_state >= MAV.MAV_BATTERY_CHARGE_STATE_CRITICAL


def link_lost(now: float, v: VehicleState, timeout: float) -> bool:
    """Nothing at all heard from the vehicle for longer than `timeout`
    (mission seconds; the mission file's heartbeat_timeout, 5 s like
    ArduPilot's GCS failsafe)."""
    return now - v.seen > timeout


# A listener gets (state, message) after the state has taken the message in.
Listener = Callable[[VehicleState, object], None]


class FleetTelemetry:
    def __init__(self, origin: GeoOrigin, clock_now: Callable[[], float]) -> None:
        self.origin = origin
        self.now = clock_now
        self.vehicles: dict[int, VehicleState] = {}
        self.listeners: list[Listener] = []

    def get(self, sysid: int) -> VehicleState:
        state = self.vehicles.get(sysid)
        if state is None:
            state = self.vehicles[sysid] = VehicleState(sysid)
        return state

    def on_message(self, msg) -> None:
        if msg.get_srcComponent() != AUTOPILOT_COMPID:
            return
        sysid = msg.get_srcSystem()
        kind = msg.get_type()
        s = self.get(sysid)
        now = self.now()
        if kind == "HEARTBEAT" and msg.type == MAV.MAV_TYPE_GCS:
            return
        if kind != "RADIO_STATUS":
            # As QGroundControl's VehicleLinkManager: any message from the
            # vehicle proves the link alive (a radio's RADIO_STATUS does not).
            # On a link losing 30 %, five 1 Hz heartbeats in a row go missing
            # about 6 times an hour per aircraft (0.7 x 0.3^5 per second);
            # the 7 or so messages a second the vehicle sends never do.
            s.seen = now
        if kind == "HEARTBEAT":
            s.autopilot, s.vehicle_type = msg.autopilot, msg.type
            s.base_mode, s.custom_mode = msg.base_mode, msg.custom_mode
            s.system_status, s.heard = msg.system_status, now
        elif kind == "GLOBAL_POSITION_INT":
            s.x, s.y = self.origin.to_local(msg.lat / 1e7, msg.lon / 1e7)
            s.alt = msg.relative_alt / 1000.0
            s.vx, s.vy, s.vz = msg.vy / 100.0, msg.vx / 100.0, -msg.vz / 100.0
            s.heading = msg.hdg / 100.0 if msg.hdg != 65535 else float("nan")
            s.position_time = now
        elif kind == "BATTERY_STATUS":
            s.battery_remaining, s.charge_state = msg.battery_remaining, msg.charge_state
            s.battery_time = msg.time_remaining
        elif kind == "EXTENDED_SYS_STATE":
            s.landed_state = msg.landed_state
        elif kind == "MISSION_CURRENT":
            s.mission_seq = msg.seq
        elif kind == "MISSION_ITEM_REACHED":
            s.reached.append(msg.seq)
        elif kind == "STATUSTEXT":
            if msg.severity <= MAV.MAV_SEVERITY_CRITICAL:
                s.alert, s.alert_time = msg.text, now
        elif kind != "COMMAND_ACK":
            return
        for listener in self.listeners:
            listener(s, msg)
