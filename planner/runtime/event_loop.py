"""The planner's event loop: uvloop when it is installed, asyncio's own
otherwise (or with MAVCOOP_EVENT_LOOP=asyncio).

uvloop (libuv under asyncio's API) runs the loop's own machinery (polling,
the datagram transports' recvfrom and sendto, callbacks) in C: a mission
upload's request -> item step costs the planner about an eighth less CPU and
a 1000-item transfer is 7-10 % quicker (issue #7, measured against the SITL
beside MAVSDK). Nothing in the planner depends on which loop runs it.
"""
from __future__ import annotations

import asyncio
import os
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")
CHOICE_ENV = "MAVCOOP_EVENT_LOOP"   # "asyncio" forces the default loop


def loop_name() -> str:
    """"uvloop" or "asyncio": the loop run() will use."""
    if os.environ.get(CHOICE_ENV, "").strip().lower() == "asyncio":
        return "asyncio"
    try:
        import uvloop  # noqa: F401
    except ImportError:
        return "asyncio"
    return "uvloop"


def run(main: Coroutine[Any, Any, T]) -> T:
    """asyncio.run(main) on the loop loop_name() names."""
    if loop_name() == "uvloop":
        import uvloop
        with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
            return runner.run(main)
    return asyncio.run(main)
