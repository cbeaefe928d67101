"""`--flight`: arm, take off, fly a short mission, change mode, land and
disarm, through the planner's autopilot profile for the vehicle (ArduPlane,
ArduCopter or PX4), checking the states the vehicle reports at each step.

Refused unless the vehicle says it is a simulator and stands on the ground,
or `--i-know-this-flies` is given. A vehicle says it is a simulator, honestly,
by a SIM_ parameter (ArduPilot SITL has SIM_SPEEDUP and a hundred more, PX4
SITL's battery simulator SIM_BAT_DRAIN, its Gazebo bridge SIM_GZ_*), or by
MAV_MODE_FLAG_HIL_ENABLED in HEARTBEAT.base_mode (PX4 hardware in the loop).
Neither AUTOPILOT_VERSION nor the heartbeat's type tells a simulator apart.
"""
from __future__ import annotations

from ..errors import MavcoopError
from ..link.command_client import CommandTransaction
from ..link.wire import AUTOPILOT_COMPID, MAV, MissionItem
from .base import Check, CheckFailed, Context, param_name
from .heartbeat import mode_name
from .mission import at, origin, remember_original, upload
from .params import fetch_list, read_param

KNOWN_SIM_PARAMS = ("SIM_SPEEDUP", "SIM_BAT_DRAIN")   # ArduPilot SITL, PX4 SITL
TAKEOFF_ALT = 30.0
LEG = 150.0                 # metres of each mission leg
CLIMB_LIMIT = 120.0         # mission seconds for each step
MISSION_LIMIT = 300.0
LAND_LIMIT = 400.0
MODE_HOLD = 5.0
TOPICS = ("COMMAND_", "MISSION_ACK", "MISSION_ITEM_REACHED", "STATUSTEXT")
FLYING = (MAV.MAV_LANDED_STATE_IN_AIR, MAV.MAV_LANDED_STATE_TAKEOFF, MAV.MAV_LANDED_STATE_LANDING)


def _last_heartbeat(ctx: Context):
    for e in reversed(ctx.probe.log):
        if e.direction == "<-" and e.msg.get_type() == "HEARTBEAT" and e.msg.get_srcComponent() == AUTOPILOT_COMPID:
            return e.msg
    return None


async def simulator_evidence(ctx: Context) -> str | None:
    """Why we believe the vehicle is simulated, or None."""
    hb = _last_heartbeat(ctx)
    if hb is not None and hb.base_mode & MAV.MAV_MODE_FLAG_HIL_ENABLED:
        return "HEARTBEAT.base_mode has MAV_MODE_FLAG_HIL_ENABLED"
    px4 = ctx.probe.state.autopilot == MAV.MAV_AUTOPILOT_PX4
    for name in sorted(KNOWN_SIM_PARAMS, key=lambda n: n != ("SIM_BAT_DRAIN" if px4 else "SIM_SPEEDUP")):
        if await read_param(ctx, name=name) is not None:
            return f"it has the simulator parameter {name}"
    got, _ = await fetch_list(ctx)
    sim = sorted({param_name(m) for m in got if param_name(m).startswith("SIM_")})
    if sim:
        return f"it has simulator parameters ({', '.join(sim[:3])})"
    return None


def refusal(simulator: str | None, on_ground: bool, state: str, override: bool) -> str | None:
    """Why --flight must not fly this vehicle, or None when it may."""
    if override:
        return None
    if simulator is None:
        return ("the vehicle does not say it is a simulator (no SIM_ parameter, no HIL flag in "
                "its HEARTBEAT); --i-know-this-flies overrides")
    if not on_ground:
        return f"the vehicle is not disarmed on the ground ({state}); --i-know-this-flies overrides"
    return None


