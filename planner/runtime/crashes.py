"""Background tasks that cannot fail in silence.

asyncio keeps a task's exception to itself until someone awaits the task;
a fire-and-forget task (a launch, a TCAS command, the hub's resend ticker)
that raises is simply gone, and a run waiting for what it would have done
waits until its --max-duration. `watch` hands the first exception of a task
to a callback, which ends the run with a clear error instead."""

from __future__ import annotations

import asyncio
from typing import Callable

Crash = Callable[[str, BaseException], None]


def watch(task: asyncio.Task, on_crash: Crash) -> asyncio.Task:
    """Call on_crash(task name, exception) when `task` ends by raising
    (not when it is cancelled or returns)."""
    def done(t: asyncio.Task) -> None:
        if t.cancelled():
            return
        exc = t.exception()
        if exc is not None:
            on_crash(t.get_name(), exc)
    task.add_done_callback(done)
    return task


def describe(name: str, exc: BaseException) -> str:
    """One line for the operator: which task, which exception, where."""
    where = ""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is not None:
        where = f" (at {tb.tb_frame.f_code.co_filename.rsplit('/', 1)[-1]}:{tb.tb_lineno})"
    return f"internal error: the planner's task {name} failed: {type(exc).__name__}: {exc}{where}"
