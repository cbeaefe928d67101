"""Every microservice through the loss proxy (real UDP, one process): mission
upload and download, commands and parameters against the built-in vehicles
with ArduPilot and PX4 semantics, at 20-30 % drop plus duplication,
reordering and delay, in both directions, for several seeds.

The proof is the vehicle itself: after every upload its committed mission is
compared field by field with what was sent (and read back over the lossy
link too). A failed upload must say why and leave the vehicle's previous
mission untouched; a mixed mission fails the test."""
from __future__ import annotations

import asyncio
import random

import pytest

from planner.link.command_client import CommandTransaction
from planner.link.mission_client import MissionDownload, MissionUpload, mission_difference
from planner.link.param_client import ParamList, ParamRead, ParamSet
from planner.link.wire import MAV, MissionItem

from .linkrig import LinkRig
from .lossproxy import Impairment, impairment

SEEDS = (1, 2)


def _mission(rng: random.Random, n: int, home_at_seq0: bool) -> list[MissionItem]:
    """A mission whose every field varies, so a swapped or stale item shows."""
    items = []
    for i in range(n):
        cmd = rng.choice((MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_TURNS,
                          MAV.MAV_CMD_NAV_LOITER_TIME))
        items.append(MissionItem(cmd, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                 param1=float(rng.randint(0, 5)), param2=rng.choice((0.0, 1.0)),
                                 param3=float(rng.randint(-80, 80)), param4=0.0,
                                 x=int(43.5645e7) + rng.randint(-20000, 20000),
                                 y=int(1.4790e7) + rng.randint(-20000, 20000),
                                 z=round(rng.uniform(30, 120), 2)))
    if home_at_seq0:
        items[0] = MissionItem(MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL, x=int(43.5645e7),
                               y=int(1.479e7), z=150.0)
    return items


def _held(vehicle, home_at_seq0: bool) -> tuple[MissionItem, ...]:
    """The mission the vehicle has committed, as wire items (its own store)."""
    if home_at_seq0:
        stored = vehicle.missions.items
    else:
        stored = vehicle.missions.items[1:]     # PX4: the core keeps home at index 0
    return tuple(MissionItem(it.command, it.frame, it.param1, it.param2, it.param3, it.param4,
                             it.x, it.y, it.z, it.autocontinue) for it in stored)


async def _upload_and_check(rig, sysid, items, previous, home_at_seq0):
    """Upload; then the vehicle holds exactly `items` (success) or exactly
    `previous` (a failure that names the item and the reason)."""
    first = 1 if home_at_seq0 else 0
    outcome = await rig.hub.run(MissionUpload(sysid, 1, items, home_at_seq0=home_at_seq0))
    held = _held(rig.vehicle(sysid), home_at_seq0)
    if outcome.ok:
        assert mission_difference(tuple(items), held, first) is None, outcome
        down = await rig.hub.run(MissionDownload(sysid, 1))
        if down.ok:   # read back over the same bad link, field by field
            assert mission_difference(tuple(items), down.items, first) is None
        return True, outcome
    assert outcome.detail and outcome.result.value in ("rejected", "timeout")
    if outcome.unsettled:
        # the last item was out and neither the final ACK nor a read-back
        # came: the outcome says the vehicle holds one mission or the other
        # (whole); it must not hold a mix of them
        assert "could not be read back" in outcome.detail, outcome
        assert (mission_difference(previous, held, first) is None
                or mission_difference(tuple(items), held, first) is None), \
            f"unsettled upload ({outcome.detail}) left a mixed mission"
        return False, outcome
    assert mission_difference(previous, held, first) is None, \
        f"failed upload ({outcome.detail}) left a mixed mission"
    return False, outcome


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind, rate", [("fixedwing", 0.3), ("multirotor:px4", 0.3),
                                        ("multirotor", 0.2)])
def test_mission_uploads_survive_a_bad_link(kind, rate, seed):
    home0 = not kind.endswith(":px4")

    async def main():
        bad = impairment(rate)
        async with LinkRig([kind], bad, bad, seed=seed) as rig:
            rng = random.Random(seed)
            previous = _held(rig.vehicle(1), home0)
            ok = 0
            for n in (10, 20, 6):
                items = _mission(rng, n, home0)
                success, _ = await _upload_and_check(rig, 1, items, previous, home0)
                ok += success
                previous = _held(rig.vehicle(1), home0)   # checked above: one whole mission
            c = rig.proxy.up.counters, rig.proxy.down.counters
            assert all(x.dropped and x.duplicated and x.held for x in c), rig.proxy.summary()
            return ok

    ok = asyncio.run(main())
    assert ok >= 2, f"only {ok} of 3 uploads succeeded at {rate:.0%} loss"


def test_ambiguous_end_is_read_back_before_success_is_claimed():
    """Every final ACK lost (ArduPilot then answers ERROR to the resent last
    item): the upload reads the mission back and succeeds only on a match."""
    async def main():
        async with LinkRig(["fixedwing"]) as rig:
            rng = random.Random(5)
            items = _mission(rng, 6, True)
            proxy = rig.proxy
            original = proxy._from_downstream

            def drop_accept(data, peer):
                msgs = MAV.MAVLink(None).parse_buffer(data) or []
                if any(m.get_type() == "MISSION_ACK" and m.type == MAV.MAV_MISSION_ACCEPTED for m in msgs):
                    return
                original(data, peer)
            proxy._from_downstream = drop_accept
            outcome = await rig.hub.run(MissionUpload(1, 1, items))
            assert outcome.ok and "read back" in outcome.detail, outcome
            assert mission_difference(tuple(items), _held(rig.vehicle(1), True), 1) is None
    asyncio.run(main())


