"""Mission protocol checks: download, upload and read back field by field,
count 0 clears, and how the vehicle answers a GCS that misbehaves (an item
out of sequence, a duplicate, a cancel, silence, a second GCS), in both the
MISSION_REQUEST_INT and the deprecated MISSION_REQUEST styles.

Every change goes through the Guard: the vehicle's own mission is downloaded
first and uploaded back at the end, whatever happens in between.

Real autopilots differ, and every check accepts what the spec allows:
ArduPilot answers an item out of sequence with MISSION_ACK INVALID_SEQUENCE
but keeps the transfer open (MissionItemProtocol::handle_mission_item), and
has no handler for a GCS's cancelling MISSION_ACK during an upload (it times
out after 8 s); the built-in SITL re-requests the expected item instead.
"""
from __future__ import annotations

import math

from ..geo import GeoOrigin
from ..link.mission_client import MissionDownload, MissionUpload, TransferOutcome
from ..link.wire import AUTOPILOT_COMPID, GCS_SYSID, MAV, MissionItem, enum_name
from .base import Check, CheckFailed, CheckSkipped, Context, touch_mission
from .probe import SECOND_GCS_SYSID, describe

MISSION, FENCE, RALLY = (MAV.MAV_MISSION_TYPE_MISSION, MAV.MAV_MISSION_TYPE_FENCE,
                         MAV.MAV_MISSION_TYPE_RALLY)
REQUESTS = ("MISSION_REQUEST_INT", "MISSION_REQUEST")
STEP_TIMEOUT = 8.0      # mission s for the vehicle's next answer (ArduPilot re-requests after 1 s)
GIVE_UP_WAIT = 20.0     # mission s for a vehicle to abandon a silent upload (ArduPilot 8 s, PX4 5 s)
QUIET = 2.5             # mission s without a request = the vehicle stopped asking
# frames that mean the same in MISSION_ITEM_INT (the *_INT ones are deprecated aliases)
SAME_FRAME = {MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
              MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
              MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT}
TOPICS = ("MISSION_",)


# -- helpers shared with the capability and flight checks ---------------------------------
def origin(ctx: Context) -> GeoOrigin:
    """Where the vehicle is: test missions are drawn around it."""
    pos = ctx.probe.position
    if pos is None:
        raise CheckSkipped("no GLOBAL_POSITION_INT yet: nowhere to draw a test mission")
    return GeoOrigin(pos.lat / 1e7, pos.lon / 1e7, (pos.alt - pos.relative_alt) / 1000.0)


def at(o: GeoOrigin, command: int, north: float, east: float, alt: float, **params: float) -> MissionItem:
    lat, lon = o.to_int(east, north)
    return MissionItem(command=command, x=lat, y=lon, z=alt, **params)


def home_at_seq0(ctx: Context) -> bool:
    return ctx.profile.home_at_seq0 if ctx.profile is not None else \
        ctx.facts.get("heartbeats", [(0, 0, None)])[-1][2].autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA


def test_mission(ctx: Context, variant: int = 0) -> tuple[MissionItem, ...]:
    """Four items whose every field survives ArduPilot's and PX4's storage
    (integer hold times, centimetre altitudes), distinct per variant."""
    o = origin(ctx)
    dz = 5.0 * variant
    body = [at(o, MAV.MAV_CMD_NAV_WAYPOINT, 120, 0, 41.5 + dz),
            at(o, MAV.MAV_CMD_NAV_WAYPOINT, 120, 120, 43.25 + dz, param1=2.0),
            at(o, MAV.MAV_CMD_NAV_LOITER_TIME, 0, 120, 45.0 + dz, param1=12.0),
            at(o, MAV.MAV_CMD_NAV_WAYPOINT, -60, 60, 47.75 + dz)]
    home = at(o, MAV.MAV_CMD_NAV_WAYPOINT, 0, 0, 0.0, frame=MAV.MAV_FRAME_GLOBAL)
    return tuple([home, *body] if home_at_seq0(ctx) else body)


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def differences(sent: tuple[MissionItem, ...], got: tuple[MissionItem, ...], skip_seq0: bool,
                ignore_z: bool = False) -> list[str]:
    """Field-by-field differences, with the tolerance of each field's storage."""
    if len(sent) != len(got):
        return [f"{len(got)} items read back, {len(sent)} sent"]
    out = []
    for seq, (a, b) in enumerate(zip(sent, got)):
        if seq == 0 and skip_seq0:
            continue                      # ArduPilot: seq 0 is home, the vehicle's own
        fa, fb = SAME_FRAME.get(a.frame, a.frame), SAME_FRAME.get(b.frame, b.frame)
        checks = [("command", a.command, b.command, 0), ("frame", fa, fb, 0),
                  ("autocontinue", a.autocontinue, b.autocontinue, 0),
                  ("x", a.x, b.x, 1), ("y", a.y, b.y, 1)]
        checks += [(f"param{i}", getattr(a, f"param{i}"), getattr(b, f"param{i}"), 1e-4) for i in range(1, 5)]
        if not ignore_z:
            checks.append(("z", a.z, b.z, 0.011))
        for name, va, vb, tol in checks:
            both_nan = isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb)
            if not both_nan and not abs(va - vb) <= tol:
                out.append(f"item {seq}: {name} sent {_num(va)} read back {_num(vb)}")
    return out


