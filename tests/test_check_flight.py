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
