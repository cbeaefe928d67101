"""End to end: `python -m planner check` against the built-in SITL, both
presentations, as separate processes over real UDP: every read-only check
passes, the vehicle keeps its own mission (also when the checker is stopped
by SIGTERM or Ctrl-C mid-run), and bad arguments exit 2."""
from __future__ import annotations

import signal
import subprocess

import pytest

from planner.check.runner import READ_ONLY
from planner.cli import main
from planner.link.mission_client import MissionDownload, MissionUpload
from planner.link.wire import AUTOPILOT_COMPID, MAV

from .check_support import finish, start_check, start_sitl, statuses, transfer, wp
from .support import free_udp_port

SPEEDUP = 10
HOME = (43.5645, 1.4790)
# the vehicle's own mission and rally point, which the checker must leave as they are
OWN = [wp(HOME[0], HOME[1], 0.0), wp(HOME[0] + 0.002, HOME[1], 55.0), wp(HOME[0] + 0.002, HOME[1] + 0.003, 60.0),
       wp(HOME[0], HOME[1] + 0.003, 65.0, command=MAV.MAV_CMD_NAV_LOITER_UNLIM)]
OWN_RALLY = [wp(HOME[0] - 0.001, HOME[1] + 0.001, 70.0, command=MAV.MAV_CMD_NAV_RALLY_POINT)]


def _own(px4: bool):
    return OWN[1:] if px4 else OWN          # PX4: seq 0 is the first real item, no home


def _give_own_mission(port: int, px4: bool, sysid: int = 1) -> None:
    assert transfer(port, SPEEDUP, MissionUpload(sysid, AUTOPILOT_COMPID, _own(px4)), sysid).ok
    rally = [type(OWN_RALLY[0])(**{**OWN_RALLY[0].__dict__, "frame": MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT})]
    assert transfer(port, SPEEDUP, MissionUpload(sysid, AUTOPILOT_COMPID, rally, MAV.MAV_MISSION_TYPE_RALLY),
                    sysid).ok


def _assert_own_mission_kept(port: int, px4: bool, sysid: int = 1) -> None:
    back = transfer(port, SPEEDUP, MissionDownload(sysid, AUTOPILOT_COMPID), sysid)
    assert back.ok, back.detail
    want = _own(px4)
    got = list(back.items)
    assert len(got) == len(want)
    start = 0 if px4 else 1                  # ArduPilot: seq 0 is the vehicle's home
    assert [(i.command, i.x, i.y, i.z) for i in got[start:]] == [(i.command, i.x, i.y, i.z) for i in want[start:]]
    rally = transfer(port, SPEEDUP, MissionDownload(sysid, AUTOPILOT_COMPID, MAV.MAV_MISSION_TYPE_RALLY), sysid)
    assert rally.ok and [(i.x, i.y, i.z) for i in rally.items] == [(i.x, i.y, i.z) for i in OWN_RALLY]


# the PX4 one is the second of two vehicles on one link: the checker talks to --sysid 2 only
@pytest.mark.parametrize("vehicles, sysid", [(["plane"], 1), (["plane", "copter:px4"], 2)])
def test_builtin_sitl_passes_every_read_only_check(processes, tmp_path, vehicles, sysid):
    px4 = vehicles[sysid - 1].endswith(":px4")
    _, port = start_sitl(processes, SPEEDUP, *[a for v in vehicles for a in ("--vehicle", v)])
    _give_own_mission(port, px4, sysid)
    if sysid != 1:
        _give_own_mission(port, False, 1)
    checker = start_check(processes, port, SPEEDUP, tmp_path / "r.json", "--sysid", str(sysid))
    rc, out, err, report = finish(checker, tmp_path / "r.json")
    assert rc == 0, out + err
    got = statuses(report)
    assert list(got) == [c.name for c in READ_ONLY]          # read-only by default: no flight checks
    assert set(got.values()) == {"PASS"}, {n: s for n, s in got.items() if s != "PASS"}
    assert report["ok"] and not report["interrupted"] and report["sysid"] == sysid
    assert ("PX4" if px4 else "ArduPlane") in report["vehicle"]
    assert "0 failed, 0 skipped" in out and "restored: mission" in out
    _assert_own_mission_kept(port, px4, sysid)
    if sysid != 1:
        _assert_own_mission_kept(port, False, 1)             # the other vehicle was not touched


@pytest.mark.parametrize("vehicle, sig", [("plane", signal.SIGTERM), ("copter:px4", signal.SIGINT)])
def test_interrupted_check_restores_the_vehicle(processes, tmp_path, vehicle, sig):
    px4 = vehicle.endswith(":px4")
    _, port = start_sitl(processes, SPEEDUP, "--vehicle", vehicle)
    _give_own_mission(port, px4)
    checker = start_check(processes, port, SPEEDUP, tmp_path / "r.json", "--only", "mission,capability")
    for line in checker.stderr:                 # progress lines: the test mission is on the vehicle now
        if "mission.readback" in line:
            break
    else:
        pytest.fail("the checker never reached mission.readback")
    checker.send_signal(sig)
    rc, out, err, report = finish(checker, tmp_path / "r.json", timeout=60)
    assert rc == 130, out + err
    assert report["interrupted"] and not report["ok"]
    assert any(r.startswith("mission") for r in report["restored"]), report["restored"]
    assert not any(r.startswith("NOT RESTORED") for r in report["restored"])
    assert "interrupted" in out
    _assert_own_mission_kept(port, px4)


@pytest.mark.parametrize("args, message", [
    ([], "the following arguments are required: URL"),
    (["bogus:1"], "connection 'bogus:1': unsupported"),
    (["udpin:127.0.0.1:14550", "--sysid", "0"], "not a vehicle sysid"),
    (["udpin:127.0.0.1:14550", "--only", "nonsense"], "unknown check or group"),
    (["udpin:127.0.0.1:14550", "--i-know-this-flies"], "only makes sense with --flight"),
    (["udpin:127.0.0.1:{port}", "--timeout", "0.3"], "no HEARTBEAT from sysid 1"),
])
def test_bad_arguments_exit_2_with_a_clear_message(capsys, args, message):
    args = [a.format(port=free_udp_port()) for a in args]
    assert main(["check", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bad_arguments_from_the_shell_show_no_traceback(processes):
    proc = processes.start("-m", "planner", "check", f"udpin:127.0.0.1:{free_udp_port()}", "--timeout", "0.2",
                           stderr=subprocess.PIPE)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "no HEARTBEAT" in err and "Traceback" not in err + out
