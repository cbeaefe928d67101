"""Link-loss detection without false alarms on a lossy but live link, and
messages addressed to someone else (or from an unexpected system) ignored
on both sides, as ArduPilot, PX4 and MAVSDK do."""
from __future__ import annotations

import asyncio
import random

from pymavlink.dialects.v20 import ardupilotmega as mav

from planner.geo import GeoOrigin
from planner.link.command_client import CommandTransaction
from planner.link.hub import Hub
from planner.link.mission_client import MissionUpload
from planner.link.telemetry import FleetTelemetry, VehicleState, link_lost
from planner.link.wire import MAV, MissionItem
from sitl.testing import FakeGCS

from .linkrig import LinkRig
from .lossproxy import impairment
from .sitl_sim import HOME, Sim

TIMEOUT = 5.0    # the missions' heartbeat_timeout (ArduPilot's GCS failsafe)


# -- liveness ---------------------------------------------------------------------
def _stream(period: float, seconds: float):
    """Send times of one message kind at `period` s (one vehicle's stream)."""
    t = random.random() * period
    while t < seconds:
        yield t
        t += period


def test_heartbeats_alone_would_raise_false_alarms_at_30_percent_loss():
    """Why liveness counts every message: over 10 hours at 1 Hz and 30 %
    loss, five heartbeats in a row go missing several times; the vehicle's
    whole stream (HEARTBEAT 1 Hz, GLOBAL_POSITION_INT 4 Hz, SYS_STATUS,
    BATTERY_STATUS, MISSION_CURRENT ... 1 Hz) never falls silent that long."""
    rng = random.Random(3)
    hours = 10 * 3600.0
    heartbeats = [t for t in _stream(1.0, hours) if rng.random() >= 0.3]
    gaps = sum(b - a > TIMEOUT for a, b in zip(heartbeats, heartbeats[1:]))
    assert gaps >= 3
    stream = sorted(t for period in (1.0, 0.25, 1.0, 1.0, 1.0, 0.5)
                    for t in _stream(period, hours) if rng.random() >= 0.3)
    v = VehicleState(1)
    alarms = 0
    for t in stream:
        if v.seen >= 0 and link_lost(t, v, TIMEOUT):
            alarms += 1
        v.seen = t
    assert alarms == 0


def test_lossy_live_link_is_never_lost_and_a_dead_one_is_found_in_time():
    async def main():
        bad = impairment(0.3)
        async with LinkRig(["fixedwing", "multirotor:px4"], bad, bad, seed=4) as rig:
            tel = FleetTelemetry(GeoOrigin(*HOME), rig.clock.now)
            rig.hub.subscribe(tel.on_message)
            clock = rig.clock
            end = clock.now() + 120.0                     # two minutes of mission time
            false_alarms = 0
            await rig.wait_for(lambda: all(tel.get(s).seen > 0 for s in (1, 2)), what="telemetry")
            while clock.now() < end:
                false_alarms += sum(link_lost(clock.now(), tel.get(s), TIMEOUT) for s in (1, 2))
                await clock.sleep(0.2)
            assert false_alarms == 0
            assert rig.proxy.up.counters.dropped > 100
            rig.proxy.blocked = True                       # the radio dies
            cut = clock.now()
            await rig.wait_for(lambda: all(link_lost(clock.now(), tel.get(s), TIMEOUT) for s in (1, 2)),
                               what="the link to be declared lost")
            # the last message got through a little before the cut (at most the
            # proxy's hold plus a telemetry period), and it is found within 2 s
            assert TIMEOUT - 1.0 < clock.now() - cut < TIMEOUT + 2.0
    asyncio.run(main())


# -- addressed to another system: the vehicle side ---------------------------------
def test_vehicle_ignores_what_is_addressed_to_another_system():
    """ArduPilot's MAVLink routing delivers locally only what targets its
    sysid or 0; every server of the SITL checks the same."""
    s = Sim(["fixedwing"])
    v = s.v(1)
    speed0 = v.ap.speed_override
    for msg in (mav.MAVLink_command_long_message(2, 1, 178, 0, 1, 23, -1, 0, 0, 0, 0),
                mav.MAVLink_mission_count_message(2, 1, 3, 0),
                mav.MAVLink_mission_request_list_message(2, 1, 0),
                mav.MAVLink_param_set_message(2, 1, b"WP_RADIUS", 55.0, 9),
                mav.MAVLink_param_request_list_message(2, 1),
                mav.MAVLink_command_long_message(1, 50, 178, 0, 1, 24, -1, 0, 0, 0, 0)):   # other component
        assert s.send(msg) == [], msg.get_type()
    assert v.ap.speed_override == speed0 and v.params.get("WP_RADIUS") != 55.0
    assert v.missions.upload is None
    # broadcast (target 0) is for everyone, as in ArduPilot
    out = s.send(mav.MAVLink_command_long_message(0, 0, 178, 0, 1, 21, -1, 0, 0, 0, 0))
    assert out[0].get_type() == "COMMAND_ACK" and v.ap.speed_override == 21


