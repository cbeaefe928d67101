"""The soak's invariant checks catch what they are meant to catch (pure, on
made-up runs), and a short soak of real scenarios passes them all."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

from .support import ROOT

_spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts" / "soak.py")
soak = importlib.util.module_from_spec(_spec)
sys.modules["soak"] = soak      # dataclasses look their module up there
_spec.loader.exec_module(soak)


def _ev(t, kind, subject, text):
    return {"time": t, "kind": kind, "subject": subject, "text": text}


def test_a_task_held_by_two_aircraft_is_caught():
    ok = [_ev(1, "allocate", "red", "zone: red takes zone"),
          _ev(5, "task", "zone", "ALLOCATED -> FAILED: red died"),
          _ev(5, "task", "zone", "FAILED -> UNALLOCATED: removed"),
          _ev(6, "takeover", "blue", "zone from lane 2 of 4 (after red): ...")]
    assert soak.holder_violations(ok) == []
    bad = ok[:1] + [_ev(3, "allocate", "blue", "zone: first of its plan")]
    (v,) = soak.holder_violations(bad)
    assert "zone given to blue while red holds it" in v


def test_a_task_left_undone_with_an_able_aircraft_alive_is_caught():
    mission = soak.load_mission(ROOT / "missions" / "two-planes.xml")
    summary = {"tasks": {"zone": {"status": "UNALLOCATED"}},
               "aircraft": {"near": {"status": "DEAD"}, "far": {"status": "ALIVE"}}}
    (v,) = soak.unfinished_violations(mission, summary)
    assert "far could do it" in v
    summary["aircraft"]["far"]["status"] = "DEAD"
    assert soak.unfinished_violations(mission, summary) == []


def test_loss_of_separation_is_caught_only_when_both_are_close_and_up():
    t = [i * 0.25 for i in range(200)]
    a = [(ti, 15.0 * ti - 300, 0.0, 60.0) for ti in t]          # eastbound
    b = [(ti + 0.05, 0.0, 15.0 * ti - 300, 62.0) for ti in t]   # northbound, 2 m above: they cross
    (v,) = soak.separation_violations({1: a, 2: b})
    assert v.startswith("sysids 1/2")
    high = [(ti, x, y, 80.0) for ti, x, y, _ in b]               # 20 m above: separated
    assert soak.separation_violations({1: a, 2: high}) == []
    summary = {"aircraft": {"red": {"sysid": 1}, "blue": {"sysid": 2}},
               "timeline": [_ev(5, "status", "red", "UNSTARTED -> ALIVE: circling SB1"),
                            _ev(8, "status", "blue", "UNSTARTED -> ALIVE: circling SB2"),
                            _ev(12, "status", "blue", "ALIVE -> DEAD: landed by the operator")]}
    (v,) = soak.separation_violations({1: a, 2: b}, lambda s, t: soak.status_at(summary, s, t))
    assert "red ALIVE (circling SB1); blue DEAD (landed by the operator)" in v   # DEAD but flying: traffic
    assert soak.status_at(summary, 2, 6) == "blue UNSTARTED"
    low = [(ti, x, y, 3.0) for ti, x, y, _ in a]                 # both near the ground
    low_b = [(ti, x, y, 4.0) for ti, x, y, _ in b]
    assert soak.separation_violations({1: low, 2: low_b}) == []


def test_only_the_faults_a_run_went_through_are_counted():
    timeline = [_ev(90, "operator", "red", "Kill AC: MAV_CMD_INJECT_FAILURE (battery off) sent"),
                _ev(95, "revive", "red", "healthy again: back to SB1"),
                _ev(99, "status", "blue", "WORKING -> DEAD: no heartbeat (nor any message) for 5.2 s"),
                _ev(120, "operator", "blue", "land: landing sequence commanded"),
                _ev(120, "status", "blue", "ALIVE -> DEAD: landed by the operator")]
    assert soak.executed_events(timeline) == {"kills": 1, "revivals": 1, "landings": 1, "link_losses": 1}
    assert soak.executed_events([]) == {"kills": 0, "revivals": 0, "landings": 0, "link_losses": 0}


def test_upload_verdicts_count_mixed_and_wrong_missions():
    ups = [{"sysid": 1, "crc": 10, "result": "success", "detail": "accepted"},
           {"sysid": 1, "crc": 20, "result": "timeout", "detail": "no answer waiting for item 3"}]
    good = soak.upload_verdicts(ups, {1: 1}, {1: 1}, {1: [1, 10, 10]}, {1: 10})
    assert (good["succeeded"], good["failed_cleanly"], good["wrong"]) == (1, 1, 0)
    mixed = soak.upload_verdicts(ups, {1: 1}, {1: 1}, {1: [1, 10, 99]}, {1: 10})
    assert mixed["wrong"] == 1 and "never sent" in mixed["why_wrong"][0]
    claimed = soak.upload_verdicts(ups, {1: 1}, {1: 1}, {1: [1]}, {1: 20})
    assert claimed["wrong"] == 1                    # holds the upload that "failed"
    honest = [dict(ups[1], detail="no final ACK ..., and the mission could not be read back (...)")]
    ok = soak.upload_verdicts(ups[:1] + honest, {1: 1}, {1: 1}, {1: [1]}, {1: 20})
    assert ok["wrong"] == 0


def test_a_restored_previous_mission_is_not_counted_wrong():
    """The controller records a restore (planner/runtime/controller.py
    _after_failed_upload) as a successful upload of the previous plan after
    the failure: a vehicle holding that plan at the end is right, one left
    mixed by a failed restore is wrong."""
    ups = [{"sysid": 1, "crc": 10, "result": "success", "detail": "accepted"},
           {"sysid": 1, "crc": 20, "result": "rejected",
            "detail": "vehicle answered ... after item 6 ...; previous mission restored (read back)"},
           {"sysid": 1, "crc": 10, "result": "success", "detail": "restore: accepted"}]
    ok = soak.upload_verdicts(ups, {1: 1}, {1: 1}, {1: [1, 10]}, {1: 10})
    assert (ok["succeeded"], ok["failed_cleanly"], ok["wrong"]) == (2, 1, 0)
    failed = [ups[0], dict(ups[1], detail="...; restore failed: ..."),
              {"sysid": 1, "crc": 10, "result": "timeout", "detail": "no answer ..."}]
    assert soak.upload_verdicts(failed, {1: 1}, {1: 1}, {1: [1, 10]}, {1: 77})["wrong"] == 1


def test_memory_growth_ignores_start_up_and_counts_a_leak():
    flat = [9_000, 40_000] + [90_000 + (i % 3) * 100 for i in range(30)] + [120_000]
    assert soak.memory_growth_kb(flat) < 1_000
    leak = [9_000, 40_000] + [90_000 + i * 4_000 for i in range(30)] + [200_000]
    assert soak.memory_growth_kb(leak) > soak.MEMORY_GROWTH_KB


def test_generated_scenarios_are_valid_and_seeded(tmp_path):
    for seed in range(12):
        sc = soak.generate(seed)
        assert sc.xml == soak.generate(seed).xml
        f = tmp_path / f"s{seed}.xml"
        f.write_text(sc.xml)
        mission = soak.load_mission(f)
        assert len(mission.aircraft) == len(sc.vehicles)
        assert all(any(mission.can_do(a, t) for a in mission.aircraft) for t in mission.tasks)


def test_a_failed_scenario_can_be_flown_again_by_its_seed():
    assert soak.scenario_seeds(1, 3, None) == [100000, 100001, 100002]
    assert soak.scenario_seeds(1, 200, "100013,100168") == [100013, 100168]
    assert soak.generate(soak.scenario_seeds(1, 200, "100013")[0]).xml == soak.generate(100013).xml
    proc = subprocess.run([sys.executable, "scripts/soak.py", "--only", "100013,x"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--only '100013,x': scenario seeds are integers" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_short_soak_passes_every_invariant(tmp_path):
    out = tmp_path / "soak.json"
    proc = subprocess.run([sys.executable, "scripts/soak.py", "--scenarios", "3", "--quick",
                           "--speedup", "15", "--seed", "3", "--json", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    report = json.loads(out.read_text())
    text = proc.stdout
    assert proc.returncode == 0, text[-3000:] + proc.stderr[-2000:]
    assert "scenarios run: 3" in text
    assert report["uploads"]["attempted"] > 0 and report["uploads"]["wrong"] == 0
    assert report["uploads"]["succeeded"] + report["uploads"]["failed_cleanly"] \
        + report["uploads"]["unverified"] == report["uploads"]["attempted"]
    assert report["violations"] == 0
    # --quick leaves the fuzz, bad-file and forged-command figures to their own tests
    assert any(x.startswith("fuzz, bad files, forged commands: not run with --quick")
               for x in report["summary"])


def test_the_soak_reports_the_robustness_figures_from_their_own_runs():
    """What the full soak prints for fuzzing, bad files and signing comes
    from tests/robustness.py's real runs (one cheap fuzz round here)."""
    sys.path[:0] = [str(ROOT / "scripts")]
    try:
        import soak
        from tests import robustness
        real = (robustness.fuzz_figures, robustness.bad_file_figures, robustness.signing_figures)
        robustness.fuzz_figures = lambda seed, n: real[0](seed, 200)
        robustness.bad_file_figures = lambda: real[1](sorted((ROOT / "tests/data/broken").glob("*.xml"))[:3])
        robustness.signing_figures = lambda n: real[2](3)
        try:
            lines = dict(soak.other_figures(1))
        finally:
            robustness.fuzz_figures, robustness.bad_file_figures, robustness.signing_figures = real
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    assert lines["fuzz inputs tried / crashes"] == "200 / 0"
    assert lines["bad files tried / tracebacks"].startswith("3 / 0")
    assert lines["unsigned or replayed commands sent / accepted"].startswith("12 / 0 (signed: 3 of 3 obeyed")