async def preflight(ctx: Context) -> None:
    """Refuse --flight (MavcoopError, before anything is changed) unless the
    vehicle is a simulator on the ground, or the user said it may fly."""
    probe = ctx.probe
    if ctx.profile is None:
        raise MavcoopError(f"refusing --flight: no planner autopilot profile for this vehicle "
                           f"(autopilot {probe.state.autopilot}, type {probe.state.vehicle_type})")
    await probe.until(lambda: probe.state.landed_state != MAV.MAV_LANDED_STATE_UNDEFINED
                      and probe.state.has_position, 5.0)
    s = probe.state
    ground = not s.armed and (s.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND
                              or (s.landed_state == MAV.MAV_LANDED_STATE_UNDEFINED and abs(s.alt) < 2.0))
    why = await simulator_evidence(ctx)
    ctx.facts["simulator"] = why
    reason = refusal(why, ground, _state_text(ctx), ctx.options.i_know_this_flies)
    if reason is not None:
        raise MavcoopError(f"refusing --flight: {reason}")


def flight_mission(ctx: Context) -> list[MissionItem]:
    """Take off, three legs, and for a fixed wing the landing sequence that
    DO_LAND_START / AUTO.LAND fly (approach from the south, touch down at home)."""
    o = origin(ctx)
    body = [MissionItem(MAV.MAV_CMD_NAV_TAKEOFF, param1=15.0, z=TAKEOFF_ALT),
            at(o, MAV.MAV_CMD_NAV_WAYPOINT, LEG, 0, TAKEOFF_ALT),
            at(o, MAV.MAV_CMD_NAV_WAYPOINT, LEG, LEG, TAKEOFF_ALT),
            at(o, MAV.MAV_CMD_NAV_WAYPOINT, 0, LEG, TAKEOFF_ALT)]
    if ctx.probe.state.vehicle_type == MAV.MAV_TYPE_FIXED_WING:
        body += [at(o, MAV.MAV_CMD_DO_LAND_START, 0, 0, 0.0),
                 at(o, MAV.MAV_CMD_NAV_WAYPOINT, -1.5 * LEG, 0, 20.0),
                 at(o, MAV.MAV_CMD_NAV_LAND, 0, 0, 0.0)]
    home = at(o, MAV.MAV_CMD_NAV_WAYPOINT, 0, 0, 0.0)
    return ctx.profile.wrap_mission(home, body)


async def _commands(ctx: Context, txns: list[CommandTransaction], step: str) -> None:
    for txn in txns:
        out = await ctx.probe.run(txn)
        if not out.ok:
            raise CheckFailed(f"{step}: {out}")


def _state_text(ctx: Context) -> str:
    s = ctx.probe.state
    hb = _last_heartbeat(ctx)
    landed = MAV.enums["MAV_LANDED_STATE"][s.landed_state].name.removeprefix("MAV_LANDED_STATE_") \
        if s.landed_state in MAV.enums["MAV_LANDED_STATE"] else str(s.landed_state)
    return (f"mode {mode_name(hb) if hb else '?'}, {'armed' if s.armed else 'disarmed'}, "
            f"status {s.system_status}, landed {landed}, alt {s.alt:.1f} m")


async def _wait(ctx: Context, cond, limit: float, what: str) -> None:
    if not await ctx.probe.until(cond, limit, step=0.5):
        raise CheckFailed(f"{what} not seen within {limit:g} s; now {_state_text(ctx)}")


async def check_arm(ctx: Context) -> str:
    items = flight_mission(ctx)
    await remember_original(ctx)
    out = await upload(ctx, items)
    if not out.ok:
        raise CheckFailed(f"flight mission upload failed: {out.detail}")
    launch = ctx.profile.launch(ctx.probe.sysid, TAKEOFF_ALT)
    arm_at = next(i for i, t in enumerate(launch) if t.command == MAV.MAV_CMD_COMPONENT_ARM_DISARM)
    await _commands(ctx, launch[:arm_at + 1], "arming")
    ctx.facts["after_arm"] = launch[arm_at + 1:]
    s = ctx.probe.state
    # ArduPilot keeps system_status STANDBY while armed on the ground, PX4 says ACTIVE
    await _wait(ctx, lambda: s.armed and s.system_status in (MAV.MAV_STATE_STANDBY, MAV.MAV_STATE_ACTIVE),
                10.0, "armed (system_status STANDBY or ACTIVE)")
    return f"{len(items)}-item mission uploaded; armed: {_state_text(ctx)}"


