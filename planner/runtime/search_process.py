"""The fleet's route search (routing.plan_fleet) in a process of its own.

In a thread of the planner's process the search shared the GIL with the
event loop: every system call the loop makes (epoll, each recvfrom, each
sendto) hands the GIL to the search thread, and the loop gets it back only
at that thread's next forced switch (sys.getswitchinterval(), 5 ms). With
30 aircraft (about 600 datagrams a second in, some 800 ADSB_VEHICLE relays
out every TCAS cycle) the loop fell up to a second behind while a search
ran: position reports 1 s apart, TCAS cycles late (issue #7). A child
process shares no GIL with the loop, so telemetry and TCAS keep their
periods; the operating system shares the cores.

The child is `python -m planner.runtime.search_process`: it imports only
the search (not the planner's command line), reads length-prefixed pickles
of (function, args, kwargs) on stdin and answers each with one of (status,
value, CPU seconds) on stdout. It is started once per run and reused.
"""
from __future__ import annotations

import asyncio
import importlib
import os
import pickle
import struct
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

_LENGTH = struct.Struct("<I")
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])   # the directory holding `planner`


class SearchProcessError(RuntimeError):
    """The search process died or answered out of step (a bug, not bad input)."""


@dataclass(frozen=True)
class SearchResult:
    value: Any
    cpu: float       # CPU seconds the child spent on the call
    waited: float    # wall seconds the caller's loop was free while it ran
    waited_cpu: float = 0.0   # CPU seconds the caller's thread spent on other work meanwhile


class SearchProcess:
    """One child process running pure functions for the planner's loop, one
    call at a time. A call cancelled or failed mid-exchange kills the child
    (its stream is out of step, and the search it ran is not wanted any
    more); the next call starts a fresh one."""

    def __init__(self) -> None:
        self._proc: asyncio.subprocess.Process | None = None
        self._lock = asyncio.Lock()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    async def start(self) -> None:
        """Start the child if it is not running (returns once it is spawned;
        it imports the search meanwhile, so a later first call is quick)."""
        if self._proc is not None and self._proc.returncode is None:
            return
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (_PACKAGE_ROOT, env.get("PYTHONPATH")) if p)
        self._proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "planner.runtime.search_process",
            stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, env=env)

    async def call(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> SearchResult:
        """fn(*args, **kwargs) in the child; its exception is raised here."""
        async with self._lock:
            await self.start()
            proc = self._proc
            assert proc is not None and proc.stdin is not None and proc.stdout is not None
            blob = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
            try:
                t0, c0 = time.perf_counter(), time.thread_time()
                proc.stdin.write(_LENGTH.pack(len(blob)) + blob)
                await proc.stdin.drain()
                size, = _LENGTH.unpack(await proc.stdout.readexactly(_LENGTH.size))
                answer = await proc.stdout.readexactly(size)
                waited, waited_cpu = time.perf_counter() - t0, time.thread_time() - c0
            except (asyncio.IncompleteReadError, ConnectionError) as exc:
                await self._kill()
                raise SearchProcessError(f"the route search process exited ({proc.returncode}) "
                                         f"during {getattr(fn, '__name__', fn)}") from exc
            except BaseException:
                await self._kill()
                raise
            status, value, cpu = pickle.loads(answer)
            if status != "ok":
                raise value
            return SearchResult(value, cpu, waited, waited_cpu)

    async def _kill(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None and proc.returncode is None:
            proc.kill()
            await proc.wait()

    async def close(self) -> None:
        """Stop the child (a search in flight is abandoned)."""
        await self._kill()


def serve(requests: BinaryIO, answers: BinaryIO) -> None:
    """The child's loop: one answer per request until stdin closes."""
    while True:
        head = requests.read(_LENGTH.size)
        if len(head) < _LENGTH.size:
            return
        size, = _LENGTH.unpack(head)
        fn, args, kwargs = pickle.loads(requests.read(size))
        t0 = time.process_time()
        try:
            answer: tuple = ("ok", fn(*args, **kwargs))
        except Exception as exc:   # sent back and raised in the planner
            answer = ("error", exc)
        cpu = time.process_time() - t0
        try:
            blob = pickle.dumps((*answer, cpu), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:   # an exception that does not pickle
            blob = pickle.dumps(("error", SearchProcessError(f"{answer[0]}: {exc!r}"), cpu))
        answers.write(_LENGTH.pack(len(blob)) + blob)
        answers.flush()


def main() -> None:
    # The answers go on a copy of stdout; fd 1 itself goes to stderr, so a
    # stray print cannot corrupt the stream.
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    importlib.import_module("planner.route_search")   # numpy and the search, before the first request
    serve(sys.stdin.buffer, answers)


if __name__ == "__main__":
    main()