async def download(ctx: Context, mtype: int = MISSION) -> TransferOutcome:
    return await ctx.probe.run(MissionDownload(ctx.probe.sysid, AUTOPILOT_COMPID, mtype))


async def remember_original(ctx: Context, mtype: int = MISSION) -> None:
    """Download the vehicle's own items of this type, once, so they can be put back."""
    if mtype not in ctx.guard.missions:
        out = await download(ctx, mtype)
        if not out.ok:
            raise CheckFailed(f"could not download the vehicle's own items to restore later: {out.detail}")
        ctx.guard.missions[mtype] = out.items


async def upload(ctx: Context, items, mtype: int = MISSION) -> TransferOutcome:
    touch_mission(ctx, mtype)
    return await ctx.probe.run(MissionUpload(ctx.probe.sysid, AUTOPILOT_COMPID, items, mtype))


def _for(gcs_sysid: int, mtype: int):
    def pred(m) -> bool:
        return (getattr(m, "target_system", gcs_sysid) == gcs_sysid
                and getattr(m, "mission_type", 0) == mtype)
    return pred


async def next_answer(ctx: Context, mtype: int = MISSION, timeout: float = STEP_TIMEOUT,
                      gcs: int = GCS_SYSID):
    """The vehicle's next MISSION_REQUEST[_INT] or MISSION_ACK for us, or None."""
    mine = _for(gcs, mtype)
    return await ctx.probe.wait_for(
        lambda m: m.get_type() in REQUESTS + ("MISSION_ACK",) and mine(m), timeout)


async def settle(ctx: Context, mtype: int = MISSION, quiet: float = 0.5, limit: float = 8.0) -> None:
    """Let the late answers to an earlier exchange (a resend's duplicate ACK)
    arrive before a scripted exchange starts, so they are not taken for its own."""
    probe = ctx.probe
    mine = _for(GCS_SYSID, mtype)
    deadline = probe.clock.now() + limit
    while probe.clock.now() < deadline:
        late = await probe.wait_for(lambda m: m.get_type().startswith("MISSION_") and m.get_type() not in (
            "MISSION_CURRENT", "MISSION_ITEM_REACHED") and mine(m), quiet)
        if late is None:
            return


async def first_request(ctx: Context, mtype: int = MISSION, gcs: int = GCS_SYSID):
    """The vehicle's answer to our MISSION_COUNT: its first request, or an error ACK
    (an ACCEPTED ACK here can only be a late answer to an earlier transfer)."""
    probe = ctx.probe
    deadline = probe.clock.now() + STEP_TIMEOUT
    while probe.clock.now() < deadline:
        ans = await next_answer(ctx, mtype, timeout=max(deadline - probe.clock.now(), 0.01), gcs=gcs)
        if ans is None or ans.get_type() != "MISSION_ACK" or ans.type != MAV.MAV_MISSION_ACCEPTED:
            return ans
    return None


