"""MAVProxy as the router between a planner and SITL processes elsewhere, as
the README's "Fleets on several hosts" shows it: MAVProxy reaches two
listening vehicles with `udpout` masters (as it would on another host), is
sent to by a third on a `udpin` master, and serves the planner over one TCP
link. Every vehicle must answer its own command through it."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from planner.mission.xmlio import load_mission

from .support import ROOT, free_udp_port, free_udp_ports, need, start_fleet

pexpect = need("pexpect")
need("MAVProxy")
from .test_interop_mavproxy import MAVPROXY  # noqa: E402
from .test_multi_sitl import PROBES, SPEEDUP, probe_routes  # noqa: E402
from .test_planner_via_mavproxy import free_tcp_port  # noqa: E402


def test_mavproxy_routes_commands_to_listening_and_sending_sitl_processes(processes, tmp_path):
    assert MAVPROXY is not None, "mavproxy.py not installed (scripts/test installs it)"
    mission = load_mission(ROOT / "missions" / "paper.xml")
    listen, sent_to, tcp = free_udp_ports(2), free_udp_port(), free_tcp_port()
    start_fleet(processes, mission, None, SPEEDUP, "--listen-port-base", str(listen), sysids=range(1, 3))
    start_fleet(processes, mission, sent_to, SPEEDUP, sysids=range(3, 4))
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
    mp = pexpect.spawn(sys.executable, [MAVPROXY, f"--master=udpout:127.0.0.1:{listen}",
                                        f"--master=udpout:127.0.0.1:{listen + 1}",
                                        f"--master=udpin:127.0.0.1:{sent_to}",
                                        f"--out=tcpin:127.0.0.1:{tcp}", "--source-system", "254",
                                        "--nowait", f"--state-basedir={tmp_path}", "--default-modules=link"],
                       cwd=str(tmp_path), env=env, encoding="utf-8", timeout=60)
    try:
        mp.expect("Detected vehicle")
        [link], routes, answered = probe_routes([f"tcp:127.0.0.1:{tcp}"], [1, 2, 3], any_target=False)
    finally:
        if mp.isalive():
            mp.terminate(force=True)
        mp.close()
    assert all(routes[s].transport is link for s in (1, 2, 3))   # one TCP link carries the fleet
    assert answered == {(s, PROBES[s]) for s in (1, 2, 3)}
