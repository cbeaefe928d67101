"""The paper scenario's starting phase (issue #7): its decision lays each
zone's lanes once, and the phase timings keep recording the timeline (the
terminal line, the journal's frames) apart from compute."""
from __future__ import annotations

import asyncio
import time

import pytest

from planner.clock import MissionClock
from planner.coverage import SweepZone, polygon_lanes, turn_radius
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus, SurveyTask
from planner.mission.xmlio import load_mission
from planner.profiles import profile_for
from planner.runtime.controller import BANK_LIMIT_DEG, MissionController, RunOptions
from planner.runtime.phases import PhaseClock, PhaseSample
from planner.runtime.timeline import Timeline

from .support import ROOT


class _NoLink:
    def subscribe(self, handler) -> None:
        pass


def _circling(timeline: Timeline) -> MissionController:
    """The paper's fleet, every aircraft circling its standby point."""
    mission = load_mission(ROOT / "missions" / "paper.xml")
    c = MissionController(mission, _NoLink(), MissionClock(1.0), timeline, RunOptions(tcas=False))
    for ac in c.state.aircraft.values():
        ac.status = AircraftStatus.ALIVE
        ac.profile = profile_for(MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_FIXED_WING)
        v = c.vehicle(ac)
        v.x, v.y = mission.waypoint(ac.spec.standby).xy
    return c


def test_the_starting_decision_lays_each_zone_once_from_its_aircraft(monkeypatch):
    """Feasibility is checked on the lanes the aircraft would fly, not on a
    second set laid from no particular corner."""
    calls = []
    lanes = SweepZone.lanes

    def counted(zone, *args, **kwargs):
        calls.append(args)
        return lanes(zone, *args, **kwargs)

    monkeypatch.setattr(SweepZone, "lanes", counted)
    c = _circling(Timeline())
    plans = asyncio.run(c._commit(0.0, PhaseSample()))
    surveys = [t for t in c.mission.tasks if isinstance(t, SurveyTask)]
    assert len(plans) == len(surveys) == 2
    assert len(calls) == len(surveys)
    for ac, task, _ in plans:
        radius = turn_radius(ac.spec.cruise_speed, BANK_LIMIT_DEG)
        v = c.vehicle(ac)
        assert task.lanes == polygon_lanes(c.mission.zone(task.spec), task.spec.spacing, radius,
                                           start_near=(v.x, v.y), turn_radius=radius)


def test_recording_the_timeline_is_timed_apart_from_compute():
    timeline = Timeline()
    timeline.listeners.append(lambda event: time.sleep(0.05))    # a slow journal
    c = _circling(timeline)
    sample = PhaseSample()
    with c.phases.computing(sample):
        plans = asyncio.run(c._commit(0.0, sample))
    events = 3 * len(plans)                   # task ALLOCATED, aircraft WORKING, allocate
    assert len(timeline.events) == events
    assert sample.record >= 0.05 * events
    assert 0 < sample.compute < 0.04
    c.phases.samples["starting"].append(sample)
    summary = c.phases.summary()["starting"]
    assert summary["record_ms"] == pytest.approx(sample.record * 1e3)
    assert summary["compute_ms"] == pytest.approx(sample.compute * 1e3)


def test_compute_is_the_threads_cpu_not_time_spent_off_the_core():
    """A loaded machine takes the core away mid-decision (a sleep here):
    that counts in the phase's wall time, not in its compute."""
    clock = PhaseClock()
    with clock.phase("starting") as sample:
        with clock.computing(sample):
            time.sleep(0.05)                      # off the core
            t0 = time.thread_time()
            while time.thread_time() - t0 < 0.01:  # on it
                pass
    assert sample.wall >= 0.06
    assert 0.01 <= sample.compute < 0.03