async def wait_request(ctx: Context, items, seq: int, mtype: int = MISSION):
    """The vehicle's request for item `seq` (or anything else but an earlier item).
    A request for an earlier item is the vehicle's retry crossing our answer on
    the wire: it is answered again, as any client does."""
    while True:
        ans = await next_answer(ctx, mtype)
        if ans is None or ans.get_type() not in REQUESTS or ans.seq >= seq:
            return ans
        ctx.probe.send(item_msg(ctx, items, ans.seq, mtype))


def item_msg(ctx: Context, items, seq: int, mtype: int = MISSION, seq_field: int | None = None):
    return items[seq].to_message(ctx.probe.sysid, AUTOPILOT_COMPID,
                                 seq if seq_field is None else seq_field, mtype)


def count_msg(ctx: Context, n: int, mtype: int = MISSION):
    return MAV.MAVLink_mission_count_message(ctx.probe.sysid, AUTOPILOT_COMPID, n, mtype)


async def finish_upload(ctx: Context, items, mtype: int = MISSION, first=None, timeout: float = 30.0):
    """Answer every request with the right item until the vehicle ACKs; returns the ACK
    (or None). `first` is an answer already received and not yet served."""
    deadline = ctx.probe.clock.now() + timeout
    ans = first
    while ctx.probe.clock.now() < deadline:
        if ans is None:
            ans = await next_answer(ctx, mtype)
            if ans is None:
                return None
        if ans.get_type() == "MISSION_ACK":
            if ans.type == MAV.MAV_MISSION_INVALID_SEQUENCE:
                ans = None                # ArduPilot's answer to a wrong seq: it asks again
                continue
            return ans
        if 0 <= ans.seq < len(items):
            ctx.probe.send(item_msg(ctx, items, ans.seq, mtype))
        ans = None
    return None


async def expect_mission(ctx: Context, expected, what: str, mtype: int = MISSION) -> None:
    back = await download(ctx, mtype)
    if not back.ok:
        raise CheckFailed(f"could not read the mission back to check it is {what}: {back.detail}")
    diffs = differences(tuple(expected), back.items, home_at_seq0(ctx) and mtype == MISSION)
    if diffs:
        raise CheckFailed(f"the vehicle's mission is not {what}: " + "; ".join(diffs[:4]))


async def put(ctx: Context, items, mtype: int = MISSION) -> None:
    """Make `items` the vehicle's mission, as the starting point of a check."""
    out = await upload(ctx, items, mtype)
    if not out.ok:
        raise CheckFailed(f"could not set up the check: upload failed: {out.detail}")
    await settle(ctx, mtype)


def _requested(msgs) -> list[int]:
    return [m.seq for m in msgs if m.get_type() in REQUESTS]


# -- the checks ---------------------------------------------------------------------------
async def check_download(ctx: Context) -> str:
    out = await download(ctx)
    if not out.ok:
        raise CheckFailed(f"download failed: {out.detail}")
    ctx.guard.missions[MISSION] = out.items
    return f"{len(out.items)} item{'' if len(out.items) == 1 else 's'}" + (
        " (seq 0 is home)" if home_at_seq0(ctx) else "")


async def check_upload(ctx: Context) -> str:
    items = test_mission(ctx)
    mark = ctx.probe.mark()
    out = await upload(ctx, items)
    asked = _requested(ctx.probe.since(mark, _for(GCS_SYSID, MISSION)))
    first = list(dict.fromkeys(asked))
    acks = [m for m in ctx.probe.since(mark, lambda m: m.get_type() == "MISSION_ACK")]
    if first != list(range(len(items))):
        missing = sorted(set(range(len(items))) - set(asked))
        ack = f"; it answered {enum_name('MAV_MISSION_RESULT', acks[-1].type)}" if acks else ""
        raise CheckFailed(f"the vehicle asked for items {first} of {len(items)}"
                          + (f", never for {missing}" if missing else ", out of order") + ack)
    if not out.ok:
        raise CheckFailed(f"upload of {len(items)} items failed: {out.detail}")
    styles = sorted({m.get_type() for m in ctx.probe.since(mark) if m.get_type() in REQUESTS})
    ctx.facts["request_style"] = styles
    return f"{len(items)} items, each requested once in order ({', '.join(styles)}), ACCEPTED"


