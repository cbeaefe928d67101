"""Heartbeat checks: who speaks (compid 1), how often (1 Hz), what it says
(type, autopilot, MAVLink version) and whether the fields agree with each
other (armed flag against system_status, a mode the autopilot defines)."""
from __future__ import annotations

from pymavlink import mavutil

from ..link.wire import AUTOPILOT_COMPID, MAV, enum_name
from .base import Check, CheckFailed, Context

WINDOW = 6.0                  # mission seconds of heartbeats to look at
RATE_RANGE = (0.6, 2.0)       # Hz; the spec says 1 Hz, GCSs call a link lost after 3-5 s
# armed while booting or powering off cannot be; armed on the ground is STANDBY on ArduPilot
# (Plane: ACTIVE only when is_flying(), Copter: STANDBY while land_complete), ACTIVE on PX4
NOT_ARMED_STATES = {MAV.MAV_STATE_UNINIT, MAV.MAV_STATE_BOOT, MAV.MAV_STATE_CALIBRATING,
                    MAV.MAV_STATE_POWEROFF}
NOT_VEHICLES = {MAV.MAV_TYPE_GCS, MAV.MAV_TYPE_ONBOARD_CONTROLLER, MAV.MAV_TYPE_GIMBAL,
                MAV.MAV_TYPE_ADSB, MAV.MAV_TYPE_CAMERA}


async def _observe(ctx: Context) -> list[tuple[float, int | None, object]]:
    """(checker time, vehicle time_boot_ms at arrival, HEARTBEAT) for every heartbeat
    of the target sysid during the window; observed once, shared by the checks."""
    if "heartbeats" not in ctx.facts:
        probe = ctx.probe
        seen: list[tuple[float, int | None, object]] = []

        def note(msg) -> bool:
            if msg.get_type() == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS:
                seen.append((probe.now(), probe.vehicle_ms, msg))
            return False
        await probe.wait_for(note, WINDOW)
        ctx.facts["heartbeats"] = seen
    return ctx.facts["heartbeats"]


def _autopilot_beats(beats):
    return [b for b in beats if b[2].get_srcComponent() == AUTOPILOT_COMPID]


async def check_compid(ctx: Context) -> str:
    beats = await _observe(ctx)
    comps = sorted({b[2].get_srcComponent() for b in beats})
    if not _autopilot_beats(beats):
        raise CheckFailed(f"no HEARTBEAT from compid {AUTOPILOT_COMPID} in {WINDOW:g} s "
                          f"(heartbeats from compids {comps}); GCSs only create a vehicle "
                          f"from an autopilot at compid 1")
    others = [c for c in comps if c != AUTOPILOT_COMPID]
    return "autopilot heartbeats from compid 1" + (f"; other components {others}" if others else "")


async def check_rate(ctx: Context) -> str:
    beats = _autopilot_beats(await _observe(ctx))
    if len(beats) < 3:
        raise CheckFailed(f"{len(beats)} heartbeats from compid 1 in {WINDOW:g} s (expected about 1 Hz)")
    (t0, v0, _), (t1, v1, _) = beats[0], beats[-1]
    if v0 is not None and v1 is not None and v1 > v0:
        span, clock = (v1 - v0) / 1000.0, "vehicle time_boot_ms"
    else:
        span, clock = t1 - t0, "checker clock"
    rate = (len(beats) - 1) / span if span > 0 else float("inf")
    if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
        raise CheckFailed(f"{rate:.2f} Hz ({len(beats)} heartbeats over {span:.1f} s by {clock}); "
                          f"expected 1 Hz ({RATE_RANGE[0]}-{RATE_RANGE[1]})",
                          [f"t={t:8.3f}s <- HEARTBEAT (vehicle ms {v})" for t, v, _ in beats])
    return f"{rate:.2f} Hz over {span:.1f} s ({clock})"


async def check_fields(ctx: Context) -> str:
    beats = _autopilot_beats(await _observe(ctx))
    if not beats:
        raise CheckFailed("no autopilot heartbeat to inspect")
    hb = beats[-1][2]
    problems = []
    if hb.type in NOT_VEHICLES or hb.type not in MAV.enums["MAV_TYPE"]:
        problems.append(f"type {enum_name('MAV_TYPE', hb.type)} is not a vehicle")
    if hb.autopilot == MAV.MAV_AUTOPILOT_INVALID or hb.autopilot not in MAV.enums["MAV_AUTOPILOT"]:
        problems.append(f"autopilot {enum_name('MAV_AUTOPILOT', hb.autopilot)} is not an autopilot")
    if hb.mavlink_version != 3:
        problems.append(f"mavlink_version {hb.mavlink_version}, expected 3")
    if hb.system_status not in MAV.enums["MAV_STATE"]:
        problems.append(f"system_status {hb.system_status} is not a MAV_STATE")
    if hb.custom_mode and not hb.base_mode & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        problems.append(f"custom_mode {hb.custom_mode} without CUSTOM_MODE_ENABLED in base_mode {hb.base_mode}")
    if problems:
        raise CheckFailed("; ".join(problems), [f"<- HEARTBEAT {hb.to_dict()}"])
    name = ctx.profile.name if ctx.profile is not None else "no planner profile"
    return (f"{enum_name('MAV_TYPE', hb.type).removeprefix('MAV_TYPE_')}, "
            f"{enum_name('MAV_AUTOPILOT', hb.autopilot).removeprefix('MAV_AUTOPILOT_')} ({name})")


def mode_name(hb) -> str:
    return mavutil.mode_string_v10(hb)


async def check_consistency(ctx: Context) -> str:
    beats = _autopilot_beats(await _observe(ctx))
    if not beats:
        raise CheckFailed("no autopilot heartbeat to inspect")
    problems, modes = [], []
    first = beats[0][2]
    for t, _, hb in beats:
        if (hb.type, hb.autopilot) != (first.type, first.autopilot):
            problems.append(f"t={t:.2f}s type/autopilot changed to {hb.type}/{hb.autopilot}")
        armed = bool(hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        if armed and hb.system_status in NOT_ARMED_STATES:
            problems.append(f"t={t:.2f}s armed but system_status "
                            f"{enum_name('MAV_STATE', hb.system_status)}")
        if not armed and hb.system_status == MAV.MAV_STATE_ACTIVE:
            problems.append(f"t={t:.2f}s disarmed but system_status MAV_STATE_ACTIVE")
        name = mode_name(hb)
        if name.startswith("Mode("):
            problems.append(f"t={t:.2f}s custom_mode {hb.custom_mode} is no mode of this autopilot ({name})")
        if name not in modes:
            modes.append(name)
    if problems:
        raise CheckFailed("; ".join(problems[:3]) + (f" (+{len(problems) - 3} more)" if len(problems) > 3 else ""))
    hb = beats[-1][2]
    state = "armed" if hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED else "disarmed"
    return (f"{state}, {enum_name('MAV_STATE', hb.system_status).removeprefix('MAV_STATE_')}, "
            f"mode {'/'.join(modes)} in {len(beats)} heartbeats")


CHECKS = [
    Check("heartbeat.compid", check_compid, topics=("HEARTBEAT",)),
    Check("heartbeat.rate", check_rate, needs=("heartbeat.compid",), topics=("HEARTBEAT",)),
    Check("heartbeat.fields", check_fields, needs=("heartbeat.compid",), topics=("HEARTBEAT",)),
    Check("heartbeat.consistency", check_consistency, needs=("heartbeat.compid",), topics=("HEARTBEAT",)),
]
