"""The checker against deliberately faulty vehicles (`python -m sitl
--protocol-fault NAME`, test-only): each fault is reported as its own named
FAIL with evidence, and nothing else fails (checks built on the failed one
are skipped, saying so). All five vehicles and checkers run at once."""
from __future__ import annotations

import pytest

from .check_support import finish, start_check, start_sitl, statuses

SPEEDUP = 10
# fault -> (the vehicle it is tried on, the check that must fail); both presentations are covered
FAULTS = {
    "skip-item-request": ("copter:px4", "mission.upload"),
    "wrong-seq": ("plane", "mission.readback"),
    "wrong-ack-result": ("copter:px4", "command.unknown"),
    "missing-capability": ("plane", "capability.MISSION_RALLY"),
    "lying-param-count": ("copter:px4", "params.list"),
}


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    from .support import Processes
    procs = Processes()
    try:
        running = {}
        for fault, (vehicle, _) in FAULTS.items():
            _, port = start_sitl(procs, SPEEDUP, "--vehicle", vehicle, "--protocol-fault", fault)
            json_file = tmp_path_factory.mktemp(fault) / "r.json"
            running[fault] = (start_check(procs, port, SPEEDUP, json_file), json_file)
        yield {fault: finish(proc, json_file) for fault, (proc, json_file) in running.items()}
    finally:
        procs.stop_all()


@pytest.mark.parametrize("fault", list(FAULTS))
def test_each_fault_is_its_own_named_fail_with_evidence(reports, fault):
    rc, out, err, report = reports[fault]
    expected = FAULTS[fault][1]
    got = statuses(report)
    assert rc == 1, out + err
    assert [n for n, s in got.items() if s == "FAIL"] == [expected], out
    failed = next(c for c in report["checks"] if c["name"] == expected)
    wire = [e for e in failed["evidence"] if " <- " in e or " -> " in e]
    assert wire, failed                       # what was sent and what came back, with times
    assert all(e.startswith("t=") for e in wire)
    for c in report["checks"]:
        if c["status"] == "SKIP":             # only what the failure made impossible to check
            assert c["summary"].startswith("needs "), c
    assert f"{expected}" in out and "FAIL" in out
    assert not any(r.startswith("NOT RESTORED") for r in report["restored"])

