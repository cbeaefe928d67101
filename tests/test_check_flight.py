"""`python -m planner check --flight` against the built-in SITL: ArduPlane,
ArduCopter, PX4 fixed wing and PX4 multirotor, four SITL processes and four
checkers at once over real UDP, each with `--only flight`
(the read-only checks are the subject of test_check.py)."""
from __future__ import annotations

from planner.check.flight import CHECKS as FLIGHT, refusal

from .check_support import finish, start_check, start_sitl, statuses

SPEEDUP = 20
VEHICLES = ["plane", "copter", "plane:px4", "copter:px4"]
FAMILIES = ["ArduPlane", "ArduCopter", "PX4", "PX4"]


def test_every_presentation_flies_the_flight_checks(processes, tmp_path):
    runs = []
    for i, vehicle in enumerate(VEHICLES):       # one SITL each: every checker hears only its vehicle
        _, port = start_sitl(processes, SPEEDUP, "--vehicle", vehicle)
        json_file = tmp_path / f"{i}.json"
        runs.append((start_check(processes, port, SPEEDUP, json_file, "--flight", "--only", "flight"), json_file))
    results = [finish(proc, json_file, timeout=240) for proc, json_file in runs]
    for i, (rc, out, err, report) in enumerate(results):
        assert rc == 0, f"{VEHICLES[i]}:\n{out}{err}"
        got = statuses(report)
        want = [c.name for c in FLIGHT]
        assert list(got) == want
        assert set(got.values()) == {"PASS"}, {n: s for n, s in got.items() if s != "PASS"}
        assert FAMILIES[i] in report["vehicle"]
        summary = {c["name"]: c["summary"] for c in report["checks"]}
        assert "armed" in summary["flight.arm"] and "ON_GROUND" in summary["flight.land"]
        assert "disarmed" in summary["flight.disarm"]


def test_flight_is_refused_unless_a_simulator_on_the_ground():
    assert refusal(None, True, "", override=False).startswith("the vehicle does not say it is a simulator")
    assert "not disarmed on the ground" in refusal("SIM_SPEEDUP", False, "armed", override=False)
    assert refusal("SIM_SPEEDUP", True, "", override=False) is None
    assert refusal(None, False, "armed", override=True) is None


def test_flight_on_an_armed_vehicle_is_refused_before_anything_changes(processes, tmp_path):
    from planner.link.command_client import CommandTransaction
    from planner.link.mission_client import MissionDownload
    from planner.link.wire import AUTOPILOT_COMPID, MAV

    from .check_support import transfer
    _, port = start_sitl(processes, SPEEDUP, "--vehicle", "copter")
    assert transfer(port, SPEEDUP, CommandTransaction(1, AUTOPILOT_COMPID, MAV.MAV_CMD_COMPONENT_ARM_DISARM, (1,))).ok
    rc, out, err, report = finish(start_check(processes, port, SPEEDUP, tmp_path / "r.json", "--flight"),
                                  tmp_path / "r.json", timeout=60)
    assert rc == 2 and "refusing --flight: the vehicle is not disarmed on the ground" in err, out + err
    assert report == {} and "Traceback" not in err
    back = transfer(port, SPEEDUP, MissionDownload(1, AUTOPILOT_COMPID))
    assert back.ok and len(back.items) == 1          # home only: no flight mission was uploaded
    # read-only on an armed vehicle: what would change it is skipped, the rest still checked
    rc, out, err, report = finish(start_check(processes, port, SPEEDUP, tmp_path / "r2.json", "--only",
                                              "params,mission"), tmp_path / "r2.json", timeout=60)
    got = statuses(report)
    assert rc == 0 and got["params.list"] == "PASS" and got["mission.download"] == "PASS", out + err
    skipped = {c["name"]: c["summary"] for c in report["checks"] if c["status"] == "SKIP"}
    assert skipped["params.set"] == "the vehicle is armed: not changing its parameters"
    assert skipped["mission.upload"] == "the vehicle is armed: not changing its mission"
    assert "FAIL" not in got.values() and report["restored"] == []
