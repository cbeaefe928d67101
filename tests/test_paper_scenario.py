"""The paper's scenario end to end: `python -m sitl` and `python -m planner`
as two processes talking MAVLink 2 over real UDP sockets on loopback.

The outcome is checked against the planner's run summary, and the separation
and the takeover lane against the telemetry log (.tlog), which holds what the
vehicles themselves reported on the wire."""
from __future__ import annotations

import json
import math
from itertools import combinations

import pytest
from pymavlink import mavutil

from planner.geo import GeoOrigin
from planner.mission.xmlio import load_mission

from .support import ROOT, Processes, free_udp_port

SPEEDUP = 20
KILL_AT = 170


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    mission = load_mission(ROOT / "missions" / "paper.xml")
    port = free_udp_port()
    h = mission.home
    procs = Processes()
    try:
        procs.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}",
                    *[x for a in sorted(mission.aircraft, key=lambda a: a.sysid)
                      for x in ("--vehicle", a.type.value)],
                    "--speedup", str(SPEEDUP), "--gcs", f"udp:127.0.0.1:{port}",
                    "--api-port-base", "0")
        planner = procs.start("-m", "planner", "run", "missions/paper.xml",
                              "--connect", f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP),
                              "--event", f"{KILL_AT}:kill:red", "--out", str(out),
                              "--max-duration", "1500")
        stdout, _ = planner.communicate(timeout=300)
    finally:
        procs.stop_all()
    summary = json.loads((out / "paper-run.json").read_text()) if (out / "paper-run.json").exists() else None
    return mission, planner.returncode, stdout, summary, out