async def check_readback(ctx: Context) -> str:
    items = test_mission(ctx)
    mark = ctx.probe.mark()
    back = await download(ctx)
    if not back.ok:
        raise CheckFailed(f"read back failed: {back.detail}")
    diffs = differences(items, back.items, home_at_seq0(ctx))
    if diffs:
        raise CheckFailed("; ".join(diffs[:6]) + (f" (+{len(diffs) - 6} more)" if len(diffs) > 6 else ""))
    answers = {m.get_type() for m in ctx.probe.since(mark) if m.get_type().startswith("MISSION_ITEM")}
    ctx.facts["mission_int"] = answers == {"MISSION_ITEM_INT"}
    skipped = " (seq 0 is home)" if home_at_seq0(ctx) else ""
    return f"{len(items)} items identical field by field{skipped}"


async def check_request_styles(ctx: Context) -> str:
    """Download with the deprecated MISSION_REQUEST: the answer is MISSION_ITEM
    (float degrees), as the spec says and ArduPilot and PX4 do."""
    items = test_mission(ctx)
    await settle(ctx)
    probe = ctx.probe
    probe.send(MAV.MAVLink_mission_request_list_message(probe.sysid, AUTOPILOT_COMPID, MISSION))
    cnt = await probe.wait_for(lambda m: m.get_type() == "MISSION_COUNT" and _for(GCS_SYSID, MISSION)(m),
                               STEP_TIMEOUT)
    if cnt is None or cnt.count != len(items):
        raise CheckFailed(f"MISSION_REQUEST_LIST answered {describe(cnt) if cnt else 'nothing'}, "
                          f"expected count {len(items)}")
    for seq in range(len(items)):
        got = None
        for _ in range(3):
            probe.send(MAV.MAVLink_mission_request_message(probe.sysid, AUTOPILOT_COMPID, seq, MISSION))
            got = await probe.wait_for(lambda m: m.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT")
                                       and m.seq == seq and _for(GCS_SYSID, MISSION)(m), 3.0)
            if got is not None:
                break
        if got is None:
            raise CheckFailed(f"no answer to MISSION_REQUEST(seq={seq})")
        if got.get_type() != "MISSION_ITEM":
            raise CheckFailed(f"MISSION_REQUEST(seq={seq}) answered with {got.get_type()}; "
                              f"the spec (and ArduPilot, PX4) answer it with MISSION_ITEM")
        if seq == 0 and home_at_seq0(ctx):
            continue
        want = items[seq]
        if (got.command != want.command or abs(got.x - want.x / 1e7) > 2e-5
                or abs(got.y - want.y / 1e7) > 2e-5 or abs(got.z - want.z) > 0.011):
            raise CheckFailed(f"MISSION_ITEM {seq} differs: {describe(got)} for {want}")
    probe.send(MAV.MAVLink_mission_ack_message(probe.sysid, AUTOPILOT_COMPID, MAV.MAV_MISSION_ACCEPTED,
                                               MISSION))
    asks = ctx.facts.get("request_style", [])
    return (f"MISSION_REQUEST answered with MISSION_ITEM, MISSION_REQUEST_INT with MISSION_ITEM_INT; "
            f"the vehicle asks with {'/'.join(asks) or '?'}")


async def check_clear(ctx: Context) -> str:
    await settle(ctx)
    probe = ctx.probe
    touch_mission(ctx, MISSION)
    probe.send(count_msg(ctx, 0))
    ack = await probe.wait_for(lambda m: m.get_type() == "MISSION_ACK" and _for(GCS_SYSID, MISSION)(m),
                               STEP_TIMEOUT)
    if ack is None or ack.type != MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed(f"MISSION_COUNT(count=0) answered "
                          f"{enum_name('MAV_MISSION_RESULT', ack.type) if ack else 'nothing'}")
    back = await download(ctx)
    left = 1 if home_at_seq0(ctx) else 0
    if not back.ok or len(back.items) != left:
        raise CheckFailed(f"after count 0 the vehicle holds "
                          f"{len(back.items) if back.ok else '?'} items (expected {left})")
    return "ACCEPTED, mission empty" + (" (home only)" if left else "")


