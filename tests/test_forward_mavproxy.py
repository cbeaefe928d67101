"""`planner run --forward udp:127.0.0.1:PORT`: a real MAVProxy listening on
PORT watches the fleet the planner flies (three vehicles' heartbeats), and
what it asks goes to the vehicle it addresses: its parameter request and
`wp list` go to sysid 3 and come back with that vehicle's mission, which
is the one the planner uploaded (read from the planner's .tlog).

The planner runs on a pseudo-terminal here, as an operator would start it,
so its live status table (rich) is checked on the same run."""
from __future__ import annotations

import os
import pty
import re
import threading
import time

import pytest
from pymavlink import mavutil

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, need, start_fleet, tolerant_copy

pexpect = need("pexpect")
need("MAVProxy")
from .test_interop_mavproxy import LINE, MAVPROXY, MODULES, stop  # noqa: E402

SPEEDUP = 5    # MAVProxy reads the fleet's telemetry at 5x its rate in one Python thread
WATCHED = 3    # MAVProxy's --target-system: blue in missions/paper.xml


class Screen:
    """A child's pseudo-terminal, drained by a thread so the child never blocks."""

    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        self._chunks: list[bytes] = []
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        while True:
            try:
                data = os.read(self.master, 65536)
            except OSError:
                return
            if not data:
                return
            self._chunks.append(data)

    @property
    def text(self) -> str:
        return re.sub(r"\x1b\[[0-9;?]*[a-zA-Z]", "", b"".join(self._chunks).decode("utf-8", "replace"))

    def wait_for(self, pattern: str, timeout: float) -> re.Match:
        end = time.time() + timeout
        while time.time() < end:
            m = re.search(pattern, self.text)
            if m:
                return m
            time.sleep(0.1)
        raise AssertionError(f"no {pattern!r} on the planner's terminal:\n{self.text[-3000:]}")


def _uploaded(tlog, sysid: int) -> list:
    """The last complete mission the planner sent vehicle `sysid`."""
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    count, items, last = None, {}, []
    while (m := log.recv_match(type=["MISSION_COUNT", "MISSION_ITEM_INT"])) is not None:
        if m.get_srcSystem() != 255 or m.get_srcComponent() != 190 or m.target_system != sysid:
            continue   # only the planner's own (MAVProxy's relayed frames are in the log too)
        if m.get_type() == "MISSION_COUNT":
            count, items = m.count, {}
        else:
            items[m.seq] = m
            if count is not None and len(items) == count:
                last = [items[i] for i in range(count)]
    return last


def test_mavproxy_watches_and_asks_the_fleet_through_forward(processes, tmp_path):
    # the paper's scenario with finer lanes: the run lasts until the test stops it
    mission_file = tolerant_copy(ROOT / "missions" / "paper.xml", tmp_path)
    text = mission_file.read_text()
    assert text.count('spacing="80"') == 2
    mission_file.write_text(text.replace('spacing="80"', 'spacing="40"'))
    mission = load_mission(mission_file)
    port, watch = free_udp_port(), free_udp_port()
    env = dict(os.environ, PATH=f"{os.path.dirname(os.sys.executable)}:{os.environ.get('PATH', '')}")
    mp = pexpect.spawn(os.sys.executable, [MAVPROXY, f"--master=udpin:127.0.0.1:{watch}",
                                           "--source-system", "255", "--target-system", str(WATCHED),
                                           "--nowait", f"--state-basedir={tmp_path}",
                                           f"--default-modules={MODULES}"],
                       cwd=str(tmp_path), env=env, encoding="utf-8", timeout=60)
    screen = Screen()
    try:
        start_fleet(processes, mission, port, SPEEDUP)
        processes.start("-m", "planner", "run", str(mission_file), "--connect",
                                  f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP), "--out",
                                  str(tmp_path), "--forward", f"udp:127.0.0.1:{watch}",
                                  stdin=screen.slave, stdout=screen.slave, stderr=screen.slave)
        seen = set()
        while seen != {1, 2, 3}:
            mp.expect(r"Detected vehicle (\d+):1 on link 0")
            seen.add(int(mp.match.group(1)))
        # blue circles its standby point until the end: its mission stays put
        screen.wait_for(r"status\s+blue\s+UNSTARTED -> ALIVE", 180)
        n = int(screen.wait_for(r"launch\s+blue\s+mission of (\d+) items accepted", 1).group(1))
        for attempt in range(4):   # under load a datagram may drop: ask again, as an operator would
            mp.sendline("wp list")
            if mp.expect([r"Requesting (\d+) waypoints", pexpect.TIMEOUT], timeout=15) == 0:
                break
        else:
            raise AssertionError("wp list: no MISSION_COUNT from sysid 3 in 4 tries")
        assert int(mp.match.group(1)) == n
        mp.expect(r"Saved (\d+) waypoints to")
        rows = LINE.findall(mp.before.replace("\r", ""))
        assert len(rows) == n, mp.before

        # the live table on the planner's terminal: every aircraft, in a rich table
        table = screen.wait_for(r"aircraft\s*[│┃]\s*sysid\s*[│┃]\s*status", 60)
        assert table and all(re.search(rf"{name}\s*│\s*{sysid}\s*│", screen.text)
                             for name, sysid in (("red", 1), ("yellow", 2), ("blue", 3))), screen.text[-3000:]
        assert re.search(r"launch\s+blue\s+mission of", screen.text)   # the timeline too
    except pexpect.TIMEOUT:
        raise AssertionError(f"MAVProxy timed out; the planner's terminal:\n{screen.text[-4000:]}") from None
    finally:
        stop(mp)
        processes.stop_all()
        os.close(screen.slave)

    uploaded = _uploaded(tmp_path / "paper.tlog", WATCHED)
    assert len(uploaded) == n
    for sent, row in zip(uploaded[1:], rows[1:]):   # seq 0 is the vehicle's home
        cmd, frame, lat, lon, alt = row[:5]
        assert (int(cmd), int(frame)) == (sent.command, sent.frame), row
        assert round(float(lat) * 1e7) == pytest.approx(sent.x, abs=1), row
        assert round(float(lon) * 1e7) == pytest.approx(sent.y, abs=1), row
        assert float(alt) == pytest.approx(sent.z, abs=0.01), row
    # MAVProxy's requests went to the vehicle it addressed, by target sysid
    log = mavutil.mavlink_connection(str(tmp_path / "paper.tlog"), dialect="ardupilotmega")
    relayed = []
    while (m := log.recv_match(type=["MISSION_REQUEST_LIST", "PARAM_REQUEST_LIST"])) is not None:
        if m.get_srcComponent() != 190:
            relayed.append((m.get_type(), m.target_system))
    assert ("MISSION_REQUEST_LIST", WATCHED) in relayed and ("PARAM_REQUEST_LIST", WATCHED) in relayed