def test_planner_finishes_with_both_tasks_done(paper_run):
    mission, rc, stdout, summary, out = paper_run
    assert rc == 0, stdout[-3000:]
    assert "Traceback" not in stdout
    assert {n: t["status"] for n, t in summary["tasks"].items()} == {"S1-S2": "DONE", "S2-S3": "DONE"}
    assert summary["aircraft"]["red"]["status"] == "DEAD"
    assert "battery" in summary["aircraft"]["red"]["death_reason"].lower()
    assert (out / "paper.tlog").stat().st_size > 0
    assert (out / "paper-map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_red_and_yellow_get_the_tasks_blue_waits_then_takes_over_red_task(paper_run):
    _, rc, stdout, summary, _ = paper_run
    tasks = summary["tasks"]
    first = {t["flown_by"][0] for t in tasks.values()}
    assert first == {"red", "yellow"}
    red_task = next(n for n, t in tasks.items() if t["flown_by"][0] == "red")
    assert tasks[red_task]["flown_by"] == ["red", "blue"]
    events = summary["timeline"]
    kinds = [(e["kind"], e["subject"]) for e in events]
    assert ("takeover", "blue") in kinds
    # blue was circling its standby point (ALIVE) before red's kill and WORKING after
    blue_alive = [e["time"] for e in events if e["subject"] == "blue" and "-> ALIVE" in e["text"]]
    blue_working = [e["time"] for e in events if e["subject"] == "blue" and "-> WORKING" in e["text"]]
    red_dead = [e["time"] for e in events if e["subject"] == "red" and "-> DEAD" in e["text"]]
    assert blue_alive and red_dead and blue_working
    assert blue_alive[0] < red_dead[0] <= blue_working[0]


def _tlog_tracks(path, origin: GeoOrigin):
    """Per sysid: list of (time, x, y, alt, airborne) from GLOBAL_POSITION_INT."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    tracks: dict[int, list] = {}
    landed: dict[int, int] = {}
    reached: dict[int, list[int]] = {}
    while True:
        m = log.recv_match(type=["GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE", "MISSION_ITEM_REACHED",
                                 "MISSION_ITEM_INT"])
        if m is None:
            break
        src = m.get_srcSystem()
        if m.get_type() == "EXTENDED_SYS_STATE":
            landed[src] = m.landed_state
        elif m.get_type() == "MISSION_ITEM_REACHED":
            reached.setdefault(src, []).append(m.seq)
        elif m.get_type() == "GLOBAL_POSITION_INT":
            x, y = origin.to_local(m.lat / 1e7, m.lon / 1e7)
            air = landed.get(src) in (2, 3, 4) or m.relative_alt > 3000
            tracks.setdefault(src, []).append((m._timestamp, x, y, m.relative_alt / 1000, air))
    return tracks


def test_no_two_airborne_aircraft_within_10m_vertically_and_50m_horizontally(paper_run):
    mission, _, _, _, out = paper_run
    origin = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    tracks = _tlog_tracks(out / "paper.tlog", origin)
    assert set(tracks) == {1, 2, 3}
    step = 0.25 * SPEEDUP / SPEEDUP   # sample every 0.25 s of log time
    t0 = max(tr[0][0] for tr in tracks.values())
    t1 = min(tr[-1][0] for tr in tracks.values())
    idx = {s: 0 for s in tracks}
    worst = math.inf
    t = t0
    checked = 0
    while t < t1:
        now = {}
        for s, tr in tracks.items():
            while idx[s] + 1 < len(tr) and tr[idx[s] + 1][0] <= t:
                idx[s] += 1
            now[s] = tr[idx[s]]
        for a, b in combinations(sorted(now), 2):
            pa, pb = now[a], now[b]
            if not (pa[4] and pb[4]):
                continue
            horiz = math.hypot(pa[1] - pb[1], pa[2] - pb[2])
            vert = abs(pa[3] - pb[3])
            checked += 1
            if horiz < 50:
                worst = min(worst, vert)
            assert not (horiz < 50 and vert < 10), (
                f"sysid {a} and {b} at t={t - t0:.1f}s: {horiz:.1f} m apart, {vert:.1f} m vertically")
        t += step
    assert checked > 1000


def test_phase_table_and_timeline_printed(paper_run):
    _, _, stdout, summary, _ = paper_run
    for phase in ("initialisation", "starting", "executing", "updating"):
        assert phase in stdout
        assert summary["phases"][phase]["count"] >= 1
    assert "Kill AC" in stdout


def test_the_report_lines_the_tlog_up_with_the_timeline(paper_run):
    """unix_start + mission time is the tlog's stamp (what scripts/bench
    reads replanning latency from): the first vehicle heard in the tlog is
    heard at the timeline's first connect, give or take a control cycle."""
    from pymavlink import mavutil
    _, _, _, summary, out = paper_run
    first_connect = next(e for e in summary["timeline"] if e["kind"] == "connect")
    sysid = int(first_connect["text"].split()[1])
    log = mavutil.mavlink_connection(str(out / "paper.tlog"), dialect="ardupilotmega")
    while True:
        m = log.recv_match(type="HEARTBEAT")
        assert m is not None, "no heartbeat in the tlog"
        if m.get_srcSystem() == sysid:
            break
    assert abs((m._timestamp - summary["unix_start"]) - first_connect["time"]) < 1.0
    assert summary["speedup"] == SPEEDUP
    assert summary["link"]["received"] > 1000 and summary["link"]["sent"] > 10

