"""A real run (two processes, UDP): its .tlog holds both directions and is
read by mavutil and mavlogdump.py; `planner replay LOG` tells the same
timeline from the log alone and redraws the same report files; every
uploaded mission is written as .plan and .waypoints."""
from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from matplotlib import image as mpimg  # noqa: E402
from pymavlink import mavutil, mavwp  # noqa: E402

from planner.cli import main  # noqa: E402
from planner.mission.xmlio import load_mission  # noqa: E402
from planner.report.replay import read_log  # noqa: E402
from planner.runtime.timeline import Event  # noqa: E402

from .support import ROOT, Processes, free_udp_port, run_planner, start_fleet  # noqa: E402

SPEEDUP = 20
MISSION = "missions/two-planes.xml"
VEHICLE_MESSAGES = {"MISSION_REQUEST_INT", "MISSION_ACK", "COMMAND_ACK", "HEARTBEAT", "GLOBAL_POSITION_INT"}
PLANNER_MESSAGES = {"MISSION_COUNT", "MISSION_ITEM_INT", "COMMAND_LONG"}


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    out = tmp_path_factory.mktemp("live")
    mission = load_mission(ROOT / MISSION)
    port = free_udp_port()
    procs = Processes()
    try:
        start_fleet(procs, mission, port, SPEEDUP)
        rc, stdout, summary = run_planner(procs, MISSION, port, SPEEDUP, out, "--event", "90:kill:near")
    finally:
        procs.stop_all()
    assert rc == 0, stdout[-3000:]
    return mission, out, summary, out / "two-planes.tlog"


@functools.lru_cache(maxsize=4)
def _records(tlog: Path):
    """(unix time, message) for every record, as mavutil reads the file."""
    conn = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    out = []
    while (msg := conn.recv_msg()) is not None:
        if msg.get_type() != "BAD_DATA":
            out.append((msg._timestamp, msg))
    conn.close()
    return out


def test_tlog_holds_both_directions_of_every_vehicle_link(live):
    mission, _, _, tlog = live
    recs = _records(tlog)
    times = [t for t, _ in recs]
    assert times == sorted(times)
    for spec in mission.aircraft:
        sent = Counter(m.get_type() for _, m in recs
                       if m.get_srcSystem() == 255 and getattr(m, "target_system", None) == spec.sysid)
        heard = Counter(m.get_type() for _, m in recs if m.get_srcSystem() == spec.sysid)
        assert PLANNER_MESSAGES <= set(sent), (spec.name, sent)
        assert VEHICLE_MESSAGES <= set(heard), (spec.name, heard)
        # every item the vehicle asked for was sent (and logged) by the planner
        assert sent["MISSION_ITEM_INT"] >= heard["MISSION_REQUEST_INT"] > 0


