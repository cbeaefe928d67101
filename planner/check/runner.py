"""Runs the checks in order against one vehicle and leaves it as it was.

A check that needs another (`needs`) is skipped when that one did not pass,
so one fault is reported once, where it is, and not again by every check
built on it. Whatever happens (a FAIL, a checker error, Ctrl-C or SIGTERM),
the guard then uploads back the vehicle's own mission, fence and rally
points, and its parameter values and stream rates, before the report."""
from __future__ import annotations

import asyncio
import signal
import sys
from typing import Sequence

from ..clock import MissionClock
from ..profiles import UnsupportedAutopilot, profile_for
from . import command, heartbeat, mission, params, telemetry, version
from .base import Check, CheckFailed, CheckSkipped, Context, Guard, Options
from .probe import Probe
from .report import CheckResult, Report, Status

READ_ONLY: list[Check] = (heartbeat.CHECKS + version.CHECKS + telemetry.CHECKS + command.CHECKS
                          + params.CHECKS + mission.CHECKS + version.CAPABILITY_CHECKS)


def checks_for(options: Options) -> list[Check]:
    checks = list(READ_ONLY)
    if options.flight:
        from . import flight
        checks += flight.CHECKS
    if options.only:
        checks = [c for c in checks if c.group in options.only or c.name in options.only]
    return checks


def _progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


async def _run_one(ctx: Context, check: Check, report: Report) -> CheckResult:
    probe = ctx.probe
    unmet = [f"{n} ({r.status.value if (r := report.get(n)) else 'not run'})"
             for n in check.needs if (r := report.get(n)) is None or r.status is not Status.PASS]
    if unmet:
        return CheckResult(check.name, check.group, Status.SKIP, check.required,
                           f"needs {', '.join(unmet)}", started=probe.now())
    mark, t0 = probe.mark(), probe.now()
    _progress(f"[{t0:7.1f}s] {check.name} ...")
    try:
        summary, status, evidence = await check.run(ctx), Status.PASS, []
    except CheckSkipped as exc:
        summary, status, evidence = str(exc), Status.SKIP, []
    except CheckFailed as exc:
        summary, status = exc.summary, Status.FAIL
        evidence = exc.evidence + probe.evidence(mark, check.topics)
    except (asyncio.CancelledError, KeyboardInterrupt):
        raise
    except Exception as exc:       # a checker bug must not leave the vehicle changed
        summary, status = f"checker error: {type(exc).__name__}: {exc}", Status.FAIL
        evidence = probe.evidence(mark, check.topics)
    return CheckResult(check.name, check.group, status, check.required, summary, evidence,
                       started=t0, duration=probe.now() - t0)


async def _run_all(ctx: Context, checks: Sequence[Check], report: Report) -> None:
    for check in checks:
        report.add(await _run_one(ctx, check, report))


async def run_checks(url: str, sysid: int, clock: MissionClock, options: Options,
                     checks: Sequence[Check] | None = None) -> Report:
    probe = Probe(url, sysid, clock)
    report = Report(url, sysid, clock.speedup)
    guard = Guard()
    await probe.open(options.timeout)
    try:
        state = probe.state
        ctx = Context(probe, options, guard)
        try:
            ctx.profile = profile_for(state.autopilot, state.vehicle_type)
        except UnsupportedAutopilot:
            ctx.profile = None
        report.vehicle = (ctx.profile.name if ctx.profile else "unknown family") + \
            f" (autopilot {state.autopilot}, type {state.vehicle_type})"
        if options.flight:
            from . import flight
            await flight.preflight(ctx)
        await _guarded(ctx, checks if checks is not None else checks_for(options), report)
    finally:
        await probe.close()
    return report


async def _guarded(ctx: Context, checks: Sequence[Check], report: Report) -> None:
    loop = asyncio.get_running_loop()
    task = asyncio.ensure_future(_run_all(ctx, checks, report))
    signals = (signal.SIGINT, signal.SIGTERM)

    def stop() -> None:
        if not report.interrupted:
            report.interrupted = True
            _progress("interrupted: restoring the vehicle, then stopping")
            task.cancel()
    for sig in signals:
        loop.add_signal_handler(sig, stop)
    try:
        try:
            await task
        except asyncio.CancelledError:
            report.interrupted = True
        _progress("restoring what the checks changed ...")
        done, failed = await ctx.guard.restore(ctx.probe)
        report.restored = done + [f"NOT RESTORED: {f}" for f in failed]
        if failed:
            report.add(CheckResult("restore", "restore", Status.FAIL, True,
                                   "could not put back: " + "; ".join(failed)))
    finally:
        for sig in signals:
            loop.remove_signal_handler(sig)
