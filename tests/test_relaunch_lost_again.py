"""A revived aircraft that goes silent again on its way back to standby
(controller state, no sockets). It used to stay DEAD with its relaunch
still pending: heard again circling where its own GCS failsafe took it,
not its standby point, it was neither ALIVE nor relaunched, and its
departure stayed reserved until its old flight time ran out."""
from __future__ import annotations

import asyncio
import math

from planner.mission.model import AircraftStatus

from .test_relaunch_landed import _relaunched_in_the_air


def _silent_then_heard(c, ac, v, lost_at: float, heard_at: float) -> tuple[bool, str]:
    """Silent from `lost_at`, far from its standby point; heard again at
    `heard_at`. What the controller held while it was silent."""
    v.seen = v.heard = lost_at
    v.x, v.y = 900.0, -400.0                  # its failsafe's loiter, far from its standby point

    async def go() -> tuple[bool, str]:
        c._watch_health(lost_at + c.mission.heartbeat_timeout + 1.0)
        silent = (ac.standby_pending, ac.death_reason)
        v.seen = v.heard = heard_at
        c._watch_health(heard_at + 0.1)
        for task in list(c._background):      # the relaunch itself is not under test
            task.cancel()
        await asyncio.gather(*c._background, return_exceptions=True)
        return silent

    return asyncio.run(go())


def test_silent_again_on_its_way_back_it_is_relaunched_when_heard():
    c, clock, ac, v = _relaunched_in_the_air()
    ac.death_reason = "battery CRITICAL"       # its first death; the operator revived it
    pending, reason = _silent_then_heard(c, ac, v, lost_at=100.0, heard_at=140.0)
    assert not pending and reason.startswith("no heartbeat")
    assert ac.status is AircraftStatus.DEAD
    assert ac.death[:2] == (900.0, -400.0)     # where it was last heard, for the airspace it holds
    assert math.isfinite(ac.aloft_until)
    revives = [e for e in c.timeline.events if e.kind == "revive"]
    assert revives and revives[-1].time > 140.0 and ac.spec.standby in revives[-1].text
    assert any(e.kind == "status" and "still dead" in e.text for e in c.timeline.events)


def test_a_relaunch_still_heard_is_left_to_reach_its_standby_point():
    c, clock, ac, v = _relaunched_in_the_air()
    ac.death_reason = "battery CRITICAL"
    v.seen = v.heard = 100.0

    async def go() -> None:
        c._watch_health(101.0)

    asyncio.run(go())
    assert ac.standby_pending and ac.death_reason == "battery CRITICAL"
    assert not [e for e in c.timeline.events if e.kind == "revive"]
