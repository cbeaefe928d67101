"""The paper's starting decision in one process (issue #7): how much work it
is, and what this machine makes of work it has not just done.

A run's starting phase decides once, after seconds of other work. On this
machine code that has not run in the last few milliseconds runs several
times slower than the same code run back to back (caches and branch
predictors refilled). So the figure a run reports is the decision cold, and
two numbers tell the decision's cost apart from the machine's:

  * instructions: the decision's user-mode instruction count, read from the
    CPU's counter (perf_event_open); the same on any x86-64 machine with
    this Python, whatever its load. "n/a" where the kernel does not let a
    process count (perf_event_paranoid, some containers).
  * CPU ms back to back and after a pause (median of runs), beside a fixed
    yardstick (an 8-item list comprehension) timed the same two ways: the
    yardstick's ratio is the machine's cold penalty, not ours.

The decision is the controller's own (_commit: allocate, lay lanes, check
endurance, build the missions, set the statuses), the paper's fleet
circling its standby points with their standby missions built, as a run
has them when it starts. Prints a table and the machine; --json writes it.
"""
from __future__ import annotations

import argparse
import asyncio
import ctypes
import json
import os
import statistics
import struct
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from bench_sitl import machine  # noqa: E402

PAUSE = 0.05        # s of sleep before a cold run: a run's decision comes after far longer


class InstructionCounter:
    """This thread's user-mode instructions retired (Linux perf_event_open)."""

    _SYSCALL = {"x86_64": 298, "aarch64": 241}

    class _Attr(ctypes.Structure):
        _fields_ = [("type", ctypes.c_uint32), ("size", ctypes.c_uint32), ("config", ctypes.c_uint64),
                    ("sample_period", ctypes.c_uint64), ("sample_type", ctypes.c_uint64),
                    ("read_format", ctypes.c_uint64), ("flags", ctypes.c_uint64),
                    ("wakeup_events", ctypes.c_uint32), ("bp_type", ctypes.c_uint32),
                    ("config1", ctypes.c_uint64), ("config2", ctypes.c_uint64)]

    def __init__(self) -> None:
        self.fd = -1
        number = self._SYSCALL.get(os.uname().machine)
        if number is None:
            return
        attr = self._Attr(type=0, size=ctypes.sizeof(self._Attr), config=1)   # HARDWARE, INSTRUCTIONS
        attr.flags = (1 << 5) | (1 << 6)                                      # exclude_kernel, exclude_hv
        libc = ctypes.CDLL(None, use_errno=True)
        libc.syscall.restype = ctypes.c_long
        self.fd = libc.syscall(number, ctypes.byref(attr), 0, -1, -1, 0)

    @property
    def available(self) -> bool:
        return self.fd >= 0

    def read(self) -> int:
        return struct.unpack("q", os.read(self.fd, 8))[0]


def paper_controller():
    """The paper's controller with its three aircraft ALIVE on their standby
    circles and their standby missions built: what the starting decision
    finds in a run."""
    from planner.clock import MissionClock
    from planner.link.wire import MAV
    from planner.mission.model import AircraftStatus
    from planner.mission.xmlio import load_mission
    from planner.profiles import profile_for
    from planner.runtime.controller import MissionController, RunOptions
    from planner.runtime.timeline import Timeline

    class NoLink:
        def subscribe(self, handler) -> None:
            pass

    mission = load_mission(ROOT / "missions" / "paper.xml")
    c = MissionController(mission, NoLink(), MissionClock(1.0), Timeline(), RunOptions(tcas=False))
    for ac in c.state.aircraft.values():
        ac.status, ac.launched = AircraftStatus.ALIVE, True
        ac.profile = profile_for(MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, MAV.MAV_TYPE_FIXED_WING)
        v = c.vehicle(ac)
        v.x, v.y = mission.waypoint(ac.spec.standby).xy
        v.alt, v.battery_remaining, v.landed_state = 80.0, 95, MAV.MAV_LANDED_STATE_IN_AIR
        c.builder.standby(ac.spec, ac.profile, takeoff=False)
    return c


def _yardstick(points=tuple((float(i), 2.0 * i) for i in range(8))) -> list:
    return [(x * 2.0, y * 3.0) for x, y in points]


def measure(runs: int) -> dict:
    counter = InstructionCounter()

    async def decide(c) -> tuple[float, int | None]:
        from planner.runtime.phases import PhaseSample
        sample = PhaseSample()
        i0 = counter.read() if counter.available else 0
        with c.phases.computing(sample):
            plans = await c._commit(c.now(), sample)
        i1 = counter.read() if counter.available else 0
        assert len(plans) == 2, "the paper's decision gives both zones"
        return sample.compute, (i1 - i0) if counter.available else None

    def yardstick_cpu() -> float:
        t0 = time.thread_time()
        _yardstick()
        return time.thread_time() - t0

    async def main() -> dict:
        first = await decide(paper_controller())        # the process's first, as a run's is
        controllers = [paper_controller() for _ in range(2 * runs)]
        warm, cold, yard_warm, yard_cold = [], [], [], []
        for c in controllers[:runs]:
            await asyncio.sleep(PAUSE)
            cold.append(await decide(c))
            await asyncio.sleep(PAUSE)
            yard_cold.append(yardstick_cpu())
        for c in controllers[runs:]:
            warm.append(await decide(c))
        for _ in range(2 * runs):
            yard_warm.append(yardstick_cpu())
        insn = [n for _, n in warm if n is not None]
        return {
            "runs": runs, "pause_s": PAUSE,
            "first_cpu_ms": first[0] * 1e3, "first_instructions": first[1],
            "cold_cpu_ms": statistics.median(t for t, _ in cold) * 1e3,
            "warm_cpu_ms": statistics.median(t for t, _ in warm) * 1e3,
            "warm_instructions": min(insn) if insn else None,
            "yardstick_warm_us": statistics.median(yard_warm) * 1e6,
            "yardstick_cold_us": statistics.median(yard_cold) * 1e6,
        }

    return asyncio.run(main())


def table(r: dict) -> str:
    def k(n: int | None) -> str:
        return "n/a" if n is None else f"{n / 1e3:.0f}k"
    return "\n".join([
        f"== the paper's starting decision in one process (median of {r['runs']} runs each way) ==",
        f"{'':<26}{'CPU ms':>9}{'instructions':>14}",
        f"{'first in the process':<26}{r['first_cpu_ms']:>9.3f}{k(r['first_instructions']):>14}",
        f"{'after a pause':<26}{r['cold_cpu_ms']:>9.3f}",
        f"{'back to back':<26}{r['warm_cpu_ms']:>9.3f}{k(r['warm_instructions']):>14}",
        f"yardstick (8-item comprehension): {r['yardstick_warm_us']:.1f} us back to back, "
        f"{r['yardstick_cold_us']:.1f} us after a {r['pause_s'] * 1e3:.0f} ms pause "
        f"({r['yardstick_cold_us'] / r['yardstick_warm_us']:.1f}x: this machine's cold penalty)",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_decision", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=20, help="decisions each way (after a pause, back to back)")
    ap.add_argument("--json", help="write the figures here as JSON")
    ns = ap.parse_args(argv)
    if ns.runs < 1:
        ap.error("--runs must be at least 1")
    result = {"machine": machine(), **measure(ns.runs)}
    print(table(result))
    m = result["machine"]
    print(f"\nmachine: {m['cpu']}, {m['cores_usable']} usable cores, Python {m['python']}, "
          f"load at start {m['loadavg_at_start']}")
    if ns.json:
        Path(ns.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