def test_vehicle_listens_to_any_gcs_unless_sysid_enforce():
    """ArduPilot GCS_MAVLINK::accept_packet: by default any system may
    command it; with SYSID_ENFORCE=1 only SYSID_MYGCS (255) is heard."""
    s = Sim(["multirotor"])
    v = s.v(1)
    stranger = FakeGCS(sysid=77, compid=190)
    cmd = mav.MAVLink_command_long_message(1, 1, 178, 0, 1, 7, -1, 0, 0, 0, 0)
    assert v.handle(stranger.wire(cmd), 0.0)[0].result == 0 and v.ap.speed_override == 7
    v.params.set("SYSID_ENFORCE", 1)
    cmd = mav.MAVLink_command_long_message(1, 1, 178, 0, 1, 9, -1, 0, 0, 0, 0)
    assert v.handle(stranger.wire(cmd), 0.0) == [] and v.ap.speed_override == 7
    assert v.handle(FakeGCS().wire(cmd), 0.0)[0].result == 0 and v.ap.speed_override == 9


# -- addressed to another system: the planner side ---------------------------------
class _Transport:
    name = "test"

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def send(self, data, address) -> None:
        self.sent.append(data)

    def close(self) -> None:
        pass


def _from(sysid: int, compid: int, msg) -> bytes:
    return msg.pack(MAV.MAVLink(None, srcSystem=sysid, srcComponent=compid))


def test_planner_ignores_replies_meant_for_another_gcs():
    """A second GCS (sysid 254) uploading to the same vehicle: the vehicle's
    requests and ACKs to it reach us too (MAVLink routing forwards them), but
    our upload and command do not take them as theirs."""
    async def main():
        from planner.clock import MissionClock
        hub = Hub(MissionClock(1.0))
        link = _Transport()
        addr = ("127.0.0.1", 40000)
        hub._on_datagram(link, _from(1, 1, MAV.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)), addr)
        items = [MissionItem(16, x=i, y=i, z=50.0) for i in range(3)]
        up = MissionUpload(1, 1, items)
        cmd = CommandTransaction(1, 1, MAV.MAV_CMD_DO_CHANGE_SPEED, (1.0, 12.0, -1.0))
        up_task = asyncio.ensure_future(hub.run(up))
        cmd_task = asyncio.ensure_future(hub.run(cmd))
        await asyncio.sleep(0)
        sent_before = len(link.sent)
        for msg in (MAV.MAVLink_mission_request_int_message(254, 190, 0, 0),
                    MAV.MAVLink_mission_ack_message(254, 190, MAV.MAV_MISSION_ACCEPTED, 0),
                    MAV.MAVLink_command_ack_message(MAV.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, 254, 190),
                    MAV.MAVLink_command_ack_message(MAV.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, 255, 1)):
            hub._on_datagram(link, _from(1, 1, msg), addr)
        assert not up.done and not cmd.done and len(link.sent) == sent_before
        assert hub.not_for_us == 4
        # an ACK from another component of the vehicle is not the autopilot's
        hub._on_datagram(link, _from(1, 100, MAV.MAVLink_command_ack_message(
            MAV.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, 255, 190)), addr)
        assert not cmd.done
        # ours (or untargeted, as older autopilots send) is taken
        hub._on_datagram(link, _from(1, 1, MAV.MAVLink_command_ack_message(
            MAV.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, 0, 0)), addr)
        hub._on_datagram(link, _from(1, 1, MAV.MAVLink_mission_request_int_message(255, 190, 0, 0)),
                         addr)
        assert cmd.done and cmd.outcome.ok and len(link.sent) == sent_before + 1
        up_task.cancel()
        await hub.close()
        await asyncio.gather(up_task, cmd_task, return_exceptions=True)
    asyncio.run(main())