def test_mavlogdump_reads_the_tlog(live):
    _, _, _, tlog = live
    r = subprocess.run([sys.executable, str(Path(sys.executable).parent / "mavlogdump.py"),
                        "--types", "MISSION_ITEM_INT,MISSION_ACK,GLOBAL_POSITION_INT", "--format", "json",
                        str(tlog)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    kinds = Counter(row["meta"]["type"] for row in rows)
    assert kinds["GLOBAL_POSITION_INT"] > 100 and kinds["MISSION_ACK"] > 0
    items = [row["data"] for row in rows if row["meta"]["type"] == "MISSION_ITEM_INT"]
    assert {i["target_system"] for i in items} == {1, 2}          # the planner's side, to both
    acks = [row["data"] for row in rows if row["meta"]["type"] == "MISSION_ACK"]
    assert {a["target_system"] for a in acks} == {255}            # the vehicles' side, to the planner


def test_replay_tells_the_live_timeline(live, tmp_path):
    _, out, summary, tlog = live
    r = subprocess.run([sys.executable, "-m", "planner", "replay", str(tlog), "--out", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    live_events = [Event(e["time"], e["kind"], e["subject"], e["text"]) for e in summary["timeline"]]
    for e in live_events:
        assert str(e) in r.stdout
    log = read_log(tlog)
    assert log.events == live_events
    key = [e for e in live_events if e.kind in ("allocate", "takeover", "tcas")
           or (e.kind == "status" and "DEAD" in e.text)]
    assert {e.kind for e in key} >= {"allocate", "takeover", "status"}
    assert [e for e in log.events if e in key] == key
    assert log.end is not None and log.end["finished"] == summary["finished"]
    assert log.end["aircraft"] == {n: a["status"] for n, a in summary["aircraft"].items()}
    assert log.phases == summary["phases"]
    # tracks come from the vehicles' own reports; near died where it last reported
    assert min(len(t) for t in log.tracks.values()) > 100
    dead_at = next(e.time for e in live_events if e.subject == "near" and "-> DEAD" in e.text)
    x, y, alt = log.deaths()["near"]
    last = [p for p in log.tracks["near"] if p[0] <= dead_at][-1]
    assert (x, y, alt) == last[1:] and alt > 30


def _pixels(path: Path) -> np.ndarray:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return mpimg.imread(path)[..., :3]


def _has_colour(img: np.ndarray, rgb: tuple[int, int, int], at_least: int = 200) -> bool:
    want = np.array(rgb) / 255
    return int((np.abs(img - want).max(axis=2) < 0.02).sum()) >= at_least


def test_report_files_hold_what_they_should(live):
    mission, out, summary, _ = live
    for name in ("map", "altitude"):
        img = _pixels(out / f"two-planes-{name}.png")
        assert img.shape[0] > 400 and img.shape[1] > 900
        packed = (img * 255).astype(np.uint32) @ np.array([1 << 16, 1 << 8, 1], dtype=np.uint32)
        assert len(np.unique(packed)) > 50
        assert _has_colour(img, (0, 128, 0)) and _has_colour(img, (128, 0, 128))   # green near, purple far
    gantt = _pixels(out / "two-planes-statuses.png")
    for colour in ((0xfd, 0x8d, 0x3c), (0x74, 0xc4, 0x76), (0x25, 0x25, 0x25)):   # WORKING, ALIVE/DONE, DEAD
        assert _has_colour(gantt, colour, at_least=2000), colour
    md = (out / "two-planes-timeline.md").read_text()
    for e in summary["timeline"]:
        if e["kind"] in ("status", "task"):
            change, _, why = e["text"].partition(": ")
            assert f"| {e['time']:.1f} | {change} | {why} |" in md
    for a in mission.aircraft:
        assert f"### {a.name}" in md
    phases = (out / "two-planes-phases.txt").read_text().splitlines()
    for name, s in summary["phases"].items():
        row = next(r for r in phases if r.startswith(name))
        assert int(row.split()[1]) == s["count"]


def test_replay_redraws_the_same_files(live, tmp_path):
    _, out, _, tlog = live
    assert main(["replay", str(tlog), "--out", str(tmp_path)]) == 0
    for suffix in ("timeline.md", "phases.txt"):
        assert (tmp_path / f"two-planes-{suffix}").read_text() == (out / f"two-planes-{suffix}").read_text()
    for suffix in ("map.png", "altitude.png", "statuses.png"):
        assert np.array_equal(_pixels(tmp_path / f"two-planes-{suffix}"), _pixels(out / f"two-planes-{suffix}"))


def _uploads(tlog: Path, sysid: int) -> list[list]:
    """Each mission upload to `sysid`, as the items sent (last copy of each seq)."""
    uploads, current = [], None
    for _, m in _records(tlog):
        if m.get_srcSystem() != 255 or getattr(m, "target_system", None) != sysid:
            continue
        if m.get_type() == "MISSION_COUNT" and m.mission_type == 0:
            current = [None] * m.count
            uploads.append(current)
        elif m.get_type() == "MISSION_ITEM_INT" and current is not None and m.mission_type == 0:
            current[m.seq] = m
    return uploads


def test_every_upload_is_written_as_plan_and_waypoints(live):
    mission, out, _, tlog = live
    for spec in mission.aircraft:
        uploads = _uploads(tlog, spec.sysid)
        history = sorted((out / "missions").glob(f"{spec.name}-*.waypoints"))
        assert len(history) == len(uploads) >= 2
        last = uploads[-1]
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(out / f"{spec.name}.waypoints")) == len(last)
        for seq in range(1, len(last)):
            wp, sent = loader.wp(seq), last[seq]
            assert (wp.command, round(wp.x * 1e7), round(wp.y * 1e7)) == (sent.command, sent.x, sent.y)
            assert wp.z == pytest.approx(sent.z, abs=1e-3)
        plan = json.loads((out / f"{spec.name}.plan").read_text())
        flat = []
        for item in plan["mission"]["items"]:
            flat += item["TransectStyleComplexItem"]["Items"] if item["type"] == "ComplexItem" else [item]
        assert [(i["command"], round(i["params"][4] * 1e7), round(i["params"][5] * 1e7)) for i in flat] == [
            (s.command, s.x, s.y) for s in last[1:]]
        assert plan["mission"]["plannedHomePosition"] == [mission.home.lat, mission.home.lon, mission.home.alt]
    # both aircraft flew the zone last: their last mission carries it as a survey
    for name in ("near", "far"):
        plan = json.loads((out / f"{name}.plan").read_text())
        assert any(i["type"] == "ComplexItem" and i["complexItemType"] == "survey"
                   for i in plan["mission"]["items"])


def test_status_spans_follow_the_transitions():
    from planner.report.gantt import status_spans
    events = [Event(10, "status", "a", "UNSTARTED -> ALIVE: circling SB1"),
              Event(12, "status", "b", "UNSTARTED -> ALIVE: circling SB2"),
              Event(20, "status", "a", "ALIVE -> WORKING: task z"),
              Event(20, "allocate", "a", "z: cost 3"),
              Event(35, "status", "a", "WORKING -> DEAD: battery FAILED")]
    assert status_spans(events, "status", "a", "UNSTARTED", 50) == [
        (0.0, 10, "UNSTARTED", ""), (10, 20, "ALIVE", "circling SB1"),
        (20, 35, "WORKING", "task z"), (35, 50, "DEAD", "battery FAILED")]


def _strip_journal(src: Path, dst: Path) -> None:
    with dst.open("wb") as f:
        for t, m in _records(src):
            if m.get_type() != "TUNNEL":
                f.write(struct.pack(">Q", int(t * 1e6)) + m.get_msgbuf())


def test_replay_of_other_logs(live, tmp_path):
    _, _, summary, tlog = live

    def replay(*args):
        """The command line in-process (an escaping exception fails the test)."""
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), contextlib.chdir(ROOT):
            rc = main(["replay", *args, "--out", str(tmp_path)])
        return subprocess.CompletedProcess(args, rc, out.getvalue(), err.getvalue())

    r = replay(str(tmp_path / "missing.tlog"))
    assert r.returncode == 2 and "no such log file" in r.stderr and "Traceback" not in r.stderr
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"not a log at all\n" * 50)
    r = replay(str(junk))
    assert r.returncode == 2 and "no MAVLink packets" in r.stderr and "Traceback" not in r.stderr
    bare = tmp_path / "bare.tlog"          # a tlog as another GCS would write it: no journal
    _strip_journal(tlog, bare)
    r = replay(str(bare))
    assert r.returncode == 2 and "give --mission FILE" in r.stderr and "Traceback" not in r.stderr
    r = replay(str(bare), "--mission", MISSION)
    assert r.returncode == 0, r.stderr
    assert _has_colour(_pixels(tmp_path / "bare-map.png"), (0, 128, 0))


def test_a_mavlink1_frame_in_the_log_loses_nothing(live, tmp_path):
    """The socket fuzz's run: a forged MAVLink 1 frame right after the
    journal's first record, and the replay found no mission in the log."""
    _, _, summary, tlog = live
    data = tlog.read_bytes()
    first = 8 + data[9] + 12                       # the journal's first record (a MAVLink 2 TUNNEL)
    v1 = data[:8] + bytes.fromhex("fe0200febe2e0100c074")
    odd = tmp_path / "with-v1.tlog"
    odd.write_bytes(data[:first] + v1 + data[first:])
    log, plain = read_log(odd), read_log(tlog)
    assert log.mission.name == plain.mission.name and log.events == plain.events
    assert log.records == plain.records + 1