async def begin_upload(ctx: Context, count: int, from_zero: bool = False):
    """Send MISSION_COUNT and return the vehicle's first item request; a
    FAIL when it answers anything else (or, with `from_zero`, asks for an
    item other than 0)."""
    ctx.probe.send(count_msg(ctx, count))
    req = await first_request(ctx)
    if req is None or req.get_type() not in REQUESTS or (from_zero and req.seq != 0):
        raise CheckFailed(f"MISSION_COUNT answered {describe(req) if req else 'nothing'}")
    return req


async def check_out_of_sequence(ctx: Context) -> str:
    old, new = test_mission(ctx, 0), test_mission(ctx, 1)
    await put(ctx, old)
    probe = ctx.probe
    await begin_upload(ctx, len(new), from_zero=True)
    probe.send(item_msg(ctx, new, 2))          # item 2 where item 0 was asked for
    ans = await next_answer(ctx)
    if ans is None:
        raise CheckFailed("no answer after an out-of-sequence item (expected a re-request of "
                          "item 0 or MISSION_ACK INVALID_SEQUENCE)")
    if ans.get_type() == "MISSION_ACK" and ans.type == MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed("the vehicle ACCEPTED a transfer after an out-of-sequence item")
    if ans.get_type() in REQUESTS and ans.seq != 0:
        raise CheckFailed(f"after item 2 for request 0 the vehicle asked for item {ans.seq}: "
                          f"it took the out-of-sequence item")
    reaction = "re-requested item 0" if ans.get_type() in REQUESTS else \
        f"answered {enum_name('MAV_MISSION_RESULT', ans.type)}"
    aborted = ans.get_type() == "MISSION_ACK" and ans.type != MAV.MAV_MISSION_INVALID_SEQUENCE
    if aborted:
        await expect_mission(ctx, old, "the old one after the aborted transfer")
        return f"out-of-sequence item: vehicle {reaction} and aborted; old mission kept"
    ack = await finish_upload(ctx, new, first=ans if ans.get_type() in REQUESTS else None)
    if ack is None or ack.type != MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed(f"after the vehicle {reaction}, the corrected transfer ended with "
                          f"{enum_name('MAV_MISSION_RESULT', ack.type) if ack else 'no ACK'}")
    await expect_mission(ctx, new, "the corrected upload")
    return f"item 2 sent for request 0: vehicle {reaction}; the transfer then completed intact"


async def check_duplicate_item(ctx: Context) -> str:
    items = test_mission(ctx, 2)
    await settle(ctx)
    probe = ctx.probe
    touch_mission(ctx, MISSION)
    req = await begin_upload(ctx, len(items), from_zero=True)
    probe.send(item_msg(ctx, items, 0))
    req = await wait_request(ctx, items, 1)
    if req is None or req.get_type() not in REQUESTS or req.seq != 1:
        raise CheckFailed(f"item 0 answered {describe(req) if req else 'nothing'}")
    probe.send(item_msg(ctx, items, 0))          # item 0 again
    ack = await finish_upload(ctx, items)
    if ack is None or ack.type != MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed(f"a duplicated item broke the transfer: "
                          f"{enum_name('MAV_MISSION_RESULT', ack.type) if ack else 'no ACK'}")
    await expect_mission(ctx, items, "the uploaded one after a duplicated item")
    return "a duplicated item 0 was ignored; the transfer completed intact"


