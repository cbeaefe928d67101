"""planner.runtime.search_process: the route search runs in a child process,
answers as plan_fleet does in-process, raises its errors in the caller,
survives a cancelled call, and leaves the event loop free to read
datagrams on time while it searches (issue #7: in a thread it shared the
GIL and held the 30-aircraft planner's loop up to a second)."""
from __future__ import annotations

import asyncio
import os
import random
import statistics
import struct
import subprocess
import sys
import time

import pytest

from planner.routing import Objective, Vehicle, Work, plan_fleet
from planner.runtime.search_process import SearchProcess

FW, MR = frozenset({"fixedwing"}), frozenset({"multirotor"})


def fleet(seed: int, nv: int, nw: int) -> tuple[list[Vehicle], list[Work]]:
    """The shape of scripts/bench's scale point: a mixed fleet over a few
    km, three tasks per aircraft (short lanes for fixed wings, hovers)."""
    rng = random.Random(seed)
    side = 250.0 * nv ** 0.5
    vs = [Vehicle(f"a{i}", (rng.uniform(0, side), rng.uniform(0, side)), 15.0 if i % 2 == 0 else 8.0,
                  FW if i % 2 == 0 else MR, endurance=1800.0, home=(rng.uniform(0, side), rng.uniform(0, side)))
          for i in range(nv)]
    ws = []
    for j in range(nw):
        e = (rng.uniform(0, side), rng.uniform(0, side))
        lane = j % 2 == 0
        ws.append(Work(f"t{j}", e, (e[0] + 200, e[1] + 120) if lane else e, length=400.0 if lane else 0.0,
                       duration=0.0 if lane else 10.0, priority=float(1 + j % 3),
                       needs=FW if lane else MR))
    return vs, ws


def test_the_search_runs_in_another_process_and_plans_as_in_process():
    vs, ws = fleet(1, 6, 18)

    async def main():
        search = SearchProcess()
        try:
            pid = (await search.call(os.getpid)).value
            found = await search.call(plan_fleet, vs, ws, Objective.MINIMAX, 30.0)
            again = await search.call(plan_fleet, vs, ws, Objective.MINIMAX, 30.0)
            return pid, search.pid, found, again
        finally:
            await search.close()

    pid, child, found, again = asyncio.run(main())
    assert pid != os.getpid() and pid == child
    local = plan_fleet(vs, ws, Objective.MINIMAX, 30.0)
    assert found.value.routes == local.routes and found.value.cost == pytest.approx(local.cost)
    assert again.value.routes == local.routes            # one child, reused
    assert found.cpu > 0 and found.waited >= found.cpu * 0.5


def test_an_error_in_the_search_is_raised_in_the_caller_and_the_child_serves_on():
    vs, ws = fleet(2, 3, 6)

    async def main():
        search = SearchProcess()
        try:
            with pytest.raises(ValueError, match="v|a0"):
                await search.call(plan_fleet, [vs[0], vs[0]], ws)     # the same aircraft twice
            first = search.pid
            return first, search.pid, (await search.call(plan_fleet, vs, ws)).value
        finally:
            await search.close()

    first, after, plan = asyncio.run(main())
    assert first == after
    assert sum(len(r) for r in plan.routes.values()) + len(plan.unassigned) == len(ws)


def test_a_call_cancelled_mid_search_kills_that_child_and_the_next_call_gets_a_fresh_one():
    async def main():
        search = SearchProcess()
        try:
            await search.start()
            first = search.pid
            with pytest.raises(asyncio.TimeoutError):
                await asyncio.wait_for(search.call(time.sleep, 30), 0.5)
            # an answer out of step would be the sleep's None, not this pid
            now = (await search.call(os.getpid)).value
            return first, now
        finally:
            await search.close()

    first, now = asyncio.run(main())
    assert now != first
    with pytest.raises(ProcessLookupError):
        os.kill(first, 0)


SENDER = r"""
import socket, struct, sys, time
port, rate, seconds = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
t0 = time.monotonic()
n = 0
while time.monotonic() < t0 + seconds:
    n += 1
    s.sendto(struct.pack("<d", time.monotonic()) + bytes(40), ("127.0.0.1", port))
    time.sleep(max(0.0, t0 + n / rate - time.monotonic()))
"""


class _Stamps(asyncio.DatagramProtocol):
    """How long each datagram waited between its sender and this loop."""

    def __init__(self) -> None:
        self.delays: list[float] = []
        self.recording = False

    def datagram_received(self, data: bytes, addr) -> None:
        if self.recording:
            self.delays.append(time.monotonic() - struct.unpack_from("<d", data)[0])


def _hogs() -> list[subprocess.Popen]:
    """Busy loops on every core this process may use: the bench's planner
    shares two cores with its SITL and other jobs, and the GIL's hand-offs
    only go wrong when the loop's thread cannot get a core at once."""
    cores = min(8, len(os.sched_getaffinity(0)))
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(cores)]


