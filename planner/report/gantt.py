"""The run's statuses as a Gantt chart: one bar per aircraft and per task,
coloured by status over mission time (the paper's section II.A statuses),
with the task each aircraft flew written on its WORKING spans."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..runtime.timeline import Event  # noqa: E402
from .mapplot import save_figure  # noqa: E402

AIRCRAFT_COLOURS = {"UNSTARTED": "#d9d9d9", "ALIVE": "#74c476", "WORKING": "#fd8d3c", "DEAD": "#252525"}
TASK_COLOURS = {"UNALLOCATED": "#d9d9d9", "ALLOCATED": "#fd8d3c", "DONE": "#74c476", "FAILED": "#de2d26"}


def status_spans(events: list[Event], kind: str, name: str, first: str,
                 end: float) -> list[tuple[float, float, str, str]]:
    """(start, end, status, why) for one aircraft ("status") or task ("task"),
    from the "A -> B: why" transitions of the timeline."""
    spans, since, status, why = [], 0.0, first, ""
    for e in events:
        if e.kind != kind or e.subject != name:
            continue
        change, _, reason = e.text.partition(": ")
        _, _, new = change.partition(" -> ")
        if not new:
            continue
        spans.append((since, e.time, status, why))
        since, status, why = e.time, new.strip(), reason
    spans.append((since, end, status, why))
    return spans


def draw_gantt(events: list[Event], aircraft: list[str], tasks: list[str], title: str,
               path: Path | str) -> Path:
    end = max((e.time for e in events), default=1.0) * 1.03   # the final statuses stay visible
    instant = 0.004 * end    # a status held for no time (FAILED, then at once UNALLOCATED) is a tick
    rows = [(f"aircraft {a}", status_spans(events, "status", a, "UNSTARTED", end), AIRCRAFT_COLOURS)
            for a in aircraft]
    rows += [(f"task {t}", status_spans(events, "task", t, "UNALLOCATED", end), TASK_COLOURS) for t in tasks]
    fig, ax = plt.subplots(figsize=(12, 0.55 * len(rows) + 1.8))
    for y, (_, spans, colours) in enumerate(reversed(rows)):
        held = [sp for sp in spans if sp[1] > sp[0]]
        ticks = [sp for sp in spans if sp[1] <= sp[0] and sp[2] in ("FAILED", "DEAD")]
        for t0, t1, status, _ in ticks:
            ax.barh(y, instant, left=t0, height=0.85, color=colours[status], zorder=3)
        for t0, t1, status, why in held:
            ax.barh(y, t1 - t0, left=t0, height=0.6, color=colours.get(status, "#9e9ecf"),
                    edgecolor="white", lw=0.5)
            label = why.removeprefix("task ") if status in ("WORKING", "ALLOCATED") else ""
            if label and t1 - t0 > 0.06 * end:
                ax.text((t0 + t1) / 2, y, label, ha="center", va="center", fontsize=8)
    ax.set_yticks(range(len(rows)), [r[0] for r in reversed(rows)])
    ax.set_xlim(0, end)
    ax.set_xlabel("mission time (s)")
    ax.set_title(title)
    ax.grid(axis="x", alpha=0.3)
    legend = [Patch(color=c, label=f"aircraft {s}") for s, c in AIRCRAFT_COLOURS.items()]
    legend += [Patch(color=c, label=f"task {s}") for s, c in TASK_COLOURS.items() if s not in ("UNALLOCATED",)]
    ax.legend(handles=legend, loc="upper center", bbox_to_anchor=(0.5, -0.25 if len(rows) > 3 else -0.4),
              ncol=4, fontsize=8, frameon=False)
    return save_figure(fig, path)
