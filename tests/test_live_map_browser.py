"""The live map in a real browser: Debian's chromium, headless, driven by
Playwright, against `python -m sitl` and `python -m planner run --http` as
two processes over real UDP. The page shows the fleet; a click on "kill"
makes the planner send MAV_CMD_INJECT_FAILURE, the vehicle's battery fails,
and the page shows the aircraft DEAD and another one taking its task over.

Playwright rather than Selenium: it drives the browser over its DevTools
protocol with no separate driver binary, and its locators wait for a
condition with a timeout, which is what keeps a test like this steady on a
loaded machine. Its own browser download is never used: Debian's chromium is
(scripts/_bootstrap.sh installs it), with the network features off.

Set MAVCOOP_SCREENSHOT_DIR to keep the page's screenshot (the README's
docs/images/live-map.png comes from here)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import pytest
from pymavlink import mavutil

from planner.mission.xmlio import load_mission

from .support import ROOT, Processes, free_udp_port, need, start_fleet, tolerant_copy

CHROMIUM = os.environ.get("MAVCOOP_CHROMIUM", "/usr/bin/chromium")   # Debian's
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SPEEDUP = 10       # the planner's protocol timeouts are mission seconds: 20x leaves a loaded machine too little
WAIT_MS = 90_000   # generous: the part watched takes ~15 s wall at 10x on an idle machine

sync_api = need("playwright.sync_api")
if not os.access(CHROMIUM, os.X_OK):
    # Under scripts/test (MAVCOOP_STRICT=1) the bootstrap has installed it,
    # unless it said it could not (MAVCOOP_NO_CHROMIUM): anything else is a
    # broken install and must fail, not vanish as a skip.
    cannot = os.environ.get("MAVCOOP_NO_CHROMIUM")
    message = f"{CHROMIUM} is not installed ({cannot or 'scripts/_bootstrap.sh installs it as root'})"
    if os.environ.get("MAVCOOP_STRICT") == "1" and not cannot:
        raise RuntimeError(message)
    pytest.skip(message, allow_module_level=True)


class Planner:
    """`python -m planner run --http 0` with its output read as it comes."""

    def __init__(self, processes: Processes, mission_file: Path, port: int, out: Path) -> None:
        self.proc = processes.start("-m", "planner", "run", str(mission_file), "--connect",
                                    f"udpin:127.0.0.1:{port}", "--speedup", str(SPEEDUP), "--out",
                                    str(out), "--max-duration", "1500", "--http", "0",
                                    stdin=subprocess.DEVNULL)
        self.lines: list[str] = []
        self.url: str | None = None
        self._ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)
            m = re.match(r"live map: (http://\S+)", line)
            if m:
                self.url = m.group(1)
                self._ready.set()
        self._ready.set()

    def wait_url(self, timeout: float = 60) -> str:
        self._ready.wait(timeout)
        assert self.url, "no 'live map: URL' line:\n" + "".join(self.lines)[-3000:]
        return self.url

    @property
    def output(self) -> str:
        return "".join(self.lines)


def _tlog_kill_on_the_wire(tlog: Path, sysid: int) -> tuple[list, list, list]:
    """(INJECT_FAILURE commands to sysid, its ACKs, its failing battery reports)."""
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    commands, acks, failing = [], [], []
    while (m := log.recv_match(type=["COMMAND_LONG", "COMMAND_ACK", "BATTERY_STATUS"])) is not None:
        kind = m.get_type()
        if kind == "COMMAND_LONG" and m.command == mavutil.mavlink.MAV_CMD_INJECT_FAILURE \
                and m.target_system == sysid:
            commands.append(m)
        elif kind == "COMMAND_ACK" and m.get_srcSystem() == sysid \
                and m.command == mavutil.mavlink.MAV_CMD_INJECT_FAILURE:
            acks.append(m)
        elif kind == "BATTERY_STATUS" and m.get_srcSystem() == sysid and commands \
                and m.charge_state >= mavutil.mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL:
            failing.append(m)
    return commands, acks, failing


def test_kill_from_the_page_kills_the_aircraft_and_the_page_shows_the_takeover(processes, tmp_path):
    mission_file = tolerant_copy(ROOT / "missions" / "paper.xml", tmp_path)
    mission = load_mission(mission_file)
    port = free_udp_port()
    start_fleet(processes, mission, port, SPEEDUP)
    planner = Planner(processes, mission_file, port, tmp_path)
    url = planner.wait_url()
    assert url.startswith("http://127.0.0.1:"), url   # loopback unless told otherwise

    with sync_api.sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        browser = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": 1400, "height": 820})
        try:
            page = browser.new_page()
            outside = []   # the page must ask nothing of the internet
            page.on("request", lambda r: None if r.url.startswith(url) else outside.append(r.url))
            page.goto(url)
            expect = sync_api.expect
            rows = page.locator("#aircraft tbody tr")
            expect(rows).to_have_count(3, timeout=WAIT_MS)
            assert sorted(rows.evaluate_all("rs => rs.map(r => r.dataset.aircraft)")) == \
                sorted(a.name for a in mission.aircraft)
            expect(page.locator("svg#map g.aircraft")).to_have_count(3, timeout=WAIT_MS)

            # the planner gives the two tasks out; pick a working aircraft off the page
            working = page.locator("#aircraft tbody tr:has(td.status .WORKING)")
            expect(working).to_have_count(2, timeout=WAIT_MS)
            victim = working.first.get_attribute("data-aircraft")
            task = page.locator(f"#aircraft tr[data-aircraft='{victim}'] td.task").inner_text()
            assert task in {t.name for t in mission.tasks}
            idle = page.locator("#aircraft tbody tr:has(td.status .ALIVE)")
            expect(idle).to_have_count(1, timeout=WAIT_MS)
            backup = idle.first.get_attribute("data-aircraft")

            # kill it once it has flown a lane, so the takeover must resume after it
            task_row = page.locator(f"#tasks tr[data-task='{task}']")
            expect(task_row.locator("td.lanes")).not_to_have_text(re.compile(r"^\s*0/"), timeout=WAIT_MS)
            # the button stays the same element while updates come: rebuilt
            # with its row on each one, a click could fall between two
            # (pressed on one button, released on the next) and was lost
            button = f"button[data-action='kill'][data-aircraft='{victim}']"
            page.eval_on_selector(button, "b => { b.dataset.seen = 'before' }")
            clock = page.locator("#clock").inner_text()
            expect(page.locator("#clock")).not_to_have_text(clock, timeout=WAIT_MS)
            expect(page.locator(button)).to_have_attribute("data-seen", "before")
            page.click(button)
            expect(page.locator("#reply")).to_have_text(f"kill sent to {victim}", timeout=WAIT_MS)
            expect(page.locator(f"#aircraft tr[data-aircraft='{victim}'] td.status")).to_have_text(
                "DEAD", timeout=WAIT_MS)
            expect(page.locator(f"svg#map g.aircraft[data-aircraft='{victim}']")).to_have_attribute(
                "data-status", "DEAD", timeout=WAIT_MS)
            # the takeover: the backup flies the dead aircraft's task, which keeps its lanes flown
            expect(task_row.locator("td.aircraft")).to_have_text(backup, timeout=WAIT_MS)
            expect(task_row.locator("td.flown_by")).to_have_text(f"{victim} → {backup}", timeout=WAIT_MS)
            expect(page.locator(f"#aircraft tr[data-aircraft='{backup}'] td.status")).to_have_text(
                "WORKING", timeout=WAIT_MS)
            expect(page.locator("#events .event.takeover")).to_contain_text(
                re.compile(rf"{backup}\s+{task} from lane [2-9]"), timeout=WAIT_MS)
            # lanes flown show on the map and in the table: wait for one more after the takeover
            lanes = task_row.locator("td.lanes").inner_text()
            done, total = map(int, lanes.split("/"))
            if done < total:
                expect(task_row.locator("td.lanes")).not_to_have_text(lanes, timeout=WAIT_MS)
            shot = tmp_path / "live-map.png"
            page.screenshot(path=str(shot))
            if os.environ.get("MAVCOOP_SCREENSHOT_DIR"):
                keep = Path(os.environ["MAVCOOP_SCREENSHOT_DIR"])
                keep.mkdir(parents=True, exist_ok=True)
                shutil.copy(shot, keep / "live-map.png")
            assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert not outside, f"the page asked for outside resources: {outside}"
        except (AssertionError, sync_api.Error) as exc:
            raise AssertionError(f"{exc}\n--- the planner's output ---\n{planner.output[-4000:]}") from None
        finally:
            browser.close()

    processes.stop_all()   # SIGINT: the planner closes its .tlog (the run's end is test_paper_scenario's)
    out = planner.output
    assert "Traceback" not in out
    # the click went through the console's code path ...
    assert re.search(rf"operator\s+{victim}\s+Kill AC: MAV_CMD_INJECT_FAILURE", out), out[-3000:]
    # ... and over the wire: the command, the vehicle's ACK, its battery failing
    sysid = mission.aircraft_named(victim).sysid
    commands, acks, failing = _tlog_kill_on_the_wire(tmp_path / "paper.tlog", sysid)
    assert commands and commands[0].param1 == mavutil.mavlink.FAILURE_UNIT_SYSTEM_BATTERY
    assert commands[0].param2 == mavutil.mavlink.FAILURE_TYPE_OFF
    assert any(a.result == mavutil.mavlink.MAV_RESULT_ACCEPTED for a in acks), acks
    assert failing, f"sysid {sysid} never reported its battery failing after the kill"
