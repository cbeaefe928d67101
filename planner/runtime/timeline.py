"""The run's timeline: what happened, when (mission seconds), to whom."""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from time import perf_counter as _clock
from time import thread_time as _cpu
from typing import Callable, TextIO


@dataclass(frozen=True)
class Event:
    time: float
    kind: str        # launch, status, allocate, tcas, failure, takeover, done, ...
    subject: str
    text: str

    def __str__(self) -> str:
        return f"{self.time:8.1f}s  {self.kind:<9} {self.subject:<8} {self.text}"


@dataclass
class Timeline:
    echo: TextIO | None = None
    events: list[Event] = field(default_factory=list)
    listeners: list[Callable[[Event], None]] = field(default_factory=list)   # e.g. the log's journal

    # Wall seconds spent recording events (the terminal line, the journal's
    # frames): I/O, which the phase timings report apart from compute; and
    # the CPU seconds of this thread that took, taken out of compute.
    recording: float = 0.0
    recording_cpu: float = 0.0

    def add(self, time: float, kind: str, subject: str, text: str) -> Event:
        event = Event(time, kind, subject, text)
        self.events.append(event)
        t0, c0 = _clock(), _cpu()
        if self.echo is not None:
            print(event, file=self.echo, flush=True)
        for listener in self.listeners:
            listener(event)
        self.recording_cpu += _cpu() - c0
        self.recording += _clock() - t0
        return event

    def of_kind(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]


def stdout_timeline() -> Timeline:
    return Timeline(echo=sys.stdout)
