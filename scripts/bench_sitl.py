"""Benchmark of the built-in SITL (`python -m sitl`), run as a real subprocess.

One UDP socket on 127.0.0.1 receives the GCS link of every vehicle (as a GCS
would), commands the vehicles into the air (plane: TAKEOFF mode + arm; copter:
GUIDED + arm + takeoff) and counts what arrives. From the outside it measures:

  * sim time vs wall clock (time_boot_ms of GLOBAL_POSITION_INT / ATTITUDE /
    SYSTEM_TIME), i.e. the speedup the fleet really holds;
  * message rates per vehicle (HEARTBEAT 1 Hz, GLOBAL_POSITION_INT 4 Hz, in sim
    time), datagrams/s, lost datagrams (MAVLink seq gaps);
  * CPU of the SITL process (/proc/PID/stat utime+stime over the window) and
    its RSS (/proc/PID/status VmRSS).

It searches (a) the largest fleet one process (one core: the SITL is one
asyncio thread) holds at 1x, (b) the highest speedup one vehicle holds, and
(c) memory per vehicle = (RSS(N) - RSS(1)) / (N - 1). Prints a table and the
machine, writes JSON (default out/bench_sitl.json). Every loop is bounded in
count and time; all traffic stays on loopback.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import select
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HEARTBEAT, SYSTEM_TIME, ATTITUDE, GLOBAL_POSITION_INT = 0, 2, 30, 33
NOMINAL_HZ = {HEARTBEAT: 1.0, GLOBAL_POSITION_INT: 4.0}     # sim-time rates the SITL defaults to
HOLD_SPEEDUP = 0.98    # achieved / requested speedup that counts as "held"
HOLD_RATE = 0.90       # measured / nominal rate that counts as "held"
MAX_VEHICLES = 254     # sysids 1..254
MAX_LAG = 0.25         # wall s the sim may trail its clock at the end of the window (the SITL's own
                       # overload guard lets sim time slip beyond max(5 s sim, 0.25 s wall))
MAX_POINT_WALL = 60.0  # hard cap on one measurement, whatever the arguments


# ---------------------------------------------------------------------- machine
def machine() -> dict:
    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import numpy
        npv = numpy.__version__
    except ImportError:
        npv = None
    try:
        import pymavlink
        pmv = getattr(pymavlink, "__version__", None)
        if pmv is None:
            from importlib.metadata import version
            pmv = version("pymavlink")
    except Exception:
        pmv = None
    return {"cpu": model, "cores": os.cpu_count(), "cores_usable": len(os.sched_getaffinity(0)),
            "python": platform.python_version(), "numpy": npv, "pymavlink": pmv,
            "platform": platform.platform(), "loadavg_at_start": list(os.getloadavg())}


# ---------------------------------------------------------------------- /proc
_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    s = Path(f"/proc/{pid}/stat").read_text()
    f = s[s.rindex(")") + 2:].split()          # fields from 3 on; utime = 14, stime = 15
    return (int(f[11]) + int(f[12])) / _TCK


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


# ---------------------------------------------------------------------- wire
def split_frames(data: bytes):
    """(sysid, compid, msgid, seq, payload) for each MAVLink 1/2 frame in a datagram.
    No CRC check: loopback, and the SITL packs with pymavlink."""
    i, n = 0, len(data)
    while i + 8 <= n:
        magic = data[i]
        if magic == 0xFD:
            plen, incompat, seq, sysid, compid = data[i + 1], data[i + 2], data[i + 4], data[i + 5], data[i + 6]
            msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            yield sysid, compid, msgid, seq, data[i + 10:i + 10 + plen]
            i += 12 + plen + (13 if incompat & 1 else 0)
        elif magic == 0xFE:
            plen, seq, sysid, compid, msgid = data[i + 1], data[i + 2], data[i + 3], data[i + 4], data[i + 5]
            yield sysid, compid, msgid, seq, data[i + 6:i + 6 + plen]
            i += 8 + plen
        else:
            return


def boot_ms(msgid: int, payload: bytes) -> int | None:
    """time_boot_ms of the messages that carry it (MAVLink 2 truncates trailing zeros)."""
    if msgid in (GLOBAL_POSITION_INT, ATTITUDE):
        return struct.unpack_from("<I", payload.ljust(4, b"\0"))[0]
    if msgid == SYSTEM_TIME:
        return struct.unpack_from("<I", payload.ljust(12, b"\0"), 8)[0]
    return None


def fly_commands(sysid: int, kind: str) -> list[bytes]:
    """What a GCS sends to get one vehicle airborne and circling."""
    from pymavlink.dialects.v20 import ardupilotmega as mav
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    out = []
    if kind == "fixedwing":
        msgs = [mav.MAVLink_set_mode_message(sysid, 1, 13),                                   # TAKEOFF
                mav.MAVLink_command_long_message(sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)]     # arm
    else:
        msgs = [mav.MAVLink_set_mode_message(sysid, 1, 4),                                    # GUIDED
                mav.MAVLink_command_long_message(sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                mav.MAVLink_command_long_message(sysid, 1, 22, 0, 0, 0, 0, 0, 0, 0, 30.0)]   # takeoff 30 m
    for msg in msgs:
        out.append(msg.pack(m))
        m.seq = (m.seq + 1) % 256
    return out


class VehicleStats:
    __slots__ = ("counts", "first", "last", "sim0", "sim1", "seq", "lost", "lag0", "lag1")

    def __init__(self) -> None:
        self.counts: dict[int, int] = {}
        self.first: dict[int, float] = {}
        self.last: dict[int, float] = {}
        self.sim0: tuple[float, int] | None = None    # (wall, time_boot_ms)
        self.sim1: tuple[float, int] | None = None
        self.seq: int | None = None
        self.lost = 0
        self.lag0: float | None = None    # wall s the sim is behind its clock, first / last SYSTEM_TIME
        self.lag1: float | None = None


# ---------------------------------------------------------------------- one measurement
def measure(n: int, speedup: float, kinds: list[str], warmup: float, window: float, api_base: int,
            fly: bool = True) -> dict:
    """Run `python -m sitl` with `kinds` (len n) at `speedup`, measure for `window` wall s."""
    deadline = time.monotonic() + MAX_POINT_WALL
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    port = sock.getsockname()[1]
    args = [sys.executable, "-m", "sitl", "--speedup", repr(speedup), "--gcs", f"udp:127.0.0.1:{port}",
            "--api-port-base", str(api_base)]
    for k in kinds:
        args += ["--vehicle", k]
    errf = tempfile.TemporaryFile()            # not a pipe: a chatty stderr must not block the SITL
    proc = subprocess.Popen(args, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=errf)
    res = {"n": n, "speedup_requested": speedup, "kinds": sorted(set(kinds)), "api_link": bool(api_base),
           "ok": False}
    try:
        # ---- startup: one line per vehicle
        kind_of: dict[int, str] = {}
        t0 = time.monotonic()
        fd, pending = proc.stdout.fileno(), b""
        while len(kind_of) < n and time.monotonic() < deadline:     # raw reads: select + readline would
            r, _, _ = select.select([fd], [], [], 1.0)               # strand lines in Python's buffer
            if not r:
                if proc.poll() is not None:
                    break
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            *lines, pending = (pending + chunk).split(b"\n")
            for line in lines:
                if line.startswith(b"sitl: sysid="):
                    f = dict(kv.split("=", 1) for kv in line.decode().split()[1:3])
                    kind_of[int(f["sysid"])] = f["type"].split(":")[0]
        if len(kind_of) < n:
            errf.seek(0)
            err = errf.read().decode(errors="replace") if proc.poll() is not None else "timeout"
            res["error"] = f"SITL started {len(kind_of)} of {n} vehicles: {err.strip()[-500:]}"
            return res
        res["startup_s"] = round(time.monotonic() - t0, 2)

        stats: dict[int, VehicleStats] = {}
        addr_of: dict[int, tuple] = {}
        commanded: set[int] = set()
        recording = False
        datagrams = 0
        nbytes = 0

        def drain(until: float) -> None:
            nonlocal datagrams, nbytes
            while True:
                now = time.monotonic()
                if now >= until or now >= deadline:
                    return
                r, _, _ = select.select([sock], [], [], min(until - now, 0.05))
                if not r:
                    continue
                for _ in range(2000):          # bounded batch, then check the clock again
                    try:
                        data, addr = sock.recvfrom(4096)
                    except BlockingIOError:
                        break
                    wall = time.monotonic()
                    if recording:
                        datagrams += 1
                        nbytes += len(data)
                    for sysid, compid, msgid, seq, payload in split_frames(data):
                        if compid != 1:
                            continue
                        if sysid not in addr_of:
                            addr_of[sysid] = addr
                            if fly and sysid not in commanded:
                                commanded.add(sysid)
                                for b in fly_commands(sysid, kind_of.get(sysid, "fixedwing")):
                                    sock.sendto(b, addr)
                        if not recording:
                            continue
                        st = stats.get(sysid)
                        if st is None:
                            st = stats[sysid] = VehicleStats()
                        if st.seq is not None:
                            st.lost += (seq - st.seq - 1) % 256
                        st.seq = seq
                        st.counts[msgid] = st.counts.get(msgid, 0) + 1
                        st.first.setdefault(msgid, wall)
                        st.last[msgid] = wall
                        ms = boot_ms(msgid, payload)
                        if ms is not None:
                            if st.sim0 is None:
                                st.sim0 = (wall, ms)
                            st.sim1 = (wall, ms)
                            if msgid == SYSTEM_TIME:
                                # time_unix_usec = (unix at clock start + sim s): where the sim should be now
                                usec = struct.unpack_from("<Q", payload.ljust(8, b"\0"))[0]
                                if usec:
                                    unix0 = usec / 1e6 - ms / 1000.0
                                    st.lag1 = ((time.time() - unix0) * speedup - ms / 1000.0) / speedup
                                    if st.lag0 is None:
                                        st.lag0 = st.lag1

        heard_by = min(time.monotonic() + 15.0, deadline)
        while len(addr_of) < n and time.monotonic() < heard_by:    # every vehicle talking ...
            drain(time.monotonic() + 0.2)
        drain(time.monotonic() + warmup)                            # ... then settle (catch-up, take-off)
        if len(addr_of) < n:
            res["error"] = f"only {len(addr_of)} of {n} vehicles heard during warm-up"
            return res
        recording = True
        w0, c0, b0 = time.monotonic(), cpu_seconds(proc.pid), cpu_seconds(os.getpid())
        drain(w0 + window)
        w1, c1, b1 = time.monotonic(), cpu_seconds(proc.pid), cpu_seconds(os.getpid())
        load = os.getloadavg()[0]
        rss = rss_kb(proc.pid)
        # ---- figures
        wall = w1 - w0
        sp = []
        rates = {HEARTBEAT: [], GLOBAL_POSITION_INT: []}
        lost = 0
        for sysid in range(min(kind_of), min(kind_of) + n):
            st = stats.get(sysid)
            if st is None or st.sim0 is None or st.sim1[0] - st.sim0[0] < 0.5 * wall:
                sp.append(0.0)
                for r in rates.values():
                    r.append(0.0)
                continue
            sp.append((st.sim1[1] - st.sim0[1]) / 1000.0 / (st.sim1[0] - st.sim0[0]))
            lost += st.lost
            for mid, lst in rates.items():
                c = st.counts.get(mid, 0)
                span = st.last.get(mid, 0) - st.first.get(mid, 0)
                lst.append((c - 1) / span if c >= 2 and span > 0 else 0.0)
        achieved = statistics.median(sp)
        lags = [(st.lag0, st.lag1) for st in stats.values() if st.lag1 is not None]
        lag_end = max((b for _, b in lags), default=None)
        lag_start = max((a for a, _ in lags), default=None)
        # rates per vehicle in sim time: wall rate / achieved speedup, vs nominal
        rate_ratio = {mid: min(r) / (NOMINAL_HZ[mid] * max(achieved, 1e-9)) for mid, r in rates.items()}
        res.update({
            "window_s": round(wall, 2),
            "speedup_achieved": round(achieved, 4),
            "speedup_achieved_min": round(min(sp), 4),
            "lag_start_s": None if lag_start is None else round(lag_start, 3),
            "lag_end_s": None if lag_end is None else round(lag_end, 3),
            "cpu_core_fraction": round((c1 - c0) / wall, 3),
            "rss_mb": round(rss / 1024, 1),
            "listener_cpu_core_fraction": round((b1 - b0) / wall, 3),   # this process: it must not be the limit
            "loadavg_1min": round(load, 2),
            "datagrams_per_s": round(datagrams / wall, 1),
            "datagrams_per_s_per_vehicle": round(datagrams / wall / n, 2),
            "kbytes_per_s": round(nbytes / wall / 1024, 1),
            "lost_datagrams": lost,
            "heartbeat_hz_min": round(min(rates[HEARTBEAT]), 3),
            "global_position_int_hz_min": round(min(rates[GLOBAL_POSITION_INT]), 3),
            "heartbeat_hz_median": round(statistics.median(rates[HEARTBEAT]), 3),
            "global_position_int_hz_median": round(statistics.median(rates[GLOBAL_POSITION_INT]), 3),
        })
        # held: sim time advanced at >= 98 % of the requested rate over the window, and
        # at its end the sim is no further behind its own clock than MAX_LAG wall seconds
        held_speed = min(sp) >= HOLD_SPEEDUP * speedup and (lag_end is None or lag_end <= MAX_LAG)
        held_rates = all(v >= HOLD_RATE for v in rate_ratio.values()) and \
            all(statistics.median(r) >= HOLD_RATE * NOMINAL_HZ[m] * speedup for m, r in rates.items())
        res["ok"] = bool(held_speed and held_rates)
        if not res["ok"]:
            res["why"] = ("speedup " if not held_speed else "") + ("rates" if not held_rates else "")
        return res
    finally:
        sock.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        proc.stdout.close()
        errf.close()


def fleet_kinds(n: int, mix: str) -> list[str]:
    if mix == "mixed":
        return ["fixedwing" if i % 2 == 0 else "multirotor" for i in range(n)]
    return [mix] * n


def row(r: dict) -> str:
    if "speedup_achieved" not in r:
        return f"{r['n']:>5} {r['speedup_requested']:>8g}  error: {r.get('error', '?')}"
    lag = "-" if r.get("lag_end_s") is None else f"{r['lag_end_s']:.3f}"
    return (f"{r['n']:>5} {r['speedup_requested']:>8g} {r['speedup_achieved']:>9.3f} {lag:>6} {r['cpu_core_fraction']:>6.2f} "
            f"{r['rss_mb']:>7.1f} {r['datagrams_per_s']:>9.0f} {r['heartbeat_hz_min']:>7.2f} "
            f"{r['global_position_int_hz_min']:>7.2f} {r['lost_datagrams']:>5} {'yes' if r['ok'] else 'NO ' + r.get('why', '')}")


HEADER = (f"{'N':>5} {'speedup':>8} {'achieved':>9} {'lag_s':>6} {'cpu':>6} {'rss_MB':>7} {'dgram/s':>9} "
          f"{'HB_Hz':>7} {'GPI_Hz':>7} {'lost':>5} held")


def search(values: list, run, bisect_steps: int, integer: bool, log) -> tuple[list[dict], dict | None]:
    """Run `run(v)` for increasing values until one fails, then bisect between the last
    pass and the first failure (at most `bisect_steps` more runs)."""
    done, best, fail = [], None, None
    for v in values:
        r = run(v)
        done.append(r)
        log(row(r))
        if r["ok"]:
            best = r
        else:
            fail = v
            break
    lo = best and (best["n"] if integer else best["speedup_requested"])
    for _ in range(bisect_steps if (best and fail is not None) else 0):
        mid = (lo + fail) // 2 if integer else round((lo * fail) ** 0.5, -1 if lo >= 100 else 0)
        if mid <= lo or mid >= fail:
            break
        r = run(mid)
        done.append(r)
        log(row(r))
        if r["ok"]:
            best, lo = r, mid
        else:
            fail = mid
    return done, best


def free_port_base(n: int, start: int = 24540) -> int:
    """A base with n consecutive loopback UDP ports nobody has bound (for the API links)."""
    for base in range(start, start + 20 * 300, 300):
        socks = []
        try:
            for p in range(base, base + n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", p))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise SystemExit("bench_sitl: no free UDP port range for the API links")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_sitl", description=__doc__.split("\n\n")[0])
    ap.add_argument("--fleet", default="10,30,100,150,200,254", help="fleet sizes to try at 1x (ascending)")
    ap.add_argument("--speedups", default="10,30,100,200,300,500,1000", help="speedups to try with 1 vehicle")
    ap.add_argument("--mix", default="fixedwing", choices=["fixedwing", "multirotor", "mixed"])
    ap.add_argument("--warmup", type=float, default=3.0, help="wall s before measuring")
    ap.add_argument("--window", type=float, default=6.0, help="wall s measured per point")
    ap.add_argument("--bisect", type=int, default=2, help="extra runs to narrow each limit")
    ap.add_argument("--no-api", action="store_true", help="GCS link only (default: GCS + API link per vehicle, as `python -m sitl`)")
    ap.add_argument("--parked", action="store_true", help="leave the vehicles on the ground (default: take off)")
    ap.add_argument("--json", default="out/bench_sitl.json")
    ns = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))    # so that `finally` stops the SITL
    fleet = sorted({min(int(x), MAX_VEHICLES) for x in ns.fleet.split(",")})
    speeds = sorted({min(float(x), 1000.0) for x in ns.speedups.split(",")})
    warmup, window = min(ns.warmup, 20.0), min(ns.window, 30.0)
    api = 0 if ns.no_api else free_port_base(max(fleet))
    mach = machine()
    print(f"bench_sitl: {mach['cpu']}, {mach['cores']} cores ({mach['cores_usable']} usable), Python {mach['python']}, "
          f"numpy {mach['numpy']}, pymavlink {mach['pymavlink']}, load {mach['loadavg_at_start'][0]:.2f}")
    print(f"bench_sitl: {ns.mix}, links: GCS{' + API' if api else ''}, {'parked' if ns.parked else 'airborne'}, "
          f"warm-up {warmup:g} s, window {window:g} s; held = achieved >= {HOLD_SPEEDUP:.0%} of requested "
          f"and sim <= {MAX_LAG:g} s behind at the end, HB/GPI >= {HOLD_RATE:.0%} of 1/4 Hz")
    fly = not ns.parked
    t_start = time.monotonic()

    def run(n, s):
        return measure(n, s, fleet_kinds(n, ns.mix), warmup, window, api, fly)

    print("\n(1) one vehicle at 1x (baseline for memory)")
    print(HEADER)
    base = run(1, 1.0)
    print(row(base))
    print("\n(a) fleet size at 1x")
    print(HEADER)
    fleet_runs, best_fleet = search(fleet, lambda n: run(n, 1.0), ns.bisect, True, print)
    print("\n(b) speedup, one vehicle")
    print(HEADER)
    speed_runs, best_speed = search(speeds, lambda s: run(1, s), ns.bisect, False, print)

    mem = None
    big = [r for r in fleet_runs if "rss_mb" in r and r["n"] > 1]
    if big and "rss_mb" in base:
        top = max(big, key=lambda r: r["n"])
        mem = {"n": top["n"], "rss_1_mb": base["rss_mb"], "rss_n_mb": top["rss_mb"],
               "mb_per_vehicle": round((top["rss_mb"] - base["rss_mb"]) / (top["n"] - 1), 3)}
    summary = {
        "max_vehicles_1x": best_fleet["n"] if best_fleet else 0,
        "max_vehicles_1x_cpu": best_fleet and best_fleet["cpu_core_fraction"],
        "max_vehicles_1x_tried": max(fleet),
        # one process stops at 254 sysids; what one core would carry if CPU scaled linearly
        "vehicles_per_core_extrapolated": best_fleet and int(best_fleet["n"] / max(best_fleet["cpu_core_fraction"], 1e-3)),
        "max_speedup_1_vehicle": best_speed["speedup_requested"] if best_speed else 0,
        "max_speedup_1_vehicle_cpu": best_speed and best_speed["cpu_core_fraction"],
        "memory_per_vehicle": mem,
        "aims": {"vehicles_1x>=100": bool(best_fleet and best_fleet["n"] >= 100),
                 "speedup>=100": bool(best_speed and best_speed["speedup_requested"] >= 100),
                 "mb_per_vehicle<=5": bool(mem and mem["mb_per_vehicle"] <= 5)},
        "bench_wall_s": round(time.monotonic() - t_start, 1),
    }
    print("\nsummary")
    capped = " (the largest tried; sysids stop at 254)" if best_fleet and best_fleet["n"] == max(fleet) else ""
    print(f"  vehicles held at 1x on one core : {summary['max_vehicles_1x']}{capped}"
          + (f", SITL CPU {best_fleet['cpu_core_fraction']:.0%} of a core "
             f"(~{summary['vehicles_per_core_extrapolated']} per core if linear)" if best_fleet else ""))
    print(f"  highest speedup, one vehicle    : {summary['max_speedup_1_vehicle']:g}x"
          + (f", SITL CPU {best_speed['cpu_core_fraction']:.0%} of a core" if best_speed else ""))
    if mem:
        print(f"  memory per vehicle              : {mem['mb_per_vehicle']:.3f} MB "
              f"(RSS {mem['rss_1_mb']} MB with 1, {mem['rss_n_mb']} MB with {mem['n']})")
    print(f"  aims: {', '.join(k + (' yes' if v else ' NO') for k, v in summary['aims'].items())}")
    print(f"  machine: {mach['cpu']}, {mach['cores']} cores, Python {mach['python']}, numpy {mach['numpy']}; "
          f"bench took {summary['bench_wall_s']:.0f} s")
    out = Path(ns.json)
    if not out.is_absolute():
        out = ROOT / out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": mach, "settings": {k: v for k, v in vars(ns).items()},
                               "summary": summary, "one_vehicle_1x": base,
                               "fleet_1x": fleet_runs, "speedup_1_vehicle": speed_runs}, indent=2) + "\n")
    print(f"  json: {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
