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
from ..formats.export import MissionExporter
from ..link.forward import Forwarder
from ..link.hub import Hub
from ..link.mission_client import TransferOutcome
from ..link.signing import Signing, SigningKey
from ..link.tlog import TlogWriter
from ..mission.amend import USAGE as ADD_USAGE
from ..mission.amend import AmendError, amend, parse_add_command
from ..mission.model import Mission
from ..report.files import write_run_files
from ..report.journal import JournalWriter
from ..report.replay import read_log
from . import event_loop
from .controller import MissionController, OperatorEvent, RunError, RunOptions
from .missions import PlannedMission
from .state import Aircraft
from .terminal import Progress
from .timeline import Event, Timeline


@dataclass
class SessionConfig:
    mission: Mission
    connect: list[str] = field(default_factory=lambda: ["udpin:127.0.0.1:14550"])
    speedup: float = 1.0
    out_dir: Path = Path("out")
    options: RunOptions = field(default_factory=RunOptions)
    interactive: bool = False
    quiet: bool = False
    http: int | None = None                  # live map port (0: any free one)
    http_host: str = "127.0.0.1"
    forward: list[str] = field(default_factory=list)   # --forward connection strings
    signing_key: SigningKey | None = None   # MAVLink 2 signing: sign all, accept only signed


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
    """Operator console on stdin: kill / revive / land NAME, add a waypoint
    or task, status, quit.

    stdin is read by a daemon thread (a blocking readline in the default
    executor would keep the process alive after the run ends)."""
    loop = asyncio.get_running_loop()
    lines: asyncio.Queue[str] = asyncio.Queue()

    def read() -> None:
        for line in sys.stdin:
            loop.call_soon_threadsafe(lines.put_nowait, line)
        loop.call_soon_threadsafe(lines.put_nowait, "")

    threading.Thread(target=read, name="operator-console", daemon=True).start()
    document = Path(controller.mission.source).read_bytes()
    while True:
        line = await lines.get()
        if not line:
            return
        words = line.split()
        if not words:
            continue
        if words[0] in ("kill", "revive", "land") and len(words) == 2:
            print(controller.operator(words[0], words[1]), flush=True)
        elif words[0] == "add":
            try:
                document, mission = amend(document, controller.mission.source,
                                          parse_add_command(line.strip()[3:]))
            except AmendError as exc:
                print(exc, flush=True)
            else:
                print(controller.amend(mission, document), flush=True)
        elif words[0] == "status":
            print(status_table(controller), flush=True)
        elif words[0] in ("quit", "exit"):
            controller.stop("operator quit")
            return
        else:
            print("commands: kill NAME | revive NAME | land NAME | status | quit | "
                  f"{ADD_USAGE}", flush=True)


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


class ExportingController(MissionController):
    """The controller that also writes every mission it uploads as .plan and
    .waypoints files (planner/formats/export.py)."""

    exporter: MissionExporter
    journal: JournalWriter | None = None

    def amend(self, mission: Mission, document: bytes | None = None) -> str:
        said = super().amend(mission, document)
        self.exporter.mission = mission
        if self.journal is not None and document is not None:
            # replay reads the mission as amended, so tasks added at run time draw too
            self.journal.record("amend", t=self.now(), mission_xml=document.decode("utf-8"))
        return said

    async def upload(self, ac: Aircraft, plan: PlannedMission) -> TransferOutcome:
        result = await super().upload(ac, plan)
        if result.ok and ac.profile is not None:
            task = self.state.tasks[ac.task] if ac.task is not None else None
            self.exporter.write(ac.spec, list(plan.items), home_at_seq0=ac.profile.home_at_seq0,
                                task=task.spec if task else None,
                                lane_end_seqs=plan.lane_end_seq if task else {},
                                altitude=self._task_altitude(task) if task else 0.0)
        return result


def _journal_start(journal: JournalWriter, cfg: SessionConfig, clock: MissionClock) -> None:
    """The mission file goes into the log, so a replay needs nothing else."""
    try:
        xml: str | None = Path(cfg.mission.source).read_text(encoding="utf-8-sig")
    except OSError:
        xml = None   # a mission not read from a file: replay will ask for --mission
    journal.record("start", unix0=clock.unix() - clock.now(), speedup=cfg.speedup,
                   mission_file=str(cfg.mission.source), mission_xml=xml)