async def check_takeoff(ctx: Context) -> str:
    await _commands(ctx, ctx.facts.get("after_arm", []), "takeoff")
    s = ctx.probe.state
    await _wait(ctx, lambda: s.landed_state in FLYING and s.alt >= 0.8 * TAKEOFF_ALT
                and s.system_status == MAV.MAV_STATE_ACTIVE, CLIMB_LIMIT,
                f"in the air above {0.8 * TAKEOFF_ALT:.0f} m, system_status ACTIVE")
    if ctx.profile.climbs_before_mission:
        await _commands(ctx, ctx.profile.start_mission(ctx.probe.sysid, ctx.profile.first_item()),
                        "mission start")
    return f"climbed: {_state_text(ctx)}"


async def check_mission(ctx: Context) -> str:
    s = ctx.probe.state
    first = ctx.profile.first_item()
    goal = first + 2                   # the second leg's waypoint
    await _wait(ctx, lambda: goal in s.reached, MISSION_LIMIT, f"MISSION_ITEM_REACHED {goal}")
    hb = _last_heartbeat(ctx)
    if hb.custom_mode != ctx.profile.auto_mode:
        raise CheckFailed(f"flying the mission in custom_mode {hb.custom_mode} ({mode_name(hb)}), "
                          f"expected {ctx.profile.auto_mode}")
    return f"items reached {sorted(set(s.reached))} in {mode_name(hb)}, MISSION_CURRENT {s.mission_seq}"


async def check_mode(ctx: Context) -> str:
    p, probe = ctx.profile, ctx.probe
    await _commands(ctx, [p.set_mode(probe.sysid, p.loiter_mode)], "mode change")
    await _wait(ctx, lambda: probe.state.custom_mode == p.loiter_mode, 5.0,
                f"HEARTBEAT custom_mode {p.loiter_mode}")
    await probe.clock.sleep(MODE_HOLD)
    s = probe.state
    if s.custom_mode != p.loiter_mode or not s.airborne:
        raise CheckFailed(f"{MODE_HOLD:g} s after the mode change: {_state_text(ctx)}")
    return f"{_state_text(ctx)}"


async def check_land(ctx: Context) -> str:
    probe = ctx.probe
    t0 = probe.clock.now()
    await _commands(ctx, ctx.profile.land(probe.sysid), "landing")
    s = probe.state
    states: list[int] = []

    def landed() -> bool:
        if not states or states[-1] != s.landed_state:
            states.append(s.landed_state)
        return s.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND and abs(s.alt) < 2.0
    await _wait(ctx, landed, LAND_LIMIT, "ON_GROUND below 2 m")
    names = [MAV.enums["MAV_LANDED_STATE"][x].name.removeprefix("MAV_LANDED_STATE_") for x in states]
    return f"landed after {probe.clock.now() - t0:.0f} s ({' -> '.join(names)})"


async def check_disarm(ctx: Context) -> str:
    probe = ctx.probe
    s = probe.state
    how = "disarmed by itself after landing"
    if not await probe.until(lambda: not s.armed, 15.0, step=0.5):
        await _commands(ctx, [CommandTransaction(probe.sysid, AUTOPILOT_COMPID,
                                                 MAV.MAV_CMD_COMPONENT_ARM_DISARM, (0,))], "disarm")
        how = "disarmed on command"
    await _wait(ctx, lambda: not s.armed and s.system_status == MAV.MAV_STATE_STANDBY, 10.0,
                "disarmed with system_status STANDBY")
    return f"{how}: {_state_text(ctx)}"


CHECKS = [
    Check("flight.arm", check_arm, topics=TOPICS),
    Check("flight.takeoff", check_takeoff, needs=("flight.arm",), topics=TOPICS),
    Check("flight.mission", check_mission, needs=("flight.takeoff",), topics=TOPICS),
    Check("flight.mode", check_mode, needs=("flight.mission",), topics=TOPICS),
    Check("flight.land", check_land, needs=("flight.takeoff",), topics=TOPICS),
    Check("flight.disarm", check_disarm, needs=("flight.land",), topics=TOPICS),
]
