"""The planner behind a MAVLink router: vehicles -> MAVProxy (one UDP master
per vehicle) -> TCP -> `planner run --connect tcp:...`. MAVProxy forwards the
planner's messages to the master that holds each target sysid, so the fleet
is flown over one TCP connection, as through a real ground router."""
from __future__ import annotations

import json
import os
import socket
import sys
from pathlib import Path


from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_ports, need

pexpect = need("pexpect")
need("MAVProxy")
from .test_interop_mavproxy import MAVPROXY  # noqa: E402

# MAVProxy relays every message in Python: at 20x a 0.4 s stall of it on a
# loaded machine is 7.5 s of mission time, an upload's timeout, and the
# suite saw launches fail 4 times ("no answer waiting for the request after
# item 1") in 4 of about 30 runs here, old code and new alike. A user runs
# it at 1x.
SPEEDUP = 10


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_planes_flown_through_mavproxy_over_tcp(processes, tmp_path):
    mission = load_mission(ROOT / "missions" / "two-planes.xml")
    api = free_udp_ports(2)   # the vehicles' API links
    tcp = free_tcp_port()
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    mp = pexpect.spawn(sys.executable, [MAVPROXY, f"--master=udpin:127.0.0.1:{api}",
                                        f"--master=udpin:127.0.0.1:{api + 1}",
                                        f"--out=tcpin:127.0.0.1:{tcp}", "--source-system", "254",
                                        "--nowait", f"--state-basedir={tmp_path}",
                                        "--default-modules=link"],
                       cwd=str(tmp_path), env=env, encoding="utf-8", timeout=30)
    try:
        h = mission.home
        processes.start("-m", "sitl", "--home", f"{h.lat},{h.lon},{h.alt}", "--fixedwing", "2",
                        "--speedup", str(SPEEDUP), "--gcs", "none", "--api-port-base", str(api))
        mp.expect("Detected vehicle")
        planner = processes.start("-m", "planner", "run", "missions/two-planes.xml",
                                  "--connect", f"tcp:127.0.0.1:{tcp}", "--speedup", str(SPEEDUP),
                                  "--event", "75:kill:near", "--out", str(tmp_path),
                                  "--max-duration", "900")
        out, _ = planner.communicate(timeout=240)
    finally:
        if mp.isalive():
            mp.terminate(force=True)
        mp.close()
    assert planner.returncode == 0, out[-3000:]
    summary = json.loads((tmp_path / "two-planes-run.json").read_text())
    assert summary["tasks"]["zone"]["status"] == "DONE"
    assert summary["tasks"]["zone"]["flown_by"] == ["near", "far"]
