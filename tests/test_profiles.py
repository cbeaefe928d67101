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
