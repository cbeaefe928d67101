"""A mode the planner does not fly in counts against an aircraft only when
a later HEARTBEAT still reports it (soak seed 100096: a lossy link that
reorders delivered an RTL heartbeat from before a task start after the
start's ACK; the copter, declared DEAD, then flew its task unsteered).
Controller state, no sockets."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.link.wire import MAV
from planner.runtime.controller import MODE_CONFIRM

from .test_start_check import _started_copter

COPTER_RTL, COPTER_AUTO = 6, 3


def _heartbeat(c, clock, v, t: float, mode: int) -> None:
    clock.t = t
    base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED
    v.base_mode, v.custom_mode, v.heard, v.seen = base, mode, t, t
    c._on_vehicle_message(v, mav.MAVLink_heartbeat_message(MAV.MAV_TYPE_QUADROTOR, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                           base, mode, MAV.MAV_STATE_ACTIVE, 3))


def test_one_stale_heartbeat_off_the_mission_is_not_a_death():
    c, clock, ac, v = _started_copter()
    _heartbeat(c, clock, v, 1.0, COPTER_RTL)          # late, from before the start
    assert c._sickness(1.0, ac, v) == ""
    _heartbeat(c, clock, v, 1.0 + MODE_CONFIRM, COPTER_AUTO)
    _heartbeat(c, clock, v, 2.0 + MODE_CONFIRM, COPTER_RTL)   # again once: a new first one
    assert c._sickness(2.0 + MODE_CONFIRM, ac, v) == ""


def test_a_mode_reported_twice_takes_the_aircraft_off_its_task():
    c, clock, ac, v = _started_copter()
    _heartbeat(c, clock, v, 1.0, COPTER_RTL)
    _heartbeat(c, clock, v, 2.0, COPTER_RTL)
    assert c._sickness(2.0, ac, v) == "left the mission: RTL"