async def check_duplicate_request(ctx: Context) -> str:
    """A GCS that asks for the same item twice (its answer was late) gets it twice, the same."""
    items = test_mission(ctx, 0)          # what mission.upload left on the vehicle
    await settle(ctx)
    probe = ctx.probe
    probe.send(MAV.MAVLink_mission_request_list_message(probe.sysid, AUTOPILOT_COMPID, MISSION))
    cnt = await probe.wait_for(lambda m: m.get_type() == "MISSION_COUNT" and _for(GCS_SYSID, MISSION)(m),
                               STEP_TIMEOUT)
    if cnt is None or cnt.count != len(items):
        raise CheckFailed(f"MISSION_REQUEST_LIST answered {describe(cnt) if cnt else 'nothing'}")
    answers = []
    for seq in (0, 1, 1, 2):
        probe.send(MAV.MAVLink_mission_request_int_message(probe.sysid, AUTOPILOT_COMPID, seq, MISSION))
        got = await probe.wait_for(lambda m: m.get_type() == "MISSION_ITEM_INT" and m.seq == seq
                                   and _for(GCS_SYSID, MISSION)(m), STEP_TIMEOUT)
        if got is None:
            raise CheckFailed(f"no MISSION_ITEM_INT for request {seq}"
                              + (" asked a second time" if len(answers) == 2 else ""))
        answers.append(MissionItem.from_message(got))
    probe.send(MAV.MAVLink_mission_ack_message(probe.sysid, AUTOPILOT_COMPID, MAV.MAV_MISSION_ACCEPTED,
                                               MISSION))
    if answers[1] != answers[2]:
        raise CheckFailed(f"item 1 asked twice came back different: {answers[1]} then {answers[2]}")
    return "item 1 asked twice: answered twice, identical"


async def _until_quiet(ctx: Context, limit: float) -> tuple[float, object | None, int]:
    """Wait until the vehicle stops asking for items (QUIET s without a request)
    or ends the transfer with an ACK: (seconds it took, the ACK, re-requests seen).
    Quiet is measured on the vehicle's own clock when it sends one, so a vehicle
    that is merely slow (a loaded simulator) is not taken for one that gave up."""
    probe = ctx.probe
    t0, v0 = probe.clock.now(), probe.vehicle_ms
    last_t, last_v = t0, v0
    asked = 0

    def elapsed(since_t: float, since_v: int | None) -> float:
        if since_v is not None and probe.vehicle_ms is not None:
            return (probe.vehicle_ms - since_v) / 1000.0
        return probe.clock.now() - since_t
    while elapsed(t0, v0) < limit:
        ans = await next_answer(ctx, timeout=0.5)
        if ans is None:
            if elapsed(last_t, last_v) >= QUIET:
                return elapsed(t0, v0) - QUIET, None, asked
            continue
        if ans.get_type() == "MISSION_ACK":
            return elapsed(t0, v0), ans, asked
        asked += 1
        last_t, last_v = probe.clock.now(), probe.vehicle_ms
    raise CheckFailed(f"the vehicle still asks for items {limit:g} s after the GCS went quiet "
                      f"({asked} requests): it never gives the transfer up")


async def check_cancel(ctx: Context) -> str:
    old, new = test_mission(ctx, 0), test_mission(ctx, 3)
    await put(ctx, old)
    probe = ctx.probe
    await begin_upload(ctx, len(new))
    probe.send(item_msg(ctx, new, 0))
    await wait_request(ctx, new, 1)
    probe.send(MAV.MAVLink_mission_ack_message(probe.sysid, AUTOPILOT_COMPID,
                                               MAV.MAV_MISSION_OPERATION_CANCELLED, MISSION))
    took, ack, asked = await _until_quiet(ctx, GIVE_UP_WAIT)
    await expect_mission(ctx, old, "the old one after the GCS cancelled")
    how = "stopped at once" if asked == 0 else f"asked {asked} more times, then timed out after {took:.1f} s"
    return f"cancelled after item 0: vehicle {how}; old mission kept"


async def check_silent_client(ctx: Context) -> str:
    old, new = test_mission(ctx, 0), test_mission(ctx, 3)
    await put(ctx, old)
    probe = ctx.probe
    await begin_upload(ctx, len(new))
    probe.send(item_msg(ctx, new, 0))
    took, ack, asked = await _until_quiet(ctx, GIVE_UP_WAIT)
    if ack is not None and ack.type == MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed("the vehicle ACCEPTED an upload the GCS never finished")
    await expect_mission(ctx, old, "the old one after the GCS went silent")
    end = f"ended it with {enum_name('MAV_MISSION_RESULT', ack.type)}" if ack else "stopped asking"
    return f"GCS silent after item 0: vehicle re-requested {asked} times, {end} after {took:.1f} s; old mission kept"


