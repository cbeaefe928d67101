"""One planner run, from the command line to the report: open the links and
the telemetry log, fly the mission, then print and write what happened."""
from __future__ import annotations

import asyncio
import json
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from ..clock import MissionClock
from ..errors import MavcoopError
from ..link.hub import Hub
from ..link.tlog import TlogWriter
from ..mission.model import Mission
from ..report.mapplot import MapData, draw
from .controller import MissionController, OperatorEvent, RunError, RunOptions
from .timeline import Timeline


@dataclass
class SessionConfig:
    mission: Mission
    connect: list[str] = field(default_factory=lambda: ["udpin:127.0.0.1:14550"])
    speedup: float = 1.0
    out_dir: Path = Path("out")
    options: RunOptions = field(default_factory=RunOptions)
    interactive: bool = False
    quiet: bool = False


def parse_event(text: str) -> OperatorEvent:
    """`TIME:ACTION:NAME` (ACTION kill, revive or land; time in mission
    seconds) -> OperatorEvent."""
    parts = text.split(":")
    if len(parts) != 3:
        raise MavcoopError(f"--event {text!r}: expected TIME:ACTION:AIRCRAFT, e.g. 120:kill:red")
    t, action, name = parts
    try:
        when = float(t)
    except ValueError:
        raise MavcoopError(f"--event {text!r}: time {t!r} is not a number of seconds") from None
    if not when >= 0:
        raise MavcoopError(f"--event {text!r}: time must be >= 0")
    if action not in ("kill", "revive", "land"):
        raise MavcoopError(f"--event {text!r}: unknown action {action!r} (known: kill, revive, land)")
    return OperatorEvent(when, action, name)


async def _prompt(controller: MissionController) -> None:
    """Operator console on stdin: kill / revive / land NAME, status, quit.

    stdin is read by a daemon thread (a blocking readline in the default
    executor would keep the process alive after the run ends)."""
    loop = asyncio.get_running_loop()
    lines: asyncio.Queue[str] = asyncio.Queue()

    def read() -> None:
        for line in sys.stdin:
            loop.call_soon_threadsafe(lines.put_nowait, line)
        loop.call_soon_threadsafe(lines.put_nowait, "")

    threading.Thread(target=read, name="operator-console", daemon=True).start()
    while True:
        line = await lines.get()
        if not line:
            return
        words = line.split()
        if not words:
            continue
        if words[0] in ("kill", "revive", "land") and len(words) == 2:
            print(controller.operator(words[0], words[1]), flush=True)
        elif words[0] == "status":
            print(status_table(controller), flush=True)
        elif words[0] in ("quit", "exit"):
            controller.stop("operator quit")
            return
        else:
            print("commands: kill NAME | revive NAME | land NAME | status | quit", flush=True)


def status_table(c: MissionController) -> str:
    rows = [f"{'aircraft':<10}{'sysid':>6}  {'status':<10}{'task':<12}{'alt m':>7}{'batt %':>8}"]
    for ac in c.state.aircraft.values():
        v = c.vehicle(ac)
        rows.append(f"{ac.name:<10}{ac.spec.sysid:>6}  {ac.status.value:<10}{ac.task or '-':<12}"
                    f"{v.alt:>7.1f}{v.battery_remaining:>8}")
    rows.append(f"{'task':<10}{'':>6}  {'status':<10}{'aircraft':<12}{'lanes flown':>15}")
    for t in c.state.tasks.values():
        rows.append(f"{t.name:<10}{'':>6}  {t.status.value:<10}{t.aircraft or '-':<12}"
                    f"{t.next_lane:>9} of {len(t.lanes)}")
    return "\n".join(rows)


async def run_session(cfg: SessionConfig) -> MissionController:
    clock = MissionClock(cfg.speedup)
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    tlog = TlogWriter(cfg.out_dir / f"{cfg.mission.name}.tlog", clock.unix)
    timeline = Timeline(echo=None if cfg.quiet else sys.stdout)
    hub = Hub(clock, tlog)
    try:
        for url in cfg.connect:
            await hub.connect(url)
        controller = MissionController(cfg.mission, hub, clock, timeline, cfg.options)
        prompt = asyncio.get_running_loop().create_task(_prompt(controller)) if cfg.interactive else None
        try:
            await controller.run()
        finally:
            if prompt is not None:
                prompt.cancel()
    finally:
        await hub.close()
        tlog.close()
    return controller


def write_report(c: MissionController, cfg: SessionConfig) -> dict[str, Path]:
    out = cfg.out_dir
    paths = {"tlog": out / f"{cfg.mission.name}.tlog"}
    data = MapData(
        cfg.mission, c.tracks, {t.name: t.lanes for t in c.state.tasks.values()},
        {a.name: a.death for a in c.state.aircraft.values() if a.death is not None},
        [(r.time, r.name, r.sense, *r.position) for r in c.advisories])
    paths["map"] = draw(data, out / f"{cfg.mission.name}-map.png")
    summary = {
        "mission": cfg.mission.name,
        "finished": c.finished_reason,
        "aircraft": {a.name: {"sysid": a.spec.sysid, "status": a.status.value,
                              "death_reason": a.death_reason} for a in c.state.aircraft.values()},
        "tasks": {t.name: {"status": t.status.value, "flown_by": t.flown_by,
                           "lanes": len(t.lanes), "next_lane": t.next_lane}
                  for t in c.state.tasks.values()},
        "timeline": [{"time": e.time, "kind": e.kind, "subject": e.subject, "text": e.text}
                     for e in c.timeline.events],
        "advisories": [{"time": r.time, "aircraft": r.name, "sense": r.sense, "target": r.target,
                        "intruder": r.intruder} for r in c.advisories],
        "phases": c.phases.summary(),
        "tcas": c.avoidance.summary() if c.avoidance is not None else None,
    }
    paths["summary"] = out / f"{cfg.mission.name}-run.json"
    paths["summary"].write_text(json.dumps(summary, indent=2))
    return paths


def final_report(c: MissionController, paths: dict[str, Path]) -> str:
    lines = ["", "== final statuses ==", status_table(c), "",
             "== phases (paper: Dell E6520, i7-2640M; ours: this machine) ==", c.phases.table(), "",
             "== files =="]
    lines += [f"{k:<8} {p}" for k, p in paths.items()]
    return "\n".join(lines)


def main_run(cfg: SessionConfig) -> int:
    try:
        controller = asyncio.run(run_session(cfg))
    except RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    paths = write_report(controller, cfg)
    print(final_report(controller, paths), flush=True)
    ok = controller.finished_reason == "all tasks done"
    return 0 if ok else 1
