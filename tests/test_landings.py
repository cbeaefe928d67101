"""Landing sequencing (planner.landings): one plane on the approach at a
time, the others holding at stacked altitudes, battery first."""
from __future__ import annotations

from planner.landings import LandingSequence


def _seq() -> LandingSequence:
    return LandingSequence(base=70.0, step=30.0, ceiling=135.0)


def test_one_is_cleared_and_the_other_holds_until_it_is_down():
    s = _seq()
    s.request("a", urgent=False, now=10.0)
    s.request("b", urgent=False, now=10.5)
    d = s.step_once({"a": True, "b": True})
    assert d.cleared == ("a",) and d.holds == (("b", 70.0),)
    # a on its approach, still airborne: b keeps holding, told nothing new
    d = s.step_once({"a": True, "b": True})
    assert d.cleared == () and d.holds == () and s.holding("b")
    d = s.step_once({"a": False, "b": True})         # a is on the ground
    assert d.cleared == ("b",) and not s.holding("b")
    assert s.step_once({"b": False}) == type(d)() and not s.on_approach and not s.waiting


def test_a_failing_battery_goes_before_the_operators_landing():
    s = _seq()
    s.request("op", urgent=False, now=5.0)
    s.request("batt", urgent=True, now=9.0)
    d = s.step_once({"op": True, "batt": True})
    assert d.cleared == ("batt",) and d.holds == (("op", 70.0),)


def test_holders_are_stacked_apart_and_keep_their_level():
    s = _seq()
    s.landing_alone("failsafe")      # coming down on its own: nobody is cleared
    for i, n in enumerate("xyz"):
        s.request(n, urgent=False, now=float(i))
    d = s.step_once({"failsafe": True, "x": True, "y": True, "z": True})
    assert d.cleared == ()
    assert dict(d.holds) == {"x": 70.0, "y": 100.0, "z": 130.0}   # 30 m apart, under the ceiling
    s.request("w", urgent=False, now=9.0)
    d = s.step_once({"failsafe": True, "x": True, "y": True, "z": True, "w": True})
    assert d.holds == (("w", 130.0),)          # no level left: the top one, never above the ceiling
    d = s.step_once({"failsafe": False, "x": True, "y": True, "z": True, "w": True})
    assert d.cleared == ("x",) and d.holds == ()       # y and z stay where they are
    s.request("v", urgent=False, now=20.0)
    d = s.step_once({"x": True, "y": True, "z": True, "w": True, "v": True})
    assert d.holds == (("v", 70.0),)           # x's level is free again


def test_an_urgent_request_upgrades_a_waiting_one_and_forget_removes_it():
    s = _seq()
    s.landing_alone("busy")
    s.request("a", urgent=False, now=1.0)
    s.request("b", urgent=False, now=2.0)
    s.step_once({"busy": True, "a": True, "b": True})
    s.request("b", urgent=True, now=3.0)        # its battery is failing now
    d = s.step_once({"busy": False, "a": True, "b": True})
    assert d.cleared == ("b",)
    s.forget("a")                               # revived: out of the sequence
    assert not s.waiting and not s.holding("a")
    s.request("b", urgent=True, now=4.0)        # already cleared: no second place
    assert not s.waiting


def test_one_already_on_the_ground_is_not_sequenced():
    s = _seq()
    s.request("a", urgent=False, now=0.0)
    s.request("b", urgent=False, now=1.0)
    d = s.step_once({"a": False, "b": True})
    assert d.cleared == ("b",) and d.holds == ()
