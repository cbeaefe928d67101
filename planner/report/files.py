"""The run report in out/, all drawn from the run's .tlog (planner/report/
replay.py), so that `planner run` and `planner replay LOG` write the same
files: the map, the altitude plot, the timeline per aircraft and task, and
the phase table, and the statuses as a Gantt chart."""
from __future__ import annotations

import re
from pathlib import Path

from ..formats.atomic import write_atomic
from ..runtime.phases import phase_table
from .altplot import draw_altitude
from .gantt import draw_gantt
from .mapplot import draw
from .replay import RunLog

_TARGET = re.compile(r"^(CLIMB|DESCEND) to (-?\d+(?:\.\d+)?) m")


def timeline_text(log: RunLog) -> str:
    """Every event in order, as the run printed it."""
    return "\n".join(str(e) for e in log.events)


def timeline_markdown(log: RunLog) -> str:
    """Statuses per aircraft and per task (the paper's section II.A
    transitions, with times and reasons), then the whole timeline."""
    m = log.mission
    lines = [f"# Run of mission '{m.name}'", "", f"Read from `{log.path.name}`: {log.records} records "
             f"({log.by_direction['from vehicles']} from the vehicles, "
             f"{log.by_direction['to vehicles']} to them).", ""]
    if log.end is not None:
        lines += [f"Finished: {log.end.get('finished') or 'stopped'}.", ""]
    else:
        lines += ["The log ends before the run's end record (the run was cut short).", ""]
    for title, kind, names in (("Aircraft", "status", [a.name for a in m.aircraft]),
                               ("Tasks", "task", [t.name for t in m.tasks])):
        lines += [f"## {title}", ""]
        for name in names:
            lines += [f"### {name}", "", "| time (s) | transition | why |", "|---:|---|---|"]
            for e in log.events:
                if e.kind == kind and e.subject == name:
                    change, _, why = e.text.partition(": ")
                    lines.append(f"| {e.time:.1f} | {change} | {why} |")
            lines.append("")
    lines += ["## Timeline", "", "```", timeline_text(log), "```", ""]
    if log.phases:
        lines += ["## Phases", "", "```", phase_table(log.phases), "```", ""]
    return "\n".join(lines)


def manoeuvres(log: RunLog) -> list[tuple[float, float, str]]:
    """(start, end, aircraft) of each TCAS manoeuvre: from its first advisory
    to its "clear of conflict" (or the end of the log)."""
    spans, open_at = [], {}
    end = max((e.time for e in log.events), default=0.0)
    for e in log.events:
        if e.kind != "tcas" or "/" in e.subject:
            continue
        if _TARGET.match(e.text):
            open_at.setdefault(e.subject, e.time)
        elif e.text.startswith("clear of conflict") and e.subject in open_at:
            spans.append((open_at.pop(e.subject), e.time, e.subject))
    spans += [(t, end, name) for name, t in open_at.items()]
    return spans


def write_run_files(log: RunLog, out_dir: Path | str, stem: str) -> dict[str, Path]:
    out = Path(out_dir)
    data = log.map_data()
    deaths_at = {}
    for e in log.events:
        if e.kind == "status" and "-> DEAD" in e.text:
            deaths_at[e.subject] = e.time
    targets = {}
    for e in log.events:
        hit = _TARGET.match(e.text) if e.kind == "tcas" else None
        if hit:
            targets[(e.time, e.subject)] = float(hit.group(2))
    paths = {"map": draw(data, out / f"{stem}-map.png"),
             "altitude": draw_altitude(data, deaths_at, out / f"{stem}-altitude.png", targets,
                                       manoeuvres(log)),
             "statuses": draw_gantt(log.events, [a.name for a in log.mission.aircraft],
                                    [t.name for t in log.mission.tasks],
                                    f"mission '{log.mission.name}': statuses over time",
                                    out / f"{stem}-statuses.png"),
             "timeline": write_atomic(out / f"{stem}-timeline.md", timeline_markdown(log))}
    if log.phases:
        paths["phases"] = write_atomic(out / f"{stem}-phases.txt", phase_table(log.phases) + "\n")
    return paths