def test_a_reading_that_spans_an_upload_is_not_taken_for_a_mission():
    """The long soak once counted a PX4 copter as holding a mission never
    sent: the read-back had the old mission's count (2) and the new one's
    items (an upload committed between its requests). The read-back now
    reads twice and takes a mission only when both readings agree. Here a
    fake vehicle on a real UDP socket swaps its mission after the first
    COUNT it answers, as that upload did."""
    import socket
    import threading
    import time

    from pymavlink.dialects.v20 import ardupilotmega as mav

    def wp(lat):
        return soak.MissionItem(16, 6, x=lat, y=12700000, z=30.0)

    old, new = [wp(434600000), wp(434610000)], [wp(434620000), wp(434630000), wp(434640000)]
    held = {"mission": old, "counts": 0}
    rb = soak.Readback()
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.settimeout(0.1)
    enc, dec, stop = mav.MAVLink(None, srcSystem=1, srcComponent=1), mav.MAVLink(None), threading.Event()

    def serve():
        while not stop.is_set():
            vehicle.sendto(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(enc), ("127.0.0.1", rb.port))
            try:
                data, addr = vehicle.recvfrom(65535)
            except socket.timeout:
                continue
            for m in dec.parse_buffer(data) or []:
                items = held["mission"]
                if m.get_type() == "MISSION_REQUEST_LIST":
                    reply = mav.MAVLink_mission_count_message(254, 190, len(items), 0)
                    held["counts"] += 1
                    if held["counts"] == 1:
                        held["mission"] = new          # the upload commits right after this COUNT
                elif m.get_type() == "MISSION_REQUEST_INT":
                    reply = items[m.seq].to_message(254, 190, m.seq)
                else:
                    continue
                vehicle.sendto(reply.pack(enc), addr)

    server = threading.Thread(target=serve, daemon=True)
    server.start()
    try:
        end = time.monotonic() + 30
        while 1 not in rb.addr and time.monotonic() < end:
            rb.pump(0.1)
        mixed = rb._download(1)                     # one reading alone takes the mix for a mission ...
        assert mixed is not None and len(mixed) == 2 and mixed[0] == new[0]
        assert soak.mission_crc(mixed) not in (soak.mission_crc(old), soak.mission_crc(new))
        held.update(mission=old, counts=0)
        assert rb.mission(1) is None                # ... two that disagree are no snapshot
        got = rb.mission(1)                         # the vehicle holds one mission again: read
        assert got is not None and soak.mission_crc(got) == soak.mission_crc(new)
    finally:
        stop.set()
        server.join(5)
        vehicle.close()
        rb.close()
