"""Unit tests of the checker's pure parts: field-by-field mission comparison,
the verdict and its exit status, and the runner's dependency skips."""
from __future__ import annotations

import asyncio
import math

from planner.check.base import Check, CheckFailed, CheckSkipped
from planner.check.mission import differences
from planner.check.report import CheckResult, Report, Status
from planner.check.runner import _run_one
from planner.link.wire import MAV, MissionItem

A = MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, param1=2.0,
                x=435655780, y=14790000, z=41.5)


def _with(item: MissionItem, **fields) -> MissionItem:
    return MissionItem(**{**item.__dict__, **fields})


def test_readback_accepts_what_storage_may_change_and_nothing_more():
    home = MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, x=1, y=2, z=150.0)
    # the deprecated *_INT frame read back as its plain twin, z to the centimetre, NaN kept
    same = _with(A, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, z=41.505)
    assert differences((home, A), (home, same), skip_seq0=True) == []
    nan = _with(A, param4=math.nan)
    assert differences((nan,), (nan,), skip_seq0=False) == []
    # ArduPilot's seq 0 is its own home: ignored only when asked
    other_home = _with(home, x=99)
    assert differences((home, A), (other_home, A), skip_seq0=True) == []
    assert differences((home, A), (other_home, A), skip_seq0=False) == ["item 0: x sent 1 read back 99"]
    assert differences((A,), (_with(A, z=41.6),), skip_seq0=False) == ["item 0: z sent 41.5 read back 41.6"]
    assert differences((A,), (_with(A, x=A.x + 2),), skip_seq0=False) == [
        f"item 0: x sent {A.x} read back {A.x + 2}"]
    assert differences((A,), (_with(A, frame=MAV.MAV_FRAME_GLOBAL),), skip_seq0=False) == [
        "item 0: frame sent 3 read back 0"]
    assert differences((A, A), (A,), skip_seq0=False) == ["1 items read back, 2 sent"]
    assert differences((A,), (_with(A, z=0.0),), skip_seq0=False, ignore_z=True) == []


def _result(name: str, status: Status, required: bool = True) -> CheckResult:
    return CheckResult(name, name.split(".")[0], status, required, "why")


def test_exit_status_follows_required_checks_only():
    r = Report("udpin:x", 1, 1.0)
    r.add(_result("a.one", Status.PASS))
    r.add(_result("a.two", Status.FAIL, required=False))
    r.add(_result("a.three", Status.SKIP))
    assert r.ok
    assert "fail*" in r.table() and "advisory" in r.table()
    r.add(_result("a.four", Status.FAIL))
    assert not r.ok
    assert r.to_json()["counts"] == {"PASS": 1, "FAIL": 2, "SKIP": 1}
    r2 = Report("udpin:x", 1, 1.0, interrupted=True)
    assert not r2.ok


class _Probe:
    """Just what the runner asks of a probe: a log position, a time, evidence."""

    def mark(self) -> int:
        return 0

    def now(self) -> float:
        return 1.0

    def evidence(self, mark: int, topics) -> list[str]:
        return ["t=   1.000s  -> PING()"]


class _Ctx:
    probe = _Probe()


def test_runner_reports_each_fault_once_and_skips_what_depends_on_it():
    async def ok(ctx):
        return "fine"

    async def bad(ctx):
        raise CheckFailed("broken", ["sent X", "got Y"])

    async def na(ctx):
        raise CheckSkipped("not claimed")

    async def bug(ctx):
        raise ZeroDivisionError("oops")
    report = Report("udpin:x", 1, 1.0)
    checks = [Check("g.ok", ok), Check("g.bad", bad), Check("g.after", ok, needs=("g.bad",)),
              Check("g.chain", ok, needs=("g.after",)), Check("g.na", na), Check("g.bug", bug),
              Check("g.fine", ok, needs=("g.ok",))]

    async def run():
        for c in checks:
            report.add(await _run_one(_Ctx(), c, report))
    asyncio.run(run())
    got = {r.name: (r.status, r.summary) for r in report.results}
    assert got["g.ok"] == (Status.PASS, "fine")
    assert got["g.bad"][0] is Status.FAIL
    assert report.get("g.bad").evidence == ["sent X", "got Y", "t=   1.000s  -> PING()"]
    assert got["g.after"] == (Status.SKIP, "needs g.bad (FAIL)")
    assert got["g.chain"] == (Status.SKIP, "needs g.after (SKIP)")
    assert got["g.na"] == (Status.SKIP, "not claimed")
    assert got["g.bug"] == (Status.FAIL, "checker error: ZeroDivisionError: oops")
    assert got["g.fine"] == (Status.PASS, "fine")


def test_the_checker_clock_never_runs_ahead_of_a_lagging_vehicle():
    from planner.check import vclock

    class Clock(vclock.VehicleHeldClock):
        t_wall = 100.0
        wall = staticmethod(lambda: Clock.t_wall)
    c = Clock(speedup=10.0)
    Clock.t_wall += 0.1
    assert abs(c.now() - 1.0) < 1e-9             # 0.1 s wall at 10x: unheld, like a MissionClock
    c.observe(5_000)                             # the vehicle says it is at 5 s: that is now 1.0
    Clock.t_wall += 1.0                          # 10 s of mission time pass by the wall clock...
    assert abs(c.now() - (1.0 + vclock.SLACK)) < 1e-9   # ...but the vehicle was silent: held
    c.observe(5_500)                             # it lived 0.5 s meanwhile
    Clock.t_wall += 1.0
    assert abs(c.now() - (1.5 + vclock.SLACK)) < 1e-9
    Clock.t_wall += vclock.UNHELD_WALL           # silent for good (a dead link): no longer held
    assert c.now() > 1.5 + vclock.SLACK + 10
    before = c.now()
    c.observe(1_000)                             # rebooted: time_boot_ms went back; never backwards here
    assert c.now() >= before