@pytest.mark.parametrize("seed", SEEDS)
def test_commands_survive_a_bad_link(seed):
    """DO_CHANGE_SPEED with a new speed each time: every ACCEPTED outcome is
    the vehicle's state right then; resends never double an effect."""
    async def main():
        bad = impairment(0.3)
        async with LinkRig(["fixedwing", "multirotor:px4"], bad, bad, seed=seed) as rig:
            accepted = 0
            for i in range(12):
                sysid = 1 + i % 2
                speed = 10.0 + i
                out = await rig.hub.run(CommandTransaction(sysid, 1, MAV.MAV_CMD_DO_CHANGE_SPEED,
                                                           (1.0, speed, -1.0)))
                if out.ok:
                    accepted += 1
                    assert rig.vehicle(sysid).ap.speed_override == speed
                else:
                    assert out.result.name == "TIMEOUT" and "DO_CHANGE_SPEED" in str(out)
                # A COMMAND_ACK names only the command, so a duplicated ACK of this
                # one, still in flight, would pass for the answer to the next
                # DO_CHANGE_SPEED: MAVLink cannot tell them apart, and no client
                # can. Let the link drain first, as a GCS does between commands.
                await asyncio.sleep(0.1)
            return accepted
    # 6 attempts at a 0.5 chance each fail 1 command in 60; a loaded machine
    # adds some: 2 of 12 may time out (cleanly, checked above), not more
    assert asyncio.run(main()) >= 10


@pytest.mark.parametrize("seed, kind, bytewise", [(1, "fixedwing", False), (2, "multirotor:px4", True)])
def test_parameters_survive_a_bad_link(seed, kind, bytewise):
    async def main():
        bad = impairment(0.3)
        async with LinkRig([kind], bad, bad, seed=seed) as rig:
            store = rig.vehicle(1).params
            listing = await rig.hub.run(ParamList(1, 1, bytewise=bytewise))
            assert listing.ok, listing.detail
            names = [store.name_at(i) for i in range(len(store))]
            assert sorted(listing.params) == sorted(names)
            for name in names:
                assert listing.params[name].value == pytest.approx(store.get(name), rel=1e-6), name
            # a REAL32 and an INT one, set and checked on the vehicle
            real, integer = (("WP_RADIUS", "FS_GCS_ENABL") if not bytewise
                             else ("NAV_ACC_RAD", "COM_DL_LOSS_T"))
            real_type = listing.params[real].type
            for name, value in ((real, 17.5 if real_type == MAV.MAV_PARAM_TYPE_REAL32 else 17),
                                (integer, 0), (integer, 1)):
                ptype = listing.params[name].type
                out = await rig.hub.run(ParamSet(1, 1, name, value, ptype, bytewise=bytewise))
                assert out.ok, out.detail
                assert store.get(name) == pytest.approx(value)
                # A PARAM_VALUE answers no request in particular: older echoes
                # still held back on the link would be read as the value.
                await rig.proxy.drained()
                read = await rig.hub.run(ParamRead(1, 1, name, bytewise=bytewise))
                assert read.ok and read.params[name].value == pytest.approx(value)
            missing = await rig.hub.run(ParamSet(1, 1, "NO_SUCH_PARAM", 1.0))
            assert not missing.ok and "NO_SUCH_PARAM" in missing.detail
    asyncio.run(main())


def test_proxy_keeps_one_return_address_per_vehicle():
    """Three vehicles behind one proxy port: three routes at three distinct
    addresses, and what is sent to a sysid reaches that vehicle only."""
    async def main():
        async with LinkRig(["fixedwing", "multirotor", "multirotor:px4"]) as rig:
            addresses = {s: r.address for s, r in rig.hub.routes.items()}
            assert sorted(addresses) == [1, 2, 3]
            assert len(set(addresses.values())) == 3
            assert len(rig.proxy.peers) == 3
            for sysid in (1, 2, 3):
                name = "SYSID_THISMAV" if sysid < 3 else "MAV_SYS_ID"
                read = await rig.hub.run(ParamRead(sysid, 1, name, bytewise=sysid == 3))
                assert read.ok and read.params[name].value == sysid
    asyncio.run(main())


def test_impairment_rates_and_seed():
    imp = Impairment(drop=0.25, dup=0.1, reorder=0.2, delay=0.01, jitter=0.01, hold=0.05)
    plans = [imp.schedule(random.Random(7)) for _ in range(2)]
    assert plans[0] == plans[1]                       # same seed, same fate
    rng = random.Random(1)
    n = 20000
    sched = [imp.schedule(rng) for _ in range(n)]
    dropped = sum(not s for s in sched) / n
    kept = [s for s in sched if s]
    dup = sum(len(s) == 2 for s in kept) / len(kept)
    held = sum(d > 0.02 for s in kept for d in s) / sum(len(s) for s in kept)
    assert abs(dropped - 0.25) < 0.015 and abs(dup - 0.1) < 0.01 and abs(held - 0.2) < 0.015
    assert all(0.01 <= d <= 0.02 + 0.1 for s in kept for d in s)
    with pytest.raises(ValueError):
        Impairment(drop=1.5)
