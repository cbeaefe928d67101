"""What every check module shares: the check declaration, the context a
check runs in, how it says FAIL or SKIP, and the guard that puts back every
mission, parameter and stream rate a check changed."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Awaitable, Callable

from ..link.command_client import CommandTransaction
from ..link.mission_client import MissionDownload, MissionUpload
from ..link.wire import AUTOPILOT_COMPID, MAV, MissionItem
from ..profiles import AutopilotProfile
from .probe import Probe

RESTORE_ATTEMPTS = 3


class CheckFailed(Exception):
    """The vehicle did not do what the spec (or its own claim) says."""

    def __init__(self, summary: str, evidence: list[str] | tuple[str, ...] = ()) -> None:
        super().__init__(summary)
        self.summary = summary
        self.evidence = list(evidence)


class CheckSkipped(Exception):
    """The check does not apply (capability not claimed, nothing safe to try)."""


@dataclass(frozen=True)
class Check:
    name: str
    run: Callable[["Context"], Awaitable[str]]   # returns the PASS summary
    needs: tuple[str, ...] = ()                  # checks that must have PASSed first
    required: bool = True                        # False: advisory, never changes the exit status
    topics: tuple[str, ...] = ()                 # message types shown as evidence ("" prefix = all)

    @property
    def group(self) -> str:
        return self.name.split(".")[0]


@dataclass
class Options:
    flight: bool = False
    i_know_this_flies: bool = False
    timeout: float = 15.0          # mission seconds to wait for the first heartbeat
    only: tuple[str, ...] = ()     # run only these groups or checks (all when empty)


@dataclass
class Guard:
    """Originals of everything a check may change, and what was touched.

    A check calls `touch_*` before it sends the first change, so that an
    interruption at any point still restores it."""

    missions: dict[int, tuple[MissionItem, ...]] = field(default_factory=dict)
    touched_missions: set[int] = field(default_factory=set)
    params: dict[str, float] = field(default_factory=dict)       # name -> original value
    intervals: set[int] = field(default_factory=set)            # message ids given a rate

    def original(self, mission_type: int) -> tuple[MissionItem, ...]:
        if mission_type not in self.missions:
            raise CheckSkipped(f"the vehicle's {MISSION_TYPE_NAMES[mission_type]} could not be "
                               f"downloaded, so it could not be restored: not changing it")
        return self.missions[mission_type]

    def touch_mission(self, mission_type: int) -> None:
        self.original(mission_type)
        self.touched_missions.add(mission_type)

    async def restore(self, probe: Probe) -> tuple[list[str], list[str]]:
        """Put everything back; returns (what was restored, what could not be)."""
        done: list[str] = []
        failed: list[str] = []
        for mtype in sorted(self.touched_missions):
            items = self.missions[mtype]
            what = f"{MISSION_TYPE_NAMES[mtype]} ({len(items)} item{'' if len(items) == 1 else 's'})"
            for _ in range(RESTORE_ATTEMPTS):       # a busy link is no reason to leave the vehicle changed
                up = await probe.run(MissionUpload(probe.sysid, AUTOPILOT_COMPID, items, mtype))
                if up.ok:
                    break
            back = await probe.run(MissionDownload(probe.sysid, AUTOPILOT_COMPID, mtype)) if up.ok else None
            if up.ok and back is not None and back.ok and len(back.items) == len(items):
                done.append(what)
            else:
                failed.append(f"{what}: {up.detail if not up.ok else back.detail if back else ''}")
        self.touched_missions.clear()
        for name, value in self.params.items():
            echo = await set_param(probe, name, value)
            (done if echo is not None else failed).append(f"parameter {name} = {value:g}")
        self.params.clear()
        for msgid in sorted(self.intervals):
            out = await probe.run(CommandTransaction(probe.sysid, AUTOPILOT_COMPID,
                                                     MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (msgid, 0)))
            name = MAV.mavlink_map[msgid].msgname if msgid in MAV.mavlink_map else str(msgid)
            (done if out.ok else failed).append(f"{name} rate to default")
        self.intervals.clear()
        return done, failed


MISSION_TYPE_NAMES = {MAV.MAV_MISSION_TYPE_MISSION: "mission", MAV.MAV_MISSION_TYPE_FENCE: "fence",
                      MAV.MAV_MISSION_TYPE_RALLY: "rally points"}


@dataclass
class Context:
    probe: Probe
    options: Options
    guard: Guard
    profile: AutopilotProfile | None = None
    facts: dict[str, Any] = field(default_factory=dict)   # what one check learnt for the next


def may_change(ctx: Context, what: str) -> None:
    """A read-only run changes nothing on an armed vehicle, not even for a moment:
    a mission uploaded in flight is flown at once, a fence may breach."""
    if ctx.probe.state.armed and not ctx.options.flight:
        raise CheckSkipped(f"the vehicle is armed: not changing its {what}")


def touch_mission(ctx: Context, mission_type: int) -> None:
    may_change(ctx, MISSION_TYPE_NAMES[mission_type])
    ctx.guard.touch_mission(mission_type)


def param_name(msg) -> str:
    pid = msg.param_id
    if isinstance(pid, (bytes, bytearray)):
        pid = bytes(pid).decode(errors="replace")
    return pid.rstrip("\x00")


async def set_param(probe: Probe, name: str, value: float, attempts: int = 3, wait: float = 3.0):
    """PARAM_SET and wait for the echoed PARAM_VALUE carrying `value` (resent
    as QGroundControl does when the echo is lost); the echo or None."""
    for _ in range(attempts):
        probe.send(MAV.MAVLink_param_set_message(probe.sysid, AUTOPILOT_COMPID, name.encode(), value,
                                                 MAV.MAV_PARAM_TYPE_REAL32))
        echo = await probe.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and param_name(m) == name
                                    and abs(m.param_value - value) <= 1e-6 * max(1.0, abs(value)), wait)
        if echo is not None:
            return echo
    return None