async def _delays_while(search) -> list[float]:
    """Datagram delays at this loop (a vehicle's telemetry, 500 a second from
    another process) while `search()` runs, every core kept busy."""
    loop = asyncio.get_running_loop()
    transport, stamps = await loop.create_datagram_endpoint(_Stamps, local_addr=("127.0.0.1", 0))
    port = transport.get_extra_info("sockname")[1]
    procs = [subprocess.Popen([sys.executable, "-c", SENDER, str(port), "500", "60"])]
    try:
        while not stamps.delays:                # the sender is up
            stamps.recording = True
            await asyncio.sleep(0.05)
        procs += _hogs()
        await asyncio.sleep(0.2)
        stamps.delays.clear()
        await search()
        return list(stamps.delays)
    finally:
        for p in procs:
            p.kill()
            p.wait()
        transport.close()


def test_the_loop_reads_datagrams_on_time_while_routes_are_searched():
    """The regression of issue #7, measured as a vehicle's position report
    sees it: from its sender to the planner's loop, with every core busy
    (as on the bench's 2 cores). In a thread the search takes the GIL at
    every system call the loop makes (epoll, recvfrom) and gives it back at
    its next forced switch (5 ms) or numpy call, if the loop's thread gets
    a core by then: a fifth to two fifths of the datagrams waited longer
    than a switch interval, up to 130 ms. In a child process none did on
    an otherwise idle machine. The thread is the control that shows the
    measurement can fail."""
    vs, ws = fleet(3, 30, 90)
    args = (vs, ws, Objective.MINISUM, 60.0)
    switch = sys.getswitchinterval()

    async def in_child_process():
        search = SearchProcess()
        await search.start()
        await search.call(os.getpid)            # started and imported, as the controller warms it up
        try:
            return await _delays_while(lambda: search.call(plan_fleet, *args))
        finally:
            await search.close()

    async def in_thread():
        return await _delays_while(lambda: asyncio.to_thread(plan_fleet, *args))

    def late(delays: list[float]) -> float:
        return sum(d > switch for d in delays) / len(delays)

    child = asyncio.run(in_child_process())
    thread = asyncio.run(in_thread())
    assert len(child) > 100 and len(thread) > 100, (len(child), len(thread))
    # The thread is the control: a fifth to two fifths late on the bench's
    # busy cores, but 7.8 % and 1.3 % on two runs of a quieter machine, where
    # it shows nothing. Other jobs delay some datagrams either way (6 % at a
    # load of 4.5 beside the busy loops): the child must do far better than
    # the thread, and be on time (98 %) when the thread kept up too.
    assert late(child) <= max(late(thread) / 3, 0.02), (
        f"{late(child):.1%} of datagrams later than {switch * 1e3:g} ms with the search in a child "
        f"process, {late(thread):.1%} in a thread")


class _NoLink:
    """The hub, as far as deciding routes needs one (nothing is sent)."""

    def subscribe(self, handler) -> None:
        pass


def test_the_controller_searches_routes_in_its_child_process():
    """More tasks than idle aircraft (missions/mixed.xml: 4 aircraft, 6
    tasks): the decision comes from the child's search, which is the plan
    plan_fleet makes from the same aircraft and tasks."""
    from planner.clock import MissionClock
    from planner.mission.model import AircraftStatus
    from planner.mission.xmlio import load_mission
    from planner.runtime.controller import MissionController, RunOptions
    from planner.runtime.phases import PhaseSample
    from planner.runtime.timeline import Timeline

    from .support import ROOT

    mission = load_mission(ROOT / "missions" / "mixed.xml")
    c = MissionController(mission, _NoLink(), MissionClock(1.0), Timeline(), RunOptions(tcas=False))
    idle = list(c.state.aircraft.values())
    for ac in idle:
        ac.status = AircraftStatus.ALIVE
        v = c.vehicle(ac)
        v.x, v.y = mission.waypoint(ac.spec.standby).xy
    tasks = list(c.state.tasks.values())
    expected = plan_fleet([c._router_vehicle(ac) for ac in idle], [c._work(t) for t in tasks],
                          Objective(mission.objective.value), mission.priority_weight)

    async def main():
        sample = PhaseSample()
        try:
            with c.phases.computing(sample):      # as _allocate times it
                decisions = await c._decide_routes(0.0, idle, tasks, sample)
            return decisions, c.search.pid, sample
        finally:
            await c.search.close()

    decisions, child, sample = asyncio.run(main())
    assert child is not None and child != os.getpid()
    firsts = {ac.name: task.name for ac, task, _ in decisions}
    assert firsts == {name: route[0] for name, route in expected.routes.items() if route}
    # the phase's compute: the child's CPU and this loop's own work, not the child's start-up wait
    assert 0 < sample.compute < 0.2


def test_a_run_that_never_hears_its_fleet_leaves_no_search_process_behind():
    from planner.clock import MissionClock
    from planner.mission.xmlio import load_mission
    from planner.runtime.controller import MissionController, RunError, RunOptions
    from planner.runtime.timeline import Timeline

    from .support import ROOT

    mission = load_mission(ROOT / "missions" / "mixed.xml")     # more tasks than aircraft: warmed up
    c = MissionController(mission, _NoLink(), MissionClock(1.0), Timeline(),
                          RunOptions(fleet_timeout=0.2, tcas=False))
    started = []

    async def main():
        start = c.search.start

        async def noted():
            await start()
            started.append(c.search.pid)
        c.search.start = noted
        with pytest.raises(RunError, match="no heartbeat"):
            await c.run()

    asyncio.run(main())
    assert started and started[0] is not None and c.search.pid is None
    with pytest.raises(ProcessLookupError):
        os.kill(started[0], 0)
