"""The run's progress on the terminal: a rich table on a terminal, plain
lines only on change into a pipe, from a real controller's state."""
from __future__ import annotations

import asyncio
import io
import re

from planner.clock import MissionClock
from planner.coverage import Lane
from planner.link.hub import Hub
from planner.mission.model import AircraftStatus, TaskStatus
from planner.mission.xmlio import load_mission
from planner.runtime.controller import MissionController
from planner.runtime.terminal import REFRESH_WALL, Progress, fleet_line
from planner.runtime.timeline import Timeline

from .support import ROOT


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _controller(echo=None) -> MissionController:
    mission = load_mission(ROOT / "missions" / "paper.xml")
    clock = MissionClock(speedup=20.0)
    return MissionController(mission, Hub(clock), clock, Timeline(echo=echo))


def _give(c: MissionController, aircraft: str, task: str, lanes_done: int, lanes: int) -> None:
    ac, t = c.state.aircraft[aircraft], c.state.tasks[task]
    t.lanes = [Lane(i, (0.0, 100.0 * i), (300.0, 100.0 * i)) for i in range(lanes)]
    t.next_lane, ac.task, t.aircraft = lanes_done, task, aircraft
    c.state.set_aircraft(c.now(), ac, AircraftStatus.WORKING, f"task {task}")
    c.state.set_task(c.now(), t, TaskStatus.ALLOCATED, f"to {aircraft}")


async def _ticks(n: int) -> None:
    await asyncio.sleep(REFRESH_WALL * n)


def test_plain_lines_only_when_something_changes():
    async def scenario() -> list[str]:
        c = _controller()
        out = io.StringIO()
        progress = Progress(c, out).start()
        await _ticks(4)                       # four checks, nothing changed: one line
        _give(c, "red", "S1-S2", 1, 4)
        await _ticks(3)
        c.vehicle(c.state.aircraft["red"]).alt = 81.0   # altitude alone is no news
        await _ticks(3)
        await progress.stop()
        return out.getvalue().splitlines()

    lines = asyncio.run(scenario())
    assert len(lines) == 2, lines
    assert re.fullmatch(r"\s*\d+\.\ds  fleet     red UNSTARTED \| yellow UNSTARTED \| blue UNSTARTED "
                        r"\|\| S1-S2 UNALLOCATED 0/0 \| S2-S3 UNALLOCATED 0/0", lines[0]), lines[0]
    assert "red WORKING S1-S2 |" in lines[1] and "S1-S2 ALLOCATED 1/4 red" in lines[1]
    assert "\x1b[" not in "".join(lines)      # no colour codes into a pipe


def test_fleet_line_names_every_aircraft_and_task():
    c = _controller()
    _give(c, "yellow", "S2-S3", 3, 5)
    line = fleet_line(c)
    for name in ("red UNSTARTED", "yellow WORKING S2-S3", "blue UNSTARTED", "S1-S2 UNALLOCATED 0/0",
                 "S2-S3 ALLOCATED 3/5 yellow"):
        assert name in line, line


def test_rich_table_on_a_terminal_and_the_timeline_still_printed():
    async def scenario() -> str:
        screen = Terminal()
        c = _controller(echo=screen)
        progress = Progress(c, screen).start()
        _give(c, "red", "S1-S2", 2, 4)
        c.state.set_aircraft(c.now(), c.state.aircraft["blue"], AircraftStatus.DEAD, "battery")
        await _ticks(3)
        await progress.stop()
        return screen.getvalue()

    text = asyncio.run(scenario())
    plain = re.sub(r"\x1b\[[0-9;?]*[a-zA-Z]", "", text)
    assert "\x1b[" in text                       # a terminal gets colour
    assert re.search(r"red\s*│\s*1\s*│\s*WORKING\s*│\s*S1-S2", plain), plain[-2000:]
    assert re.search(r"blue\s*│\s*3\s*│\s*DEAD", plain), plain[-2000:]
    assert re.search(r"S1-S2\s*│\s*ALLOCATED\s*│\s*red\s*│.*│\s*2/4", plain), plain[-2000:]
    assert "fleet " not in plain                 # no plain lines on a terminal
    # the timeline scrolls above the table, once per line
    assert plain.count("status    red      UNSTARTED -> WORKING: task S1-S2") == 1, plain[-2000:]
    assert plain.count("status    blue     UNSTARTED -> DEAD: battery") == 1


def test_fixed_wings_take_off_before_multirotors_whatever_the_file_order(tmp_path):
    """A plane climbing out low through a multirotor's standby point is a
    conflict TCAS may not solve (the soak: 8 m and 2 m); the multirotors,
    which go straight up, are launched after every plane."""
    text = (ROOT / "missions" / "mixed.xml").read_text()
    lines = text.splitlines(keepends=True)
    copters = [i for i, ln in enumerate(lines) if "<aircraft" in ln and 'type="multirotor"' in ln]
    planes = [i for i, ln in enumerate(lines) if "<aircraft" in ln and 'type="fixedwing"' in ln]
    # each <aircraft .../> spans two lines here: swap the blocks so the copters come first
    block = lambda idx: [ln for i in idx for ln in lines[i:i + 2]]   # noqa: E731
    first = min(planes + copters)
    last = max(planes + copters) + 2
    reordered = lines[:first] + block(copters) + block(planes) + lines[last:]
    f = tmp_path / "copters-first.xml"
    f.write_text("".join(reordered))
    mission = load_mission(f)
    assert [a.type.value for a in mission.aircraft][:2] == ["multirotor", "multirotor"]
    clock = MissionClock(speedup=20.0)
    c = MissionController(mission, Hub(clock), clock, Timeline())
    assert [a.name for a in c.launch_order()] == ["red", "blue", "green", "orange"]
