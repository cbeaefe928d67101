"""Telemetry checks: the streams a ground station needs are sent, or come
when asked for once (REQUEST_MESSAGE, which changes nothing on the vehicle);
SET_MESSAGE_INTERVAL is honoured within tolerance, measured on the vehicle's
own time_boot_ms so that link latency and a loaded machine do not count, and
the default rate is put back (interval 0) afterwards."""
from __future__ import annotations

from ..link.command_client import CommandTransaction
from ..link.wire import AUTOPILOT_COMPID, MAV
from .base import Check, CheckFailed, Context, may_change
from .version import request_message

NEEDED = ("HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "ATTITUDE", "GPS_RAW_INT", "VFR_HUD",
          "BATTERY_STATUS", "EXTENDED_SYS_STATE", "MISSION_CURRENT", "HOME_POSITION")
LISTEN = 5.0              # mission s of listening before asking for what is missing
PROBED = MAV.MAVLINK_MSG_ID_SYSTEM_TIME   # carries time_boot_ms: the vehicle's own clock
ASKED_HZ = 4.0
TOLERANCE = 0.25          # relative
MEASURE = 4.0             # mission s (16 intervals at 4 Hz)


async def check_streams(ctx: Context) -> str:
    probe = ctx.probe
    heard = probe.now() - (probe.log[0].t if probe.log else probe.now())
    if heard < LISTEN:                        # what came since the connection counts too
        await probe.clock.sleep(LISTEN - heard)
    seen = {e.msg.get_type() for e in probe.log
            if e.direction == "<-" and e.msg.get_srcComponent() == AUTOPILOT_COMPID}
    missing = [n for n in NEEDED if n not in seen]
    requested, absent = [], []
    for name in missing:
        msgid = getattr(MAV, f"MAVLINK_MSG_ID_{name}")
        outcome, msg = await request_message(ctx, msgid)
        (requested if msg is not None else absent).append(name if msg is not None else f"{name} ({outcome.result.name})")
    if absent:
        raise CheckFailed(f"not sent and not sent on REQUEST_MESSAGE: {', '.join(absent)}")
    return f"{len(NEEDED) - len(missing)} of {len(NEEDED)} streamed" + (
        f"; sent on request: {', '.join(requested)}" if requested else "")


def _rate(msgs) -> tuple[float, float]:
    """(Hz, seconds spanned) from the messages' own time_boot_ms."""
    stamps = sorted({m.time_boot_ms for m in msgs})
    if len(stamps) < 2:
        return 0.0, 0.0
    span = (stamps[-1] - stamps[0]) / 1000.0
    return (len(stamps) - 1) / span if span > 0 else 0.0, span


async def _interval(ctx: Context, msgid: int, interval_us: float):
    probe = ctx.probe
    return await probe.run(CommandTransaction(probe.sysid, AUTOPILOT_COMPID, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                                              (msgid, interval_us)))


async def check_interval(ctx: Context) -> str:
    probe = ctx.probe
    name = MAV.mavlink_map[PROBED].msgname

    def ours(m) -> bool:
        return m.get_type() == name and m.get_srcComponent() == AUTOPILOT_COMPID
    before, _ = _rate(await probe.collect(ours, MEASURE / 2))
    may_change(ctx, "stream rates")
    ctx.guard.intervals.add(PROBED)
    out = await _interval(ctx, PROBED, 1e6 / ASKED_HZ)
    if not out.ok:
        raise CheckFailed(f"SET_MESSAGE_INTERVAL({name}, {1e6 / ASKED_HZ:g} us): {out}")
    await probe.collect(ours, 0.5)          # let the new rate settle
    hz, span = _rate(await probe.collect(ours, MEASURE))
    if abs(hz - ASKED_HZ) > TOLERANCE * ASKED_HZ:
        raise CheckFailed(f"asked {name} at {ASKED_HZ:g} Hz, got {hz:.2f} Hz over {span:.1f} s "
                          f"of vehicle time (tolerance {TOLERANCE:.0%})")
    back = await _interval(ctx, PROBED, 0)
    if not back.ok:
        raise CheckFailed(f"SET_MESSAGE_INTERVAL({name}, 0) to restore the default: {back}")
    ctx.guard.intervals.discard(PROBED)
    return f"{name} {before:.2f} Hz -> asked {ASKED_HZ:g} Hz, got {hz:.2f} Hz; default rate restored"


CHECKS = [
    Check("telemetry.streams", check_streams, topics=("COMMAND_",)),
    Check("telemetry.interval", check_interval, topics=("COMMAND_", "SYSTEM_TIME")),
]
