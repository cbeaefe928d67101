"""TCAS encounters flown for real: `python -m sitl` and `python -m planner run`
as separate processes over UDP, the same seeded encounters with TCAS off and
on (the short version of scripts/tcas_encounters).

Without TCAS the aircraft lose separation (that proves the encounters are
real); with it they keep it, through altitude commands the vehicles
acknowledged, and the vehicles heard the COLLISION reports and the ADS-B
traffic relay."""
from __future__ import annotations

import sys

import pytest
from pymavlink import mavutil

from planner.encounters import generate
from planner.mission.model import TcasSettings
from planner.runtime.avoidance import ICAO_BASE

from .support import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import tcas_encounters as te  # noqa: E402

CLASSES = ["head-on", "co-altitude", "head-on-in-trail"]   # two 2-aircraft, one 3-aircraft
SEED = 5
SPEEDUP = 10
S = TcasSettings()


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("encounters")
    encounters = te.renumber(generate(SEED, CLASSES, 1, te.SitlProfiles()))
    off = te.fly(encounters, False, SPEEDUP, out, "enc-off")
    on = te.fly(encounters, True, SPEEDUP, out, "enc-on")
    for f in (off, on):
        assert f.returncode == 0, f.output[-3000:]
        assert not f.failures, f"aircraft not launched: {f.failures}"
    return encounters, off, on, te.analyse(encounters, off, on, S), out


def test_without_tcas_every_encounter_loses_separation(flown):
    _, off, _, results, _ = flown
    assert off.summary["tcas"] is None
    for r in results:
        assert set(r.off) == set(r.encounter.pairs)
        assert r.lost_off, f"{r.encounter.cls}: no loss without TCAS: {r.off}"
        assert not any(e["kind"] == "tcas" for e in off.timeline)


def test_with_tcas_separation_holds_and_no_advisory_brings_aircraft_closer(flown):
    _, _, _, results, _ = flown
    for r in results:
        assert not r.lost_on, f"{r.encounter.cls}: separation lost with TCAS: {r.on}"
        for key, p in r.on.items():
            if r.off[key].lost:
                # the pair that collided without TCAS passed ALIM apart with it
                assert p.min_vertical_inside >= S.alim, (r.encounter.cls, key, p)
        assert r.closer == 0 and r.reversals == 0
        assert r.ras >= len([k for k, p in r.off.items() if p.lost])


def test_advisories_are_complementary_commands_acknowledged_over_mavlink(flown):
    encounters, _, on, _, out = flown
    tcas = on.summary["tcas"]
    assert tcas["commands"] > 0 and tcas["accepted"] == tcas["commands"] and tcas["failed"] == 0
    log = mavutil.mavlink_connection(str(out / "enc-on.tlog"), dialect="ardupilotmega")
    sent: dict[int, list[float]] = {}
    acked: set[int] = set()
    while True:
        m = log.recv_match(type=["COMMAND_LONG", "COMMAND_ACK"])
        if m is None:
            break
        if m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_DO_CHANGE_ALTITUDE:
            sent.setdefault(m.target_system, []).append(m.param1)
        elif m.get_type() == "COMMAND_ACK" and m.command == MAV_CMD_DO_CHANGE_ALTITUDE and m.result == 0:
            acked.add(m.get_srcSystem())
    for enc in encounters:
        first = {f.sysid: sent[f.sysid][0] for f in enc.flights if f.sysid in sent}
        assert len(first) >= 2, (enc.cls, sent)
        planned = {f.sysid: f.standby[2] for f in enc.flights}
        senses = {s: (alt > planned[s]) - (alt < planned[s]) for s, alt in first.items()}
        assert +1 in senses.values() and -1 in senses.values(), (enc.cls, first)   # one up, one down
        assert set(first) <= acked


def test_vehicles_heard_collision_reports_and_adsb_traffic_of_their_encounter_only(flown):
    encounters, off, on, _, _ = flown
    assert off.heard == {}          # TCAS off: nothing relayed
    for enc in encounters:
        ids = {f.sysid for f in enc.flights}
        for f in enc.flights:
            heard = dict(kv.split("=") for kv in on.heard[f.sysid].split())
            icao = {int(x, 16) - ICAO_BASE for x in heard["icao"].split(",")}
            assert icao == ids - {f.sysid}, (f.sysid, heard)      # within 2 km: its encounter only
            assert int(heard["adsb_vehicle"]) >= 10 * len(icao)     # 1 Hz, tens of seconds
            assert set(map(int, heard["collision_ids"].split(","))) <= ids - {f.sysid}
            assert int(heard["worst_threat"]) == 2                   # HIGH: a resolution advisory


MAV_CMD_DO_CHANGE_ALTITUDE = 186