def _missions_and_progress(path):
    """From the log alone: each vehicle's accepted missions (in order) and the
    items it reported reached while flying each one."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    staging: dict[int, dict[int, object]] = {}
    missions: dict[int, list[dict]] = {}
    while True:
        m = log.recv_match(type=["MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK",
                                 "MISSION_ITEM_REACHED"])
        if m is None:
            break
        src, kind = m.get_srcSystem(), m.get_type()
        if src == 255 and kind == "MISSION_COUNT":
            staging[m.target_system] = {}
        elif src == 255 and kind == "MISSION_ITEM_INT" and m.target_system in staging:
            staging[m.target_system][m.seq] = m
        elif kind == "MISSION_ACK" and src != 255 and m.type == 0 and src in staging:
            missions.setdefault(src, []).append({"items": staging.pop(src), "reached": []})
        elif kind == "MISSION_ITEM_REACHED" and src in missions:
            missions[src][-1]["reached"].append(m.seq)
    return missions


def test_blue_resumes_at_the_first_lane_red_had_not_finished_as_seen_on_the_wire(paper_run):
    _, _, _, _, out = paper_run
    missions = _missions_and_progress(out / "paper.tlog")
    red_survey = missions[1][-1]     # red's last mission: its survey, then it died
    blue_survey = missions[3][1]     # blue's takeover mission (after its standby one; a later
                                     # one flies the rest at the task's level once red is down)
    items = red_survey["items"]
    loiter = min(s for s, it in items.items() if it.command == 17)   # NAV_LOITER_UNLIM
    lane_ends = [s for s in range(2, loiter, 2)]
    flown = sum(1 for s in set(red_survey["reached"]) if s in lane_ends)
    assert 0 < flown < len(lane_ends), "red must die in the middle of its task"
    resume = items[2 * flown + 1]                # start of the first lane red had not finished
    first = blue_survey["items"][1]              # blue's first item after home
    assert (first.x, first.y) == (resume.x, resume.y)
    # blue's mission holds exactly the lanes red had left
    blue_loiter = min(s for s, it in blue_survey["items"].items() if it.command == 17)
    assert (blue_loiter - 1) // 2 == len(lane_ends) - flown


def test_tcas_one_climbs_one_descends_over_mavlink_then_both_return(paper_run):
    """Yellow's climb-out crosses red's standby circle (the paper's Figure 5):
    the log must show complementary DO_CHANGE_ALTITUDE commands, accepted,
    obeyed in the reported altitudes, and a return to the planned altitude."""
    _, _, _, summary, out = paper_run
    log = mavutil.mavlink_connection(str(out / "paper.tlog"), dialect="ardupilotmega")
    commands: list[tuple[float, int, float]] = []
    acks: dict[int, list[int]] = {}
    vspeed: dict[int, list[tuple[float, float]]] = {}
    while True:
        m = log.recv_match(type=["COMMAND_LONG", "COMMAND_ACK", "GLOBAL_POSITION_INT"])
        if m is None:
            break
        if m.get_type() == "COMMAND_LONG" and m.command == 186 and m.get_srcSystem() == 255:
            commands.append((m._timestamp, m.target_system, m.param1))
        elif m.get_type() == "COMMAND_ACK" and m.command == 186:
            acks.setdefault(m.get_srcSystem(), []).append(m.result)
        elif m.get_type() == "GLOBAL_POSITION_INT":
            # vertical speed, up positive (GLOBAL_POSITION_INT.vz is NED, cm/s)
            vspeed.setdefault(m.get_srcSystem(), []).append((m._timestamp, -m.vz / 100))
    planned = 80.0
    up = [c for c in commands if c[2] > planned + 1]
    down = [c for c in commands if c[2] < planned - 1]
    assert up and down, f"no complementary advisories in {commands}"
    t_up, climber, _ = up[0]
    pair = [c for c in down if c[1] != climber and abs(c[0] - t_up) < 1.0]
    assert pair, "the climb and the descent were not issued together to two aircraft"
    t_down, descender, _ = pair[0]
    assert all(r == 0 for s in (climber, descender) for r in acks.get(s, [None]))
    for sysid, t0, sign in ((climber, t_up, +1), (descender, t_down, -1)):
        back = [c for c in commands if c[1] == sysid and c[0] > t0 and abs(c[2] - planned) < 0.5]
        assert back, f"sysid {sysid} was never sent back to {planned} m"
        # obeyed: during the advisory the vehicle reports climbing (or descending)
        during = [vz for t, vz in vspeed[sysid] if t0 <= t <= back[0][0] + 2.0]
        assert during and max(sign * vz for vz in during) > 0.5, (
            f"sysid {sysid} never reported {'climbing' if sign > 0 else 'descending'}: {during}")
    assert any(e["kind"] == "tcas" for e in summary["timeline"])


def test_replay_of_the_paper_log_gives_its_allocations_death_takeover_and_advisories(paper_run):
    """`planner replay` reads the run's .tlog alone: the key events and the
    TCAS advisories are those the live run reported, and the report files
    (map, altitude plot with the advisories, timeline, phases) are there."""
    from planner.report.replay import read_log
    from planner.runtime.timeline import Event

    _, _, _, summary, out = paper_run
    log = read_log(out / "paper.tlog")
    live = [Event(e["time"], e["kind"], e["subject"], e["text"]) for e in summary["timeline"]]
    key = {"allocate", "takeover", "tcas", "operator"}
    replayed = [e for e in log.events if e.kind in key or (e.kind == "status" and "DEAD" in e.text)]
    assert replayed == [e for e in live if e.kind in key or (e.kind == "status" and "DEAD" in e.text)]
    assert {e.kind for e in replayed} >= {"allocate", "takeover", "tcas", "status"}
    assert [(a[0], a[1], a[2]) for a in log.advisories] == [
        (a["time"], a["aircraft"], a["sense"]) for a in summary["advisories"]]
    assert {a["sense"] for a in summary["advisories"]} == {-1, 1}
    assert set(log.deaths()) == {"red"}
    for name in ("paper-map.png", "paper-altitude.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    md = (out / "paper-timeline.md").read_text()
    assert "WORKING -> DEAD" in md and "### blue" in md
    assert "updating" in (out / "paper-phases.txt").read_text()
def test_tcas_keeps_its_period_while_the_planner_allocates_and_uploads(paper_run):
    """The TCAS cycles sit on a fixed grid of mission time: over the whole run
    their mean period is the file's, and around the allocation and the
    takeover (plans computed, missions uploaded, modes set) no cycle is
    lost."""
    mission, _, _, summary, _ = paper_run
    tcas = summary["tcas"]
    period = mission.tcas.period
    cycles = tcas["cycle_times"]
    assert len(cycles) > 100
    assert abs(tcas["mean_period"] - period) < 0.02 * period
    busy = [e["time"] for e in summary["timeline"] if e["kind"] in ("allocate", "takeover", "start", "launch")
             and cycles[0] + 3.0 <= e["time"] <= cycles[-1] - 3.0]
    assert len(busy) >= 4
    for t in busy:
        near = [c for c in cycles if t - 3.0 <= c <= t + 3.0]
        gaps = [b - a for a, b in zip(near, near[1:])]
        assert len(near) >= 6.0 / period - 3, (t, near)
        assert max(gaps) < 3 * period, (t, gaps)
    # every advisory command was acknowledged; the vehicles heard the COLLISION
    # reports and the ADS-B relay (what they did with it: test_tcas_encounters)
    assert tcas["commands"] >= 4 and tcas["accepted"] == tcas["commands"] and tcas["failed"] == 0
    assert tcas["collision_sent"] >= 2 and tcas["adsb_sent"] > 100


def test_blue_flies_over_red_coming_down_then_back_at_the_tasks_level_once_red_has_landed(paper_run):
    """Red's battery failsafe brings it down under its task: blue takes the
    task over 2 x ALIM above it, and, once red is on the ground, flies the
    rest at the file's 80 m (the wire's missions, and blue's reported
    altitude on its last lane)."""
    mission, _, _, summary, out = paper_run
    missions = _missions_and_progress(out / "paper.tlog")

    def lane_altitudes(m: dict) -> list[float]:
        loiter = min(s for s, it in m["items"].items() if it.command == 17)   # NAV_LOITER_UNLIM
        return [it.z for s, it in sorted(m["items"].items()) if 0 < s < loiter]

    levels = [lane_altitudes(m) for m in missions[3][1:]]
    assert len(levels) == 2, levels                   # the takeover, then the way back down
    # 2 x ALIM over red where it was then (just under 80 m, coming down): well above the task's level
    assert min(levels[0]) > 80.0 + mission.tcas.alim
    assert levels[1] and set(levels[1]) == {80.0}
    texts = [e["text"] for e in summary["timeline"] if e["subject"] == "blue" and e["kind"] == "airspace"]
    assert any("nothing in its way" in t for t in texts), texts
    done = [e["time"] for e in summary["timeline"] if e["subject"] == "S1-S2" and "-> DONE" in e["text"]]
    assert done
    end = summary["unix_start"] + done[0]
    origin = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    last_lane = [alt for t, _, _, alt, _ in _tlog_tracks(out / "paper.tlog", origin)[3] if end - 20 <= t <= end]
    assert last_lane and abs(sum(last_lane) / len(last_lane) - 80.0) < 5.0, last_lane[-5:]
