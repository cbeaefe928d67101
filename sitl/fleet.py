"""The fleet: all vehicles, their physics vectorised per airframe type, the sim
loop (wall ticks of ~10 ms, each advancing speedup x tick of sim time in substeps
<= 0.05 s) and scripted faults."""
from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass

import numpy as np

from .autopilot import nav
from .autopilot.autopilot import Kin
from .clock import SimClock
from .geo import Geo
from .physics import fixedwing as fw
from .physics import multirotor as mr
from .vehicle import Vehicle

MAX_SUBSTEP = 0.05
BATTERY_PERIOD = 0.2   # s sim between battery integrations (cheap, and plenty)


@dataclass
class Fault:
    time: float
    sysid: int
    kind: str              # battery | battery-clear | link | link-clear
    duration: float | None = None
    done: bool = False


class Fleet:
    def __init__(self, geo: Geo, kinds: list[str], sysid_base: int = 1, spacing: float = 5.0,
                 unix_usec=lambda t: int(t * 1e6)) -> None:
        self.geo = geo
        self.t = 0.0
        self.vehicles = [Vehicle(sysid_base + i, k, geo, (i * spacing, 0.0), unix_usec) for i, k in enumerate(kinds)]
        self.planes = [v for v in self.vehicles if v.is_plane]
        self.copters = [v for v in self.vehicles if not v.is_plane]
        self.fw = fw.FWState.on_ground([v.ap.kin.x for v in self.planes], [v.ap.kin.y for v in self.planes])
        self.mr = mr.MRState.on_ground([v.ap.kin.x for v in self.copters], [v.ap.kin.y for v in self.copters])
        self._pver: tuple = ()
        self.faults: list[Fault] = []
        self._batt_dt = 0.0
        self._refresh_params()

    def by_sysid(self, sysid: int) -> Vehicle | None:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        return None

    def _refresh_params(self) -> None:
        """Rebuild the per-vehicle physics limits when any parameter changed."""
        ver = tuple(v.params.version for v in self.vehicles)
        if ver == self._pver:
            return
        self._pver = ver
        P = [v.params for v in self.planes]
        self.fwp = fw.FWParams(
            np.array([p.get("AIRSPEED_MIN") for p in P], float), np.array([p.get("AIRSPEED_MAX") for p in P], float),
            np.radians([p.get("ROLL_LIMIT_DEG") for p in P]).astype(float), np.radians(np.full(len(P), 60.0)),
            np.array([p.get("TECS_CLMB_MAX") for p in P], float), np.array([p.get("TECS_SINK_MAX") for p in P], float))
        C = [v.params for v in self.copters]
        self.mrp = mr.MRParams(
            np.array([p.get("WPNAV_SPEED") / 100 for p in C], float), np.array([p.get("WPNAV_SPEED_UP") / 100 for p in C], float),
            np.array([p.get("WPNAV_SPEED_DN") / 100 for p in C], float), np.array([p.get("WPNAV_ACCEL") / 100 for p in C], float))
        self.land_speed = np.array([p.get("LAND_SPEED") / 100 for p in C], float)

    def _kin_planes(self) -> list[Kin]:
        s = self.fw
        vh = np.sqrt(np.maximum(s.airspeed ** 2 - s.vz ** 2, 0.0))
        vx, vy = vh * np.sin(s.heading), vh * np.cos(s.heading)
        pitch, rate = s.pitch, s.heading_rate
        return [Kin(float(s.x[i]), float(s.y[i]), float(s.z[i]), float(vx[i]), float(vy[i]), float(s.vz[i]),
                    float(s.heading[i]), float(s.airspeed[i]), bool(s.airborne[i]), float(s.bank[i]),
                    float(pitch[i]), float(rate[i])) for i in range(len(self.planes))]

    def _kin_copters(self) -> list[Kin]:
        s = self.mr
        gs = s.groundspeed
        return [Kin(float(s.x[i]), float(s.y[i]), float(s.z[i]), float(s.vx[i]), float(s.vy[i]), float(s.vz[i]),
                    float(s.yaw[i]), float(gs[i]), bool(s.airborne[i]),
                    float(np.clip(s.vx[i] * 0.02, -0.3, 0.3)), 0.0, 0.0) for i in range(len(self.copters))]

    def step(self, dt: float) -> None:
        """Advance the whole fleet by dt (<= MAX_SUBSTEP) seconds of sim time."""
        self._refresh_params()
        t = self.t + dt
        if self.planes:
            tg = [v.ap.update(t, v.ap.kin) for v in self.planes]
            cmd = nav.fixedwing(self.fw, nav.pack(tg), self.fwp)
            self.fw = fw.step(self.fw, cmd, self.fwp, dt)
            for v, k in zip(self.planes, self._kin_planes()):
                v.ap.kin = k
        if self.copters:
            tg = [v.ap.update(t, v.ap.kin) for v in self.copters]
            cmd = nav.multirotor(self.mr, nav.pack(tg), self.mrp, self.land_speed)
            self.mr = mr.step(self.mr, cmd, self.mrp, dt)
            for v, k in zip(self.copters, self._kin_copters()):
                v.ap.kin = k
        self.t = t
        self._batt_dt += dt
        if self._batt_dt >= BATTERY_PERIOD - 1e-9:
            for v in self.vehicles:
                v.step_battery(t, self._batt_dt)
            self._batt_dt = 0.0
        for v in self.vehicles:
            if v.link_down:
                v.step_link(t)
        self._run_faults()

    def _run_faults(self) -> None:
        for f in self.faults:
            if f.done or self.t < f.time:
                continue
            f.done = True
            v = self.by_sysid(f.sysid)
            if v is None:
                continue
            if f.kind == "battery":
                v.fail_battery(self.t)
            elif f.kind == "battery-clear":
                v.clear_battery(self.t)
            elif f.kind == "link":
                v.fail_link(self.t, f.duration)
                v.handle_pending_link()
            elif f.kind == "link-clear":
                v.clear_link(self.t)

    def advance_to(self, t_target: float, on_tick=None) -> None:
        """Substep up to t_target; `on_tick(t)` runs after every substep (telemetry)."""
        while t_target - self.t > 1e-9:
            self.step(min(MAX_SUBSTEP, t_target - self.t))
            if on_tick is not None:
                on_tick(self.t)


async def run(fleet: Fleet, links: dict[int, list], clock: SimClock, stop: asyncio.Event,
              tick_wall: float = 0.01, max_lag_sim: float = 5.0) -> None:
    """The real-time loop: keep fleet.t on clock.now(), send what each vehicle has to say."""
    def on_tick(t: float) -> None:
        for v in fleet.vehicles:
            out = v.tick(t)
            if out:
                for ln in links.get(v.sysid, []):
                    ln.send(out)

    while not stop.is_set():
        target = clock.now()
        if target - fleet.t > max_lag_sim:      # overloaded: let sim time slip rather than spiral
            target = fleet.t + max_lag_sim
        fleet.advance_to(target, on_tick)
        try:
            await asyncio.wait_for(stop.wait(), timeout=tick_wall)
        except asyncio.TimeoutError:
            pass
