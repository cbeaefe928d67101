"""When a resolution advisory ends for two aircraft that hold position (a
multirotor's advisory is flown as a hover at the new altitude)."""
from __future__ import annotations

from planner.mission.model import TcasSettings
from planner.tcas import Tcas, Track


def _hovering(sysid: int, x: float, alt: float) -> Track:
    return Track(sysid, (x, 0.0, alt), (0.0, 0.0, 0.0), 0.1, 40.0)


def test_an_advisory_between_two_hovering_aircraft_ends_once_they_are_stacked_apart():
    """Found by the soak: a PX4 copter told to climb over an idle one holding
    at its standby point 9.5 m away hovered there 800 s, the advisory never
    ended because they never drifted beyond DMOD. As Paparazzi's TCAS, a pair
    within DMOD but more than 2 x ALIM apart vertically is not inside: clear."""
    s = TcasSettings()
    tcas = Tcas(s)
    now = 0.0
    d = tcas.step(now, [_hovering(2, 0.0, 30.0), _hovering(3, 9.5, 32.0)])
    assert d.new_ra and set(d.advisories) == {2, 3}
    ended_at = None
    lower, upper = 30.0, 32.0
    for _ in range(60):
        now += s.period
        lower, upper = max(lower - 1.0, 20.0), upper + 1.5      # each flies its advisory, in place
        d = tcas.step(now, [_hovering(2, 0.0, lower), _hovering(3, 9.5, upper)])
        if d.cleared:
            ended_at = upper - lower
            break
        # still within 2 x ALIM: the advisory holds
        assert tcas.in_resolution(2) and tcas.in_resolution(3)
    assert ended_at is not None, "the advisory never ended"
    assert ended_at >= 2 * s.alim
    assert set(d.returning) == {2, 3}
