"""The live map's feed and server without vehicles: a real MissionController
fed MAVLink messages as the hub would deliver them, and the server spoken
to over real loopback sockets (HTTP and websocket)."""
from __future__ import annotations

import asyncio
import json

import pytest
from websockets.asyncio.client import connect

from planner.clock import MissionClock
from planner.link.hub import Hub
from planner.link.wire import MAV
from planner.mission.model import AircraftStatus
from planner.mission.xmlio import load_mission
from planner.runtime.controller import MissionController
from planner.runtime.timeline import Timeline
from planner.web.feed import LiveFeed
from planner.web.server import LiveMapServer

from .support import ROOT


def _controller() -> MissionController:
    mission = load_mission(ROOT / "missions" / "paper.xml")
    clock = MissionClock(speedup=1000.0)   # 0.5 mission s between track points = 0.5 ms
    return MissionController(mission, Hub(clock), clock, Timeline())


def _from_vehicle(sysid: int, msg):
    """`msg` as the hub hands it on: packed by vehicle `sysid`, then parsed."""
    sender = MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)
    parsed = MAV.MAVLink(None).parse_buffer(msg.pack(sender))
    assert parsed and len(parsed) == 1
    return parsed[0]


def _position(c: MissionController, sysid: int, x: float, y: float, alt: float):
    lat, lon = c.origin.to_int(x, y)
    msg = MAV.MAVLink_global_position_int_message(0, lat, lon, int((185 + alt) * 1000), int(alt * 1000),
                                                  1500, 0, 0, 0)   # vx: 15 m/s north
    c.telemetry.on_message(_from_vehicle(sysid, msg))


def _wait_mission_time(c: MissionController, seconds: float) -> None:
    end = c.now() + seconds
    while c.now() < end:
        pass


def test_snapshot_carries_the_mission_and_no_nan():
    c = _controller()
    snap = LiveFeed(c).snapshot()
    text = json.dumps(snap, allow_nan=False)   # the browser's JSON.parse rejects NaN
    assert json.loads(text)["type"] == "snapshot"
    assert [a["name"] for a in snap["mission"]["aircraft"]] == ["red", "yellow", "blue"]
    assert [a["color"] for a in snap["mission"]["aircraft"]] == ["red", "yellow", "blue"]
    zones = {z["task"]: z["polygon"] for z in snap["mission"]["zones"]}
    assert zones["S1-S2"] == [[-320, 400], [0, 400], [0, 800], [-320, 800]]   # S1, S2 corners
    assert all(a["x"] is None and a["status"] == "UNSTARTED" for a in snap["aircraft"])
    assert {t["name"]: (t["lanes_done"], t["lanes_total"]) for t in snap["tasks"]} == {
        "S1-S2": (0, 0), "S2-S3": (0, 0)}


def test_deltas_carry_only_new_track_points_and_events():
    c = _controller()
    feed = LiveFeed(c)
    assert feed.delta() is not None          # the first one: the state as it is
    assert feed.delta() is None              # nothing changed since
    _position(c, 1, 120.0, -40.0, 60.0)
    d = feed.delta()
    red = next(a for a in d["aircraft"] if a["name"] == "red")
    assert (red["x"], red["y"], red["alt"]) == pytest.approx((120.0, -40.0, 60.0), abs=0.2)
    assert red["heading"] == pytest.approx(0.0, abs=1)   # vx 15 m/s north
    assert d["tracks"] == {"red": [pytest.approx([120.0, -40.0, 60.0], abs=0.2)]}
    _wait_mission_time(c, 0.6)
    _position(c, 1, 130.0, -30.0, 61.0)
    d = feed.delta()
    assert list(d["tracks"]) == ["red"] and len(d["tracks"]["red"]) == 1   # only the new point
    assert d["tracks"]["red"][0][:2] == pytest.approx([130.0, -30.0], abs=0.2)
    # a page joining now gets both points, and the next delta continues after them
    assert len(feed.snapshot()["tracks"]["red"]) == 2
    c.state.set_aircraft(c.now(), c.state.aircraft["blue"], AircraftStatus.DEAD, "test")
    d = feed.delta()
    assert next(a for a in d["aircraft"] if a["name"] == "blue")["status"] == "DEAD"
    assert [e["text"] for e in d["events"]] == ["UNSTARTED -> DEAD: test"]
    assert d["tracks"] == {}


def test_page_requests_go_to_the_console_code_path():
    c = _controller()
    feed = LiveFeed(c)
    assert feed.operator({"action": "kill", "aircraft": "nobody"})["text"] == "no aircraft named 'nobody'"
    assert feed.operator({"action": "kill", "aircraft": "red"})["text"] == \
        "red (sysid 1) is not connected yet"
    bad = feed.operator({"action": "explode", "aircraft": "red"})
    assert not bad["ok"] and "kill, revive, land" in bad["text"]
    assert not c.timeline.events   # nothing was done


def test_server_serves_the_page_and_the_websocket():
    async def scenario():
        c = _controller()
        server = await LiveMapServer(LiveFeed(c), "127.0.0.1", 0).start()
        try:
            assert server.port > 0
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")
            page = await asyncio.wait_for(reader.read(), 10)
            writer.close()
            head, _, body = page.partition(b"\r\n\r\n")
            assert head.startswith(b"HTTP/1.1 200") and b"text/html" in head
            assert b"new WebSocket" in body and b"<script src" not in body   # all inline, no CDN
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            writer.write(b"GET /nothing HTTP/1.1\r\nHost: x\r\n\r\n")
            assert (await asyncio.wait_for(reader.read(), 10)).startswith(b"HTTP/1.1 404")
            writer.close()

            async with connect(f"ws://127.0.0.1:{server.port}/ws") as ws:
                snap = json.loads(await asyncio.wait_for(ws.recv(), 10))
                assert snap["type"] == "snapshot" and snap["mission"]["name"] == "paper"
                await ws.send(json.dumps({"type": "operator", "action": "land", "aircraft": "zz"}))
                reply = json.loads(await asyncio.wait_for(ws.recv(), 10))
                assert reply == {"type": "reply", "ok": True, "text": "no aircraft named 'zz'"}
                c.state.set_aircraft(c.now(), c.state.aircraft["yellow"], AircraftStatus.ALIVE, "test")
                while True:   # pushed without asking
                    msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                    if msg["type"] == "delta" and any(
                            a["name"] == "yellow" and a["status"] == "ALIVE" for a in msg["aircraft"]):
                        break
        finally:
            await server.close()

    asyncio.run(scenario())


def test_port_in_use_is_a_clear_error():
    async def scenario():
        c = _controller()
        first = await LiveMapServer(LiveFeed(c), "127.0.0.1", 0).start()
        try:
            with pytest.raises(Exception, match=rf"--http 127.0.0.1:{first.port}: "):
                await LiveMapServer(LiveFeed(c), "127.0.0.1", first.port).start()
        finally:
            await first.close()

    asyncio.run(scenario())
