"""AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE, and every capability bit it
claims backed by behaviour: a claim the vehicle does not honour misleads
every client that trusts it (MAVSDK and QGroundControl pick their protocol
from these bits)."""
from __future__ import annotations

from ..link.command_client import CommandResult, CommandTransaction
from ..link.wire import AUTOPILOT_COMPID, MAV
from .base import Check, CheckFailed, CheckSkipped, Context
from . import mission as M

CAP = {"MISSION_INT": MAV.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
       "COMMAND_INT": MAV.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
       "MAVLINK2": MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
       "MISSION_FENCE": MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
       "MISSION_RALLY": MAV.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY}
FIRMWARE_TYPES = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: "official"}


async def request_message(ctx: Context, msgid: int, *, use_int: bool = False, timeout: float = 3.0):
    """MAV_CMD_REQUEST_MESSAGE through the planner's command client: (outcome, message or None)."""
    probe = ctx.probe
    name = MAV.mavlink_map[msgid].msgname
    mark = probe.mark()
    outcome = await probe.run(CommandTransaction(probe.sysid, AUTOPILOT_COMPID,
                                                 MAV.MAV_CMD_REQUEST_MESSAGE, (msgid,), use_int=use_int,
                                                 frame=MAV.MAV_FRAME_GLOBAL))
    got = probe.since(mark, lambda m: m.get_type() == name)
    if not got and outcome.ok:
        got = [await probe.wait_for(lambda m: m.get_type() == name, timeout)]
    return outcome, (got[0] if got and got[0] is not None else None)


def version_text(msg) -> str:
    sw = msg.flight_sw_version
    kind = FIRMWARE_TYPES.get(sw & 0xFF, f"type {sw & 0xFF}")
    return f"{sw >> 24 & 0xFF}.{sw >> 16 & 0xFF}.{sw >> 8 & 0xFF} {kind}"


async def check_version(ctx: Context) -> str:
    outcome, msg = await request_message(ctx, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    if not outcome.ok:
        raise CheckFailed(f"REQUEST_MESSAGE(AUTOPILOT_VERSION): {outcome}")
    if msg is None:
        raise CheckFailed("REQUEST_MESSAGE(AUTOPILOT_VERSION) ACCEPTED but no AUTOPILOT_VERSION came")
    ctx.facts["capabilities"] = msg.capabilities
    claimed = [n for n, bit in CAP.items() if msg.capabilities & bit]
    return f"firmware {version_text(msg)}; claims {', '.join(claimed) or 'none of the checked bits'}"


def _claimed(ctx: Context, name: str) -> None:
    if not ctx.facts.get("capabilities", 0) & CAP[name]:
        raise CheckSkipped(f"{name} not claimed")


async def check_mission_int(ctx: Context) -> str:
    _claimed(ctx, "MISSION_INT")
    if not ctx.facts.get("mission_int"):
        raise CheckFailed("MISSION_INT claimed, but MISSION_REQUEST_INT was not answered with MISSION_ITEM_INT "
                          "(see mission.readback)")
    return "backed: MISSION_REQUEST_INT answered with MISSION_ITEM_INT in mission.readback"


async def check_command_int(ctx: Context) -> str:
    _claimed(ctx, "COMMAND_INT")
    outcome, msg = await request_message(ctx, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, use_int=True)
    if outcome.result is CommandResult.TIMEOUT or outcome.result is CommandResult.UNSUPPORTED or msg is None:
        raise CheckFailed(f"COMMAND_INT claimed, but COMMAND_INT REQUEST_MESSAGE: {outcome}"
                          + ("" if msg else ", no AUTOPILOT_VERSION"))
    return f"backed: COMMAND_INT REQUEST_MESSAGE {outcome.result.name}, AUTOPILOT_VERSION sent"


async def check_mavlink2(ctx: Context) -> str:
    _claimed(ctx, "MAVLINK2")
    frames = [e.msg for e in ctx.probe.log if e.direction == "<-" and e.msg.get_srcComponent() == AUTOPILOT_COMPID]
    v1 = [e for e in ctx.probe.log if e.direction == "<-" and e.msg.get_srcComponent() == AUTOPILOT_COMPID
          and e.msg.get_msgbuf()[:1] != b"\xfd"]
    if v1:
        raise CheckFailed(f"MAVLINK2 claimed, but {len(v1)} of {len(frames)} frames were MAVLink 1",
                          [f"t={e.t:8.3f}s  <- {e.msg.get_type()} in a MAVLink 1 frame" for e in v1[:8]])
    return f"backed: all {len(frames)} frames from the autopilot were MAVLink 2"


async def check_fence(ctx: Context) -> str:
    _claimed(ctx, "MISSION_FENCE")
    # ArduPilot keeps no altitude for fence points (AC_PolyFence_loader): z is not compared
    return "backed: " + await M.round_trip(ctx, M.FENCE, M.test_fence(ctx), ignore_z=True)


async def check_rally(ctx: Context) -> str:
    _claimed(ctx, "MISSION_RALLY")
    return "backed: " + await M.round_trip(ctx, M.RALLY, M.test_rally(ctx), ignore_z=False)


CHECKS = [Check("version.request", check_version, topics=("COMMAND_", "AUTOPILOT_VERSION"))]
CAPABILITY_CHECKS = [
    Check("capability.MISSION_INT", check_mission_int, needs=("version.request", "mission.readback"),
          topics=M.TOPICS),
    Check("capability.COMMAND_INT", check_command_int, needs=("version.request",),
          topics=("COMMAND_", "AUTOPILOT_VERSION")),
    Check("capability.MAVLINK2", check_mavlink2, needs=("version.request",)),
    Check("capability.MISSION_FENCE", check_fence, needs=("version.request",), topics=M.TOPICS),
    Check("capability.MISSION_RALLY", check_rally, needs=("version.request",), topics=M.TOPICS),
]