async def check_second_gcs(ctx: Context) -> str:
    mine, theirs = test_mission(ctx, 1), test_mission(ctx, 4)
    await settle(ctx)
    probe = ctx.probe
    touch_mission(ctx, MISSION)
    req = await begin_upload(ctx, len(mine))
    mark = probe.mark()
    probe.send_second_gcs(count_msg(ctx, len(theirs)))
    other = await next_answer(ctx, gcs=SECOND_GCS_SYSID, timeout=2.0)
    if other is not None and other.get_type() in REQUESTS:
        raise CheckFailed(f"the vehicle started a second upload for GCS {SECOND_GCS_SYSID} "
                          f"during ours ({describe(other)})")
    answer = (f"answered it {enum_name('MAV_MISSION_RESULT', other.type)}" if other is not None
              else "ignored it")
    first = next((m for m in probe.since(mark, _for(GCS_SYSID, MISSION)) if m.get_type() in REQUESTS), req)
    ack = await finish_upload(ctx, mine, first=first)
    if ack is None or ack.type != MAV.MAV_MISSION_ACCEPTED:
        raise CheckFailed(f"our transfer did not survive the second GCS: "
                          f"{enum_name('MAV_MISSION_RESULT', ack.type) if ack else 'no ACK'}")
    await expect_mission(ctx, mine, "ours after a second GCS tried to upload")
    return f"second GCS (sysid {SECOND_GCS_SYSID}) mid-transfer: vehicle {answer}; our transfer completed"


# -- fence and rally: where AUTOPILOT_VERSION claims them --------------------------------
def test_fence(ctx: Context) -> tuple[MissionItem, ...]:
    """An inclusion polygon well around the vehicle (it never stands outside)."""
    o = origin(ctx)
    corners = [(800, -800), (800, 800), (-800, 800), (-800, -800)]
    return tuple(at(o, MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, n, e, 0.0, param1=4.0,
                    frame=MAV.MAV_FRAME_GLOBAL) for n, e in corners)


def test_rally(ctx: Context) -> tuple[MissionItem, ...]:
    o = origin(ctx)
    return (at(o, MAV.MAV_CMD_NAV_RALLY_POINT, 150, -90, 60.0, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT),)


async def round_trip(ctx: Context, mtype: int, items, ignore_z: bool) -> str:
    """Download the original, upload `items`, read them back field by field."""
    name = {FENCE: "fence", RALLY: "rally"}[mtype]
    orig = await download(ctx, mtype)
    if not orig.ok:
        raise CheckFailed(f"{name} download failed: {orig.detail}")
    ctx.guard.missions[mtype] = orig.items
    out = await upload(ctx, items, mtype)
    if not out.ok:
        raise CheckFailed(f"{name} upload of {len(items)} items failed: {out.detail}")
    back = await download(ctx, mtype)
    if not back.ok:
        raise CheckFailed(f"{name} read back failed: {back.detail}")
    diffs = differences(tuple(items), back.items, False, ignore_z=ignore_z)
    if diffs:
        raise CheckFailed(f"{name} read back differs: " + "; ".join(diffs[:4]))
    return f"{name}: {len(orig.items)} stored, {len(items)} uploaded and read back identical"


CHECKS = [
    Check("mission.download", check_download, topics=TOPICS),
    Check("mission.upload", check_upload, needs=("mission.download",), topics=TOPICS),
    Check("mission.readback", check_readback, needs=("mission.upload",), topics=TOPICS),
    Check("mission.request-styles", check_request_styles, needs=("mission.readback",), topics=TOPICS),
    Check("mission.duplicate-request", check_duplicate_request, needs=("mission.readback",), topics=TOPICS),
    Check("mission.clear-count0", check_clear, needs=("mission.upload",), topics=TOPICS),
    Check("mission.duplicate-item", check_duplicate_item, needs=("mission.readback",), topics=TOPICS),
    Check("mission.out-of-sequence", check_out_of_sequence, needs=("mission.readback",), topics=TOPICS),
    Check("mission.cancel", check_cancel, needs=("mission.readback",), topics=TOPICS),
    Check("mission.silent-client", check_silent_client, needs=("mission.readback",), topics=TOPICS),
    Check("mission.second-gcs", check_second_gcs, needs=("mission.readback",), topics=TOPICS),
]
