"""A revived aircraft relaunched from the air that lands all the same (soak
seed 100189: a copter revived 1.4 m up on its battery failsafe's LAND was
sent to its standby point without a takeoff and touched down as AUTO came;
the run then waited 750 s for it to circle). Controller state, no sockets."""
from __future__ import annotations

from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.profiles import ARDUCOPTER
from planner.runtime import controller as controller_module

from .test_start_check import _started_copter


def _relaunched_in_the_air():
    c, clock, ac, v = _started_copter()
    ac.status, ac.task = AircraftStatus.DEAD, None
    ac.plan = c.builder.standby(ac.spec, ARDUCOPTER, takeoff=False)
    ac.standby_pending = True          # _relaunch's launch was accepted
    return c, clock, ac, v


def _landed(v) -> None:
    v.landed_state, v.alt = MAV.MAV_LANDED_STATE_ON_GROUND, 0.0
    v.base_mode = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED     # disarmed


def test_a_relaunch_that_lands_disarmed_is_launched_again_from_the_ground():
    c, clock, ac, v = _relaunched_in_the_air()
    v.base_mode = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED
    c._watch_standby(1.0)              # in the air, armed: on its way
    assert ac.standby_pending and not ac.revive_requested
    _landed(v)
    c._watch_standby(2.0)
    assert not ac.standby_pending and ac.revive_requested
    assert any(e.kind == "revive" and "launched again" in e.text for e in c.timeline.events)


def test_an_armed_aircraft_on_its_takeoff_roll_is_left_alone():
    c, clock, ac, v = _relaunched_in_the_air()
    v.landed_state, v.alt = MAV.MAV_LANDED_STATE_ON_GROUND, 0.0
    v.base_mode = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED
    c._watch_standby(2.0)
    assert ac.standby_pending and not ac.revive_requested


def test_launched_again_a_bounded_number_of_times():
    c, clock, ac, v = _relaunched_in_the_air()
    _landed(v)
    for k in range(controller_module.LAUNCH_ATTEMPTS + 2):
        ac.standby_pending, ac.revive_requested = True, False    # each relaunch accepted, then down again
        c._watch_standby(2.0 + k)
    texts = [e.text for e in c.timeline.events if e.kind == "revive"]
    assert len(texts) == controller_module.LAUNCH_ATTEMPTS
    assert ac.standby_pending and not ac.revive_requested
