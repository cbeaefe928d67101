"""Parameter protocol checks: the list is complete and consistent (one
param_count, every index 0..count-1 once, one name per index), a parameter
reads back the same by name and by index, and a set is echoed and restored.

The parameter changed is one that matters only at takeoff or when rally
points are in use (RALLY_LIMIT_KM on ArduPilot, MIS_TAKEOFF_ALT on PX4), so
that a vehicle on the ground is unaffected even for the instant it is set."""
from __future__ import annotations

from ..link.wire import AUTOPILOT_COMPID, MAV
from .base import Check, CheckFailed, CheckSkipped, Context, may_change, param_name, set_param

QUIET = 2.0            # mission s without a PARAM_VALUE: the list has ended
LIST_LIMIT = 120.0     # mission s for a whole list (ArduPilot has ~1000 over a radio)
HARMLESS = ("RALLY_LIMIT_KM", "MIS_TAKEOFF_ALT")
TOPICS = ("PARAM_",)


async def fetch_list(ctx: Context) -> tuple[list, dict[int, object]]:
    """PARAM_REQUEST_LIST, then every missing index read by index (as QGC
    does): (every PARAM_VALUE received, index -> PARAM_VALUE)."""
    probe = ctx.probe
    got: list = []

    def note(m) -> bool:
        if m.get_type() == "PARAM_VALUE":
            got.append(m)
        return False
    probe.send(MAV.MAVLink_param_request_list_message(probe.sysid, AUTOPILOT_COMPID))
    t0 = probe.clock.now()
    def complete() -> bool:
        return bool(got) and len({m.param_index for m in got}) >= got[-1].param_count
    while probe.clock.now() - t0 < LIST_LIMIT and not complete():
        before = len(got)
        await probe.wait_for(lambda m: note(m) or complete(), QUIET)
        if len(got) == before:
            break
    by_index = {m.param_index: m for m in got}
    counts = {m.param_count for m in got}
    if len(counts) == 1:
        total = counts.pop()
        for _ in range(2):
            missing = [i for i in range(total) if i not in by_index]
            for i in missing[:50]:
                probe.send(MAV.MAVLink_param_request_read_message(probe.sysid, AUTOPILOT_COMPID, b"", i))
                m = await probe.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and m.param_index == i, 2.0)
                if m is not None:
                    got.append(m)
                    by_index[i] = m
    return got, by_index


async def check_list(ctx: Context) -> str:
    got, by_index = await fetch_list(ctx)
    if not got:
        raise CheckFailed("no PARAM_VALUE after PARAM_REQUEST_LIST")
    counts = sorted({m.param_count for m in got})
    if len(counts) != 1:
        raise CheckFailed(f"param_count differs between PARAM_VALUEs: {counts[:6]}")
    total = counts[0]
    out_of_range = sorted({m.param_index for m in got if not 0 <= m.param_index < total})
    missing = [i for i in range(total) if i not in by_index]
    names: dict[str, int] = {}
    clashes = []
    for i, m in sorted(by_index.items()):
        if not 0 <= i < total:
            continue
        n = param_name(m)
        if n in names and names[n] != i:
            clashes.append(f"{n} at indexes {names[n]} and {i}")
        names[n] = i
    renamed = [f"index {m.param_index}: {param_name(m)} and {param_name(by_index[m.param_index])}"
               for m in got if m.param_index in by_index and param_name(m) != param_name(by_index[m.param_index])]
    problems = []
    if missing:
        show = ", ".join(map(str, missing[:8])) + (" ..." if len(missing) > 8 else "")
        problems.append(f"param_count says {total} but {len(missing)} indexes never came, "
                        f"not even read by index: {show}")
    if out_of_range:
        problems.append(f"indexes outside 0..{total - 1}: {out_of_range[:8]}")
    if clashes:
        problems.append("one name at two indexes: " + "; ".join(clashes[:3]))
    if renamed:
        problems.append("two names for one index: " + "; ".join(renamed[:3]))
    if problems:
        last = max(by_index) if by_index else -1
        raise CheckFailed("; ".join(problems),
                          [f"{len(got)} PARAM_VALUE received, all with param_count={total}; "
                           f"highest index received {last}"])
    ctx.facts["params"] = {i: (param_name(m), m.param_value, m.param_type) for i, m in by_index.items()}
    return f"{total} parameters, indexes 0..{total - 1} each once, one param_count"


async def read_param(ctx: Context, name: str = "", index: int = -1):
    """PARAM_REQUEST_READ by name or index, resent as clients do: the PARAM_VALUE or None."""
    probe = ctx.probe
    for _ in range(3):
        probe.send(MAV.MAVLink_param_request_read_message(probe.sysid, AUTOPILOT_COMPID, name.encode(), index))
        m = await probe.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and (
            param_name(m) == name if name else m.param_index == index), 3.0)
        if m is not None:
            return m
    return None


async def check_read(ctx: Context) -> str:
    params = ctx.facts["params"]
    first, last = min(params), max(params)
    name, value, _ = params[first]
    by_name = await read_param(ctx, name=name)
    if by_name is None:
        raise CheckFailed(f"PARAM_REQUEST_READ by name {name!r}: no answer")
    if by_name.param_value != value and not (value != value and by_name.param_value != by_name.param_value):
        raise CheckFailed(f"{name} read by name is {by_name.param_value:g}, the list said {value:g}")
    if by_name.param_index not in (first, 65535, -1):
        raise CheckFailed(f"{name} read by name reports index {by_name.param_index}, the list said {first}")
    lname, lvalue, _ = params[last]
    by_index = await read_param(ctx, index=last)
    if by_index is None:
        raise CheckFailed(f"PARAM_REQUEST_READ by index {last}: no answer")
    if param_name(by_index) != lname:
        raise CheckFailed(f"index {last} reads as {param_name(by_index)!r}, the list said {lname!r}")
    return f"{name} by name and {lname} by index {last} match the list"


async def check_set(ctx: Context) -> str:
    params = {name: (value, ptype) for name, value, ptype in ctx.facts["params"].values()}
    name = next((n for n in HARMLESS if n in params and params[n][1] == MAV.MAV_PARAM_TYPE_REAL32), None)
    if name is None:
        raise CheckSkipped(f"none of the parameters known to be harmless to change ({', '.join(HARMLESS)})")
    may_change(ctx, "parameters")
    original = params[name][0]
    ctx.guard.params[name] = original
    new = original + 0.5
    echo = await set_param(ctx.probe, name, new)
    if echo is None:
        raise CheckFailed(f"PARAM_SET {name}={new:g}: no PARAM_VALUE echo with the new value")
    back = await set_param(ctx.probe, name, original)
    if back is None:
        raise CheckFailed(f"PARAM_SET {name} back to {original:g}: no PARAM_VALUE echo")
    check = await read_param(ctx, name=name)
    if check is None or check.param_value != back.param_value:
        raise CheckFailed(f"{name} read back after restoring: "
                          f"{check.param_value if check else 'no answer'}, expected {original:g}")
    del ctx.guard.params[name]
    return f"{name} set to {new:g} (echoed) and back to {original:g} (echoed, read back)"


CHECKS = [
    Check("params.list", check_list, topics=TOPICS),
    Check("params.read", check_read, needs=("params.list",), topics=TOPICS),
    Check("params.set", check_set, needs=("params.list",), topics=TOPICS),
]