def _journal_end(journal: JournalWriter, c: MissionController) -> None:
    journal.record(
        "end", finished=c.finished_reason,
        lanes={t.name: [[ln.index, *ln.start, *ln.end] for ln in t.lanes] for t in c.state.tasks.values()},
        advisories=[{"time": r.time, "aircraft": r.name, "sense": r.sense, "target": r.target,
                     "intruder": r.intruder, "position": list(r.position)} for r in c.advisories],
        phases=c.phases.summary(),
        aircraft={a.name: a.status.value for a in c.state.aircraft.values()},
        tasks={t.name: t.status.value for t in c.state.tasks.values()})


async def run_session(cfg: SessionConfig) -> MissionController:
    clock = MissionClock(cfg.speedup)
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    tlog = TlogWriter(cfg.out_dir / f"{cfg.mission.name}.tlog", clock.unix)
    journal = JournalWriter(tlog.write)
    _journal_start(journal, cfg, clock)
    timeline = Timeline(echo=None if cfg.quiet else sys.stdout)

    def to_journal(e: Event) -> None:
        journal.record("event", t=e.time, event=e.kind, subject=e.subject, text=e.text)

    timeline.listeners.append(to_journal)
    signing = Signing(cfg.signing_key, clock.unix_wall) if cfg.signing_key is not None else None
    hub = Hub(clock, tlog, signing=signing)
    forwarders: list[Forwarder] = []
    try:
        for url in cfg.connect:
            await hub.connect(url)
        controller = ExportingController(cfg.mission, hub, clock, timeline, cfg.options)
        controller.exporter = MissionExporter(cfg.mission, cfg.out_dir)
        controller.journal = journal
        for url in cfg.forward:
            forwarders.append(await Forwarder(hub, url).open())
        web = None
        if cfg.http is not None:
            from ..web.feed import LiveFeed   # only when asked: keeps the planner's start quick
            from ..web.server import LiveMapServer
            web = await LiveMapServer(LiveFeed(controller), cfg.http_host, cfg.http).start()
            print(f"live map: {web.url}", flush=True)
        progress = None if cfg.quiet else Progress(controller).start()
        prompt = asyncio.get_running_loop().create_task(_prompt(controller)) if cfg.interactive else None
        try:
            await controller.run()
        finally:
            if prompt is not None:
                prompt.cancel()
            if progress is not None:
                await progress.stop()
            if web is not None:
                await web.close()
            _journal_end(journal, controller)
    finally:
        for f in forwarders:
            f.close()
        await hub.close()
        tlog.close()
    return controller


def write_report(c: MissionController, cfg: SessionConfig) -> dict[str, Path]:
    out = cfg.out_dir
    paths = {"tlog": out / f"{cfg.mission.name}.tlog"}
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
        "uploads": [{"time": u.time, "aircraft": u.name, "sysid": u.sysid, "items": u.items,
                     "result": u.result, "detail": u.detail, "item": u.item, "crc": u.crc}
                    for u in c.uploads],
        "phases": c.phases.summary(),
        # for tools that line the tlog (stamped unix_start + mission time) up with the timeline
        "unix_start": c.clock.unix() - c.clock.now(),
        "speedup": c.clock.speedup,
        "link": {"received": c.hub.received, "sent": c.hub.sent, "bad_packets": c.hub.bad_packets},
        "tcas": c.avoidance.summary() if c.avoidance is not None else None,
    }
    # The summary first: the pictures of a large fleet take a while to draw,
    # and a tool that only wants the figures (scripts/bench) need not wait.
    summary_file = out / f"{cfg.mission.name}-run.json"
    summary_file.write_text(json.dumps(summary, indent=2))
    # The pictures, timeline and phase table come from the log, by the code
    # `planner replay` runs, so a replay redraws the same files.
    paths.update(write_run_files(read_log(paths["tlog"]), out, cfg.mission.name))
    paths["summary"] = summary_file
    return paths


def final_report(c: MissionController, paths: dict[str, Path]) -> str:
    lines = ["", "== final statuses ==", status_table(c), "",
             "== phases (paper: Dell E6520, i7-2640M; ours: this machine) ==", c.phases.table(), "",
             "== files =="]
    lines += [f"{k:<9} {p}" for k, p in paths.items()]
    if isinstance(c, ExportingController) and c.exporter.counts:
        lines.append(f"missions  {c.exporter.out_dir}/<aircraft>.plan and .waypoints (last upload), "
                     f"{c.exporter.out_dir / 'missions'}/ (all {sum(c.exporter.counts.values())})")
    return "\n".join(lines)


def main_run(cfg: SessionConfig) -> int:
    try:
        controller = event_loop.run(run_session(cfg))
    except RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    paths = write_report(controller, cfg)
    print(final_report(controller, paths), flush=True)
    ok = controller.finished_reason == "all tasks done"
    return 0 if ok else 1
