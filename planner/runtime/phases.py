"""Phase timing in the paper's terms (initialisation, starting, executing,
updating): the time the planner spent computing, and the wall time each phase
took including its MAVLink exchanges (flight time excluded).

Compute is deciding and building missions: the CPU time of the planner's
thread in those spans (time.thread_time), which time spent waiting for the
core on a busy machine does not inflate (the bench's machine, at load 2,
read 0.9 to 1.4 ms of wall clock for the same 0.7 ms of CPU). Recording
what was decided (the timeline's terminal line and journal frames, I/O that
the initialisation phase always did outside its compute) is kept apart, as
`record_ms` (its wall time); its CPU is not counted as compute."""
from __future__ import annotations

import statistics
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterator

PHASES = ("initialisation", "starting", "executing", "updating")
PAPER_MS = {"initialisation": 120, "starting": 326, "executing": 97, "updating": 305}


@dataclass
class PhaseSample:
    compute: float = 0.0   # CPU seconds of planner computation
    wall: float = 0.0      # seconds from the phase's start to its last exchange done
    record: float = 0.0    # seconds of recording events within the compute spans


@dataclass
class PhaseClock:
    samples: dict[str, list[PhaseSample]] = field(default_factory=lambda: {p: [] for p in PHASES})
    # cumulative wall and CPU seconds spent recording (Timeline.recording,
    # recording_cpu), read around compute spans
    recorded: Callable[[], float] = lambda: 0.0
    recorded_cpu: Callable[[], float] = lambda: 0.0

    @contextmanager
    def phase(self, name: str) -> Iterator[PhaseSample]:
        sample = PhaseSample()
        t0 = time.perf_counter()
        try:
            yield sample
        finally:
            sample.wall = time.perf_counter() - t0
            self.samples[name].append(sample)

    @contextmanager
    def computing(self, sample: PhaseSample) -> Iterator[None]:
        c0, r0, rc0 = time.thread_time(), self.recorded(), self.recorded_cpu()
        try:
            yield
        finally:
            sample.compute += time.thread_time() - c0 - (self.recorded_cpu() - rc0)
            sample.record += self.recorded() - r0

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for name in PHASES:
            got = self.samples[name]
            out[name] = {
                "count": len(got),
                "compute_ms": statistics.median(s.compute for s in got) * 1e3 if got else float("nan"),
                "wall_ms": statistics.median(s.wall for s in got) * 1e3 if got else float("nan"),
                "record_ms": statistics.median(s.record for s in got) * 1e3 if got else float("nan"),
                "paper_ms": PAPER_MS[name],
            }
        return out

    def table(self) -> str:
        return phase_table(self.summary())


def phase_table(summary: dict[str, dict[str, float]]) -> str:
    """The phase table beside the paper's figures, from a summary (live or
    read back from a run's log)."""
    rows = ["phase            runs  compute ms   wall ms (with MAVLink)   paper ms",
            "---------------  ----  ----------   ----------------------   --------"]
    for name, s in summary.items():
        rows.append(f"{name:<15}  {s['count']:>4}  {s['compute_ms']:>10.3f}   "
                    f"{s['wall_ms']:>22.2f}   {s['paper_ms']:>8}")
    return "\n".join(rows)
