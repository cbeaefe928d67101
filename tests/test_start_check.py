"""A task start acknowledged but not flown: the vehicle still reports its
standby circle (MISSION_CURRENT) a while after both start commands were
accepted (soak seed 100013: a copter on a 28 % lossy link that duplicates
and reorders held its task for 650 s on its loiter). The start is sent
again, a bounded number of times; a start that shows on the wire is left
alone. Controller state, scripted command answers, no sockets."""
from __future__ import annotations

import asyncio

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.clock import MissionClock
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import load_mission
from planner.profiles import ARDUCOPTER
from planner.runtime import controller as controller_module
from planner.runtime.controller import MissionController, RunOptions
from planner.runtime.timeline import Timeline

from .scripted_hub import ScriptedHub
from .support import ROOT


class _Clock(MissionClock):
    """Mission time set by the test."""

    def __init__(self) -> None:
        super().__init__(1.0)
        self.t = 0.0

    def now(self) -> float:
        return self.t


def _started_copter():
    clock = _Clock()
    mission = load_mission(ROOT / "missions" / "paper.xml")
    c = MissionController(mission, ScriptedHub(clock), clock, Timeline(), RunOptions(tcas=False))
    ac = c.state.aircraft["red"]
    task = c.state.tasks["S1-S2"]
    c._lanes(task, (0.0, 200.0), 15.0)
    ac.profile, ac.launched, ac.status, ac.task = ARDUCOPTER, True, AircraftStatus.WORKING, task.name
    ac.plan = c.builder.survey(ac.spec, ARDUCOPTER, task.lanes, 0, 80.0)
    task.aircraft = ac.name
    v = c.vehicle(ac)
    v.x, v.y, v.alt, v.position_time = 0.0, 200.0, 80.0, 0.0
    v.landed_state = MAV.MAV_LANDED_STATE_IN_AIR
    c._task_started(ac, 0.0)
    return c, clock, ac, v


def _report(c, v, seq: int) -> None:
    msg = mav.MAVLink_mission_current_message(seq, 0, 0, 0)
    v.mission_seq = seq
    c._on_vehicle_message(v, msg)


def _sent_starts(c) -> int:
    return sum(1 for sysid, cmd, params in c.hub.sent if cmd == MAV.MAV_CMD_DO_SET_MISSION_CURRENT)


def _cycle(c, clock, t: float) -> None:
    async def go():
        clock.t = t
        c._watch_starts(t)
        await asyncio.sleep(0)
        await asyncio.sleep(0)
    asyncio.run(go())


def test_a_start_the_vehicle_did_not_take_is_sent_again_then_left_to_the_operator():
    c, clock, ac, v = _started_copter()
    loiter = ac.plan.loiter_seq
    for k in range(controller_module.START_TRIES + 1):
        t0 = clock.t
        clock.t = t0 + 2.0
        _report(c, v, loiter)                     # still on its standby circle
        _cycle(c, clock, t0 + controller_module.START_CHECK + 0.5)
    assert _sent_starts(c) == controller_module.START_TRIES
    texts = [e.text for e in c.timeline.events]
    assert sum("started again" in t for t in texts) == controller_module.START_TRIES
    assert any("left to the operator" in t for t in texts)
    assert ac.name not in c._start_checks


def test_a_start_seen_on_the_wire_is_not_sent_again():
    c, clock, ac, v = _started_copter()
    clock.t = 0.5
    _report(c, v, ac.plan.loiter_seq)             # a report from before the start, late
    clock.t = 2.0
    _report(c, v, ac.plan.first_seq)              # flying its first lane
    _report(c, v, ac.plan.loiter_seq)             # (back at its circle after the task: no matter)
    _cycle(c, clock, 20.0)
    assert _sent_starts(c) == 0


def test_no_report_since_the_start_sends_nothing():
    """A silent link is the health watch's business: with nothing heard, a
    resent start could drag a flying aircraft back to its first lane."""
    c, clock, ac, v = _started_copter()
    _cycle(c, clock, 20.0)
    assert _sent_starts(c) == 0


def _start_under_advisory(profile, held_until: float):
    """_start_task of S1-S2 for red, flown by `profile`, while TCAS holds
    it until mission time `held_until`; returns (controller, clock, the
    start commands sent at each look at the advisory while it held)."""
    from planner.link.mission_client import TransferOutcome, TransferResult

    c, clock, ac, v = _started_copter()
    ac.profile = profile
    task = c.state.tasks["S1-S2"]

    async def upload(a, p):
        return TransferOutcome(TransferResult.SUCCESS, "accepted", None, p.items)

    async def sleep(seconds: float) -> None:
        clock.t += seconds
        await asyncio.sleep(0)

    starts_while_held = []

    def in_resolution(sysid: int) -> bool:
        held = clock.t < held_until
        if held:
            starts_while_held.append(_sent_starts(c))
        return held

    c.upload, clock.sleep, c.in_resolution = upload, sleep, in_resolution

    async def go():
        await c._start_task(ac, task, ac.plan)
        assert _sent_starts(c) == 0 or profile is not ARDUCOPTER   # not while the phase waits
        while c._background:
            await asyncio.gather(*c._background)
    asyncio.run(go())
    return c, clock, starts_while_held


def test_a_task_start_waits_until_no_advisory_holds_the_aircraft():
    """Soak seed 100096: a copter under a CLIMB advisory was started on its
    survey a second later; AUTO took it back to 40 m under the other one.
    Now the mission is uploaded at once but started only once TCAS has let
    the aircraft go, by a background task (the phase, and the control loop
    that waits for it, go on)."""
    c, clock, starts_while_held = _start_under_advisory(ARDUCOPTER, 3.0)
    assert len(starts_while_held) >= 10 and set(starts_while_held) == {0}
    assert _sent_starts(c) == 1 and clock.t >= 3.0
    texts = [e.text for e in c.timeline.events if e.kind == "start"]
    assert any("starts once its resolution advisory ends" in t for t in texts), texts
    assert any("flying from lane 1" in t for t in texts), texts


def test_a_plane_is_started_at_once_its_advisory_is_asserted_again():
    """ArduPlane changes altitude within AUTO: starting its task does not
    end the advisory (TCAS sends it again for the new mission)."""
    from planner.profiles import ARDUPLANE

    c, clock, _ = _start_under_advisory(ARDUPLANE, 3.0)
    assert _sent_starts(c) == 1 and clock.t == 0.0
