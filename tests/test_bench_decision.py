"""scripts/bench_decision: the decision it times is the paper's, and its
instruction counter counts."""
from __future__ import annotations

import asyncio
import sys

import pytest

from planner.runtime.phases import PhaseSample

from .support import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import bench_decision  # noqa: E402


def test_the_benched_decision_gives_both_zones_to_red_and_yellow():
    c = bench_decision.paper_controller()
    plans = asyncio.run(c._commit(c.now(), PhaseSample()))
    assert sorted((ac.name, task.name) for ac, task, _ in plans) == [("red", "S1-S2"), ("yellow", "S2-S3")]


def test_the_instruction_counter_counts_work():
    counter = bench_decision.InstructionCounter()
    if not counter.available:
        pytest.skip("this kernel does not let a process count its instructions (perf_event_paranoid)")
    a = counter.read()
    sum(range(1000))
    b = counter.read()
    sum(range(100000))
    c = counter.read()
    assert 0 < b - a < c - b
    assert c - b > 100000            # at least an instruction per addition


def test_measure_gives_every_figure():
    r = bench_decision.measure(2)
    for key in ("first_cpu_ms", "cold_cpu_ms", "warm_cpu_ms", "yardstick_warm_us", "yardstick_cold_us"):
        assert r[key] > 0, key
    assert "instructions" in bench_decision.table(r)
