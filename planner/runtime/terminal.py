"""The run's progress on the terminal while it flies.

On a terminal: a live status table (rich) under the scrolling timeline,
redrawn twice a second. Into a pipe or a file: one plain `fleet` line
whenever a status, a task's holder, its lanes flown or an advisory changes,
never a redraw, so logs and tests read cleanly.
"""
from __future__ import annotations

import asyncio
import io
import sys
from typing import TextIO

from .controller import MissionController

REFRESH_WALL = 0.5    # wall seconds between redraws / checks


def fleet_key(c: MissionController) -> tuple:
    """What a reader of the plain lines wants to hear about when it changes."""
    return (tuple((a.name, a.status.value, a.task, c.in_resolution(a.spec.sysid))
                  for a in c.state.aircraft.values()),
            tuple((t.name, t.status.value, t.aircraft, t.next_lane, len(t.lanes))
                  for t in c.state.tasks.values()))


def fleet_line(c: MissionController) -> str:
    """One line: every aircraft and task, e.g.
    `  123.4s  fleet     red WORKING S1-S2 | ... || S1-S2 3/6 red | ...`."""
    parts = []
    for a in c.state.aircraft.values():
        ra = " RA" if c.in_resolution(a.spec.sysid) else ""
        parts.append(f"{a.name} {a.status.value}{' ' + a.task if a.task else ''}{ra}")
    tasks = [f"{t.name} {t.status.value} {t.next_lane}/{len(t.lanes)}"
             f"{' ' + t.aircraft if t.aircraft else ''}" for t in c.state.tasks.values()]
    return f"{c.now():8.1f}s  {'fleet':<9} {' | '.join(parts)} || {' | '.join(tasks)}"


def _style(color: str) -> str:
    """The aircraft's colour as a rich style, or none if rich has no such name."""
    from rich.errors import StyleSyntaxError
    from rich.style import Style
    try:
        Style.parse(color)
    except StyleSyntaxError:
        return ""
    return color


def rich_view(c: MissionController):
    """The live table: aircraft (in their colours) and task progress bars."""
    from rich.console import Group
    from rich.progress_bar import ProgressBar
    from rich.table import Table
    from rich.text import Text

    style = {"UNSTARTED": "dim", "ALIVE": "green", "WORKING": "bold cyan", "DEAD": "bold white on grey23",
             "UNALLOCATED": "dim", "ALLOCATED": "yellow", "DONE": "green", "FAILED": "red"}
    fleet = Table(title=f"{c.mission.name}  t = {c.now():.1f} s", title_justify="left",
                  expand=False, pad_edge=False)
    for col in ("aircraft", "sysid", "status", "task", "alt m", "batt %", "TCAS"):
        fleet.add_column(col, justify="right" if col in ("sysid", "alt m", "batt %") else "left")
    latest = {r.name: r for r in c.advisories}
    for a in c.state.aircraft.values():
        v = c.vehicle(a)
        ra = latest.get(a.name) if c.in_resolution(a.spec.sysid) else None
        fleet.add_row(Text(a.name, style=_style(a.spec.color)),
                      str(a.spec.sysid), Text(a.status.value, style=style[a.status.value]),
                      a.task or "-", "-" if v.alt != v.alt else f"{v.alt:.0f}",
                      "-" if v.battery_remaining < 0 else str(v.battery_remaining),
                      "" if ra is None else f"{'CLIMB' if ra.sense > 0 else 'DESCEND'} {ra.target:.0f} m")
    tasks = Table(expand=False, pad_edge=False, show_header=True)
    for col in ("task", "status", "aircraft", "lanes flown", ""):
        tasks.add_column(col)
    for t in c.state.tasks.values():
        total = max(1, len(t.lanes))
        tasks.add_row(t.name, Text(t.status.value, style=style[t.status.value]), t.aircraft or "-",
                      ProgressBar(total=total, completed=t.next_lane if t.lanes else 0, width=24),
                      f"{t.next_lane}/{len(t.lanes)}")
    return Group(fleet, tasks)


class Progress:
    """Shows the run's progress on `stream` until stopped."""

    def __init__(self, c: MissionController, stream: TextIO | None = None) -> None:
        self.c = c
        self.stream = stream if stream is not None else sys.stdout
        self.live = None
        self._task: asyncio.Task | None = None
        self._last: tuple | None = None
        self._echo = c.timeline.echo
        self._lines: io.StringIO | None = None

    def start(self) -> "Progress":
        if self.stream.isatty():
            from rich.console import Console
            from rich.live import Live
            redirect = self.stream is sys.stdout
            self.live = Live(rich_view(self.c), console=Console(file=self.stream), auto_refresh=False,
                             redirect_stdout=redirect, redirect_stderr=False)
            self.live.start()
            if self._echo is not None:
                # Timeline lines wait here and scroll out above the table at
                # the next redraw: printed at once, each would redraw the
                # table inside the phase being timed.
                self.c.timeline.echo = self._lines = io.StringIO()
        self._task = asyncio.get_running_loop().create_task(self._loop())
        return self

    def _tick(self) -> None:
        if self.live is not None:
            if self._lines is not None and self._lines.tell():
                self.live.console.print(self._lines.getvalue(), end="", markup=False,
                                        highlight=False, soft_wrap=True)
                self._lines.seek(0)
                self._lines.truncate()
            self.live.update(rich_view(self.c), refresh=True)
            return
        key = fleet_key(self.c)
        if key != self._last:
            self._last = key
            print(fleet_line(self.c), file=self.stream, flush=True)

    async def _loop(self) -> None:
        while True:
            self._tick()
            await asyncio.sleep(REFRESH_WALL)

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)
        self._tick()
        if self.live is not None:
            self.live.stop()
            self.c.timeline.echo = self._echo
