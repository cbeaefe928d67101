"""Command protocol checks: an unknown command is answered UNSUPPORTED, both
COMMAND_LONG and COMMAND_INT are answered, and a resent command is not
executed twice.

For the duplicate the command must be safe and its every execution visible:
MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION) is both (each execution emits one
AUTOPILOT_VERSION, and nothing else changes). It is sent as a client resends
when its ACK is lost: the same command again with `confirmation` 1. Real
autopilots do not all pass: ArduPilot's GCS_MAVLINK::handle_command_long
executes every COMMAND_LONG it receives, so the check is advisory.
"""
from __future__ import annotations

from ..link.command_client import CommandResult, CommandTransaction
from ..link.wire import AUTOPILOT_COMPID, GCS_SYSID, MAV, enum_name
from .base import Check, CheckFailed, Context
from .version import request_message

TOPICS = ("COMMAND_", "AUTOPILOT_VERSION")
VERSION = MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION


def unknown_command() -> int:
    """A command id no dialect this side knows (so no vehicle should)."""
    known = set(MAV.enums["MAV_CMD"])
    return next(c for c in (39999, 38999, 37999, 36999) if c not in known)


async def check_unknown(ctx: Context) -> str:
    cmd = unknown_command()
    probe = ctx.probe
    outcome = await probe.run(CommandTransaction(probe.sysid, AUTOPILOT_COMPID, cmd, (1.0,)))
    if outcome.result is CommandResult.TIMEOUT:
        raise CheckFailed(f"command {cmd} (unknown) got no COMMAND_ACK after {outcome.attempts} attempts")
    if outcome.result is not CommandResult.UNSUPPORTED:
        raise CheckFailed(f"command {cmd} (unknown) answered {outcome.result.name}, expected UNSUPPORTED")
    return f"command {cmd} answered UNSUPPORTED"


async def check_long_and_int(ctx: Context) -> str:
    long_out, long_msg = await request_message(ctx, VERSION)
    int_out, int_msg = await request_message(ctx, VERSION, use_int=True)
    problems = []
    for kind, out, msg in (("COMMAND_LONG", long_out, long_msg), ("COMMAND_INT", int_out, int_msg)):
        if out.result is CommandResult.TIMEOUT:
            problems.append(f"{kind} REQUEST_MESSAGE got no COMMAND_ACK")
        elif out.ok and msg is None:
            problems.append(f"{kind} REQUEST_MESSAGE ACCEPTED but no AUTOPILOT_VERSION came")
    if not problems and long_out.result is not int_out.result:
        problems.append(f"the same command answered {long_out.result.name} as COMMAND_LONG "
                        f"and {int_out.result.name} as COMMAND_INT")
    if problems:
        raise CheckFailed("; ".join(problems))
    return f"REQUEST_MESSAGE answered {long_out.result.name} as COMMAND_LONG and as COMMAND_INT"


async def _send_and_count(ctx: Context, confirmations: tuple[int, ...], wait: float = 8.0,
                          after: float = 1.0):
    """Send REQUEST_MESSAGE(AUTOPILOT_VERSION) once per confirmation value, back to
    back; wait for an ACK to each (at most `wait`), then `after` more for late
    executions; returns (ACK results, AUTOPILOT_VERSION messages)."""
    probe = ctx.probe
    mark = probe.mark()
    for conf in confirmations:
        probe.send(MAV.MAVLink_command_long_message(probe.sysid, AUTOPILOT_COMPID, MAV.MAV_CMD_REQUEST_MESSAGE,
                                                    conf, VERSION, 0, 0, 0, 0, 0, 0))

    def acks() -> list:
        return probe.since(mark, lambda m: m.get_type() == "COMMAND_ACK"
                           and m.command == MAV.MAV_CMD_REQUEST_MESSAGE and m.target_system in (0, GCS_SYSID))
    await probe.until(lambda: len(acks()) >= len(confirmations), wait)
    await probe.clock.sleep(after)
    versions = probe.since(mark, lambda m: m.get_type() == "AUTOPILOT_VERSION")
    return [a.result for a in acks()], versions


async def check_duplicate(ctx: Context) -> str:
    once_acks, once = await _send_and_count(ctx, (0,))
    if not once_acks or len(once) != 1:
        raise CheckFailed(f"one REQUEST_MESSAGE gave {len(once_acks)} ACKs and {len(once)} AUTOPILOT_VERSION "
                          f"(expected 1 and 1): nothing to compare a duplicate with")
    acks, versions = await _send_and_count(ctx, (0, 1))
    results = sorted({enum_name("MAV_RESULT", r) for r in acks})
    if len(acks) < 2:
        raise CheckFailed(f"a command sent twice (confirmation 0 then 1) got {len(acks)} COMMAND_ACK: "
                          f"the resend must be answered too")
    if len(set(acks)) != 1:
        raise CheckFailed(f"the resend was answered differently: {results}")
    if len(versions) != 1:
        raise CheckFailed(f"a command sent twice (confirmation 0 then 1) was executed {len(versions)} times "
                          f"({len(versions)} AUTOPILOT_VERSION)")
    return "resent with confirmation 1: both ACKed, executed once"


CHECKS = [
    Check("command.unknown", check_unknown, topics=TOPICS),
    Check("command.long-and-int", check_long_and_int, topics=TOPICS),
    Check("command.duplicate", check_duplicate, required=False, topics=TOPICS),
]
