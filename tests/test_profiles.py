"""Autopilot profiles: which modes mean the vehicle left the planner's mission."""
from __future__ import annotations

import pytest

from planner.link.wire import MAV
from planner.profiles import ARDUCOPTER, ARDUPLANE, PX4, profile_for, px4_mode

CUSTOM = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("profile, mode, expected", [
    (ARDUPLANE, 10, ""), (ARDUPLANE, 12, ""), (ARDUPLANE, 15, ""),        # AUTO LOITER GUIDED
    (ARDUPLANE, 11, "RTL"), (ARDUPLANE, 0, "MANUAL"), (ARDUPLANE, 5, "FBWA"),
    (ARDUPLANE, 21, "QRTL"), (ARDUPLANE, 1, "CIRCLE"),                    # short link failsafe
    (ARDUCOPTER, 3, ""), (ARDUCOPTER, 4, ""), (ARDUCOPTER, 5, ""),       # AUTO GUIDED LOITER
    (ARDUCOPTER, 6, "RTL"), (ARDUCOPTER, 9, "LAND"), (ARDUCOPTER, 21, "SMART_RTL"),
    (PX4, px4_mode(4, 4), ""), (PX4, px4_mode(4, 3), ""), (PX4, px4_mode(4, 2), ""),
    (PX4, px4_mode(4, 5), "RTL"), (PX4, px4_mode(4, 6), "LAND"), (PX4, px4_mode(3), "POSCTL"),
])
def test_modes_the_planner_does_not_fly_in_mean_the_vehicle_left(profile, mode, expected):
    assert profile.left_mission(CUSTOM, mode) == expected


def test_without_the_custom_mode_flag_the_mode_number_means_nothing():
    assert ARDUPLANE.left_mission(MAV.MAV_MODE_FLAG_SAFETY_ARMED, 11) == ""


def test_profiles_come_from_the_heartbeat():
    assert profile_for(MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_FIXED_WING) is ARDUPLANE
    assert profile_for(MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_QUADROTOR) is ARDUCOPTER
    assert profile_for(MAV.MAV_AUTOPILOT_PX4, MAV.MAV_TYPE_FIXED_WING) is PX4


def test_a_relaunch_from_the_ground_starts_the_new_mission_at_its_first_item():
    """A plane relaunched after a forced landing kept its old current item
    (the Land) through the new upload, armed in AUTO, "landed" and disarmed
    (the soak, seed 100124): a relaunch names the first item before AUTO."""
    first = [(c.command, c.params[:2]) for c in ARDUPLANE.launch(3, 40.0)]
    assert first == [(MAV.MAV_CMD_DO_SET_MODE, (1.0, 10.0)), (MAV.MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0))]
    again = [(c.command, c.params[0]) for c in ARDUPLANE.launch(3, 40.0, first_seq=1)]
    assert again[0] == (MAV.MAV_CMD_DO_SET_MISSION_CURRENT, 1.0)
    assert [c for c, _ in again[1:]] == [MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_CMD_COMPONENT_ARM_DISARM]
    assert [c.command for c in PX4.launch(3, 40.0, first_seq=0)][0] == MAV.MAV_CMD_DO_SET_MISSION_CURRENT
    # ArduCopter takes off in GUIDED and starts the mission at its first item once up
    assert MAV.MAV_CMD_DO_SET_MISSION_CURRENT not in [c.command for c in ARDUCOPTER.launch(3, 40.0, 1)]
