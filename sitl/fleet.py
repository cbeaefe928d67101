"""The fleet: all vehicles, their physics vectorised per airframe type, the sim
loop (wall ticks of ~10 ms, each advancing speedup x tick of sim time in substeps
<= 0.05 s) and scripted faults."""
from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass, replace

import numpy as np

from .autopilot import nav
from .autopilot.autopilot import Kin
from .clock import SimClock
from . import scalar as S
from .geo import Geo
from .mavlink.endpoint import send_all
from .physics import fixedwing as fw
from .physics import multirotor as mr
from .px4_vehicle import make_vehicle
from .vehicle import Vehicle

MAX_SUBSTEP = 0.05
CATCH_UP_SLICE = 0.5   # s sim advanced between two looks at the sockets when behind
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
                 unix_usec=lambda t: int(t * 1e6),
                 places: list[tuple[float, float, float]] | None = None) -> None:
        """`places`: per vehicle (x east, y north, heading rad) where it is
        parked, like a per-instance home in ArduPilot's SITL; by default a
        row `spacing` metres apart, facing north."""
        self.geo = geo
        self.t = 0.0
        spots = list(places or []) + [(i * spacing, 0.0, 0.0) for i in range(len(places or []), len(kinds))]
        self.vehicles: list[Vehicle] = [make_vehicle(sysid_base + i, k, geo, spots[i][:2], unix_usec)
                                        for i, k in enumerate(kinds)]   # kind may end in ":px4"
        for v, spot in zip(self.vehicles, spots):
            v.ap.kin = replace(v.ap.kin, heading=float(spot[2]))
        self.planes = [v for v in self.vehicles if v.is_plane]
        self.copters = [v for v in self.vehicles if not v.is_plane]
        self.fw = fw.FWState.on_ground([v.ap.kin.x for v in self.planes], [v.ap.kin.y for v in self.planes],
                                       [v.ap.kin.heading for v in self.planes])
        self.mr = mr.MRState.on_ground([v.ap.kin.x for v in self.copters], [v.ap.kin.y for v in self.copters],
                                       [v.ap.kin.heading for v in self.copters])
        self._pver: tuple = ()
        self.faults: list[Fault] = []
        self._batt_dt = 0.0
        self.wind: tuple[float, float] = (0.0, 0.0)   # east, north m/s (--wind); numpy path only
        self.scalar_max = S.SCALAR_MAX     # fleets this small per type step without numpy
        self._fwp_rows: tuple = (None, [])
        self._mrp_rows: tuple = (None, [])
        self._refresh_params()

    # The physics state: arrays (FWState / MRState). The scalar path keeps it as one
    # tuple per vehicle instead and builds the arrays only when someone reads them.
    @property
    def fw(self) -> fw.FWState:
        if self._fw is None:
            cols = list(zip(*self._fw_rows))
            self._fw = fw.FWState(*(np.array(c, float) for c in cols[:7]), np.array(cols[7], bool))
        return self._fw

    @fw.setter
    def fw(self, s: fw.FWState) -> None:
        self._fw, self._fw_rows = s, None

    @property
    def mr(self) -> mr.MRState:
        if self._mr is None:
            cols = list(zip(*self._mr_rows))
            self._mr = mr.MRState(*(np.array(c, float) for c in cols[:7]), np.array(cols[7], bool))
        return self._mr

    @mr.setter
    def mr(self, s: mr.MRState) -> None:
        self._mr, self._mr_rows = s, None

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
        vx, vy = vx + np.where(s.airborne, self.wind[0], 0.0), vy + np.where(s.airborne, self.wind[1], 0.0)
        pitch, rate = s.pitch, s.heading_rate
        cols = (s.x, s.y, s.z, vx, vy, s.vz, s.heading, s.airspeed, s.airborne, s.bank, pitch, rate)
        return [Kin(*row) for row in zip(*(a.tolist() for a in cols))]    # tolist: Python floats/bools

    def _kin_copters(self) -> list[Kin]:
        s = self.mr
        gs = s.groundspeed             # air-relative: Kin.airspeed
        gvx = s.vx + np.where(s.airborne, self.wind[0], 0.0)
        gvy = s.vy + np.where(s.airborne, self.wind[1], 0.0)
        roll = np.minimum(np.maximum(s.vx * 0.02, -0.3), 0.3)
        cols = (s.x, s.y, s.z, gvx, gvy, s.vz, s.yaw, gs, s.airborne, roll)
        return [Kin(*row, 0.0, 0.0) for row in zip(*(a.tolist() for a in cols))]

    def _step_planes_scalar(self, t: float, dt: float) -> None:
        """Same as the vectorised branch of step(), one plane at a time (sitl.scalar)."""
        p = self.fwp
        if self._fwp_rows[0] is not p:
            self._fwp_rows = (p, list(zip(*(a.tolist() for a in (p.v_min, p.v_max, p.bank_max, p.roll_rate,
                                                                 p.climb_max, p.sink_max)))))
        rows = self._fwp_rows[1]
        states = self._fw_rows
        if states is None:
            s = self._fw
            states = list(zip(*(a.tolist() for a in (s.x, s.y, s.z, s.heading, s.airspeed, s.bank, s.vz,
                                                     s.airborne))))
        new = []
        for v, st, pr in zip(self.planes, states, rows):
            cmd = S.fw_guidance(st, v.ap.update(t, v.ap.kin), pr)
            st = S.fw_step(st, cmd, pr, p.accel, p.ground_decel, p.vz_accel, dt)
            v.ap.kin = Kin(*S.fw_kin(st))
            new.append(st)
        self._fw, self._fw_rows = None, new

    def _step_copters_scalar(self, t: float, dt: float) -> None:
        """Same as the vectorised branch of step(), one copter at a time (sitl.scalar)."""
        p = self.mrp
        if self._mrp_rows[0] is not p:
            self._mrp_rows = (p, list(zip(*(a.tolist() for a in (p.speed_max, p.up_max, p.down_max, p.accel)),
                                          np.asarray(self.land_speed, float).tolist())))
        rows = self._mrp_rows[1]
        states = self._mr_rows
        if states is None:
            s = self._mr
            states = list(zip(*(a.tolist() for a in (s.x, s.y, s.z, s.vx, s.vy, s.vz, s.yaw, s.airborne))))
        new = []
        for v, st, pr in zip(self.copters, states, rows):
            cmd = S.mr_guidance(st, v.ap.update(t, v.ap.kin), pr[:4], pr[4])
            st = S.mr_step(st, cmd, pr[:4], p.accel_z, p.yaw_rate, dt)
            v.ap.kin = Kin(*S.mr_kin(st))
            new.append(st)
        self._mr, self._mr_rows = None, new

    def step(self, dt: float) -> None:
        """Advance the whole fleet by dt (<= MAX_SUBSTEP) seconds of sim time."""
        self._refresh_params()
        t = self.t + dt
        windy = bool(self.wind[0] or self.wind[1])     # sitl.scalar has no wind: use numpy then
        if 0 < len(self.planes) <= self.scalar_max and not windy:
            self._step_planes_scalar(t, dt)
        elif self.planes:
            tg = [v.ap.update(t, v.ap.kin) for v in self.planes]
            cmd = nav.fixedwing(self.fw, nav.pack(tg), self.fwp, self.wind)
            self.fw = fw.step(self.fw, cmd, self.fwp, dt, self.wind)
            for v, k in zip(self.planes, self._kin_planes()):
                v.ap.kin = k
        if 0 < len(self.copters) <= self.scalar_max and not windy:
            self._step_copters_scalar(t, dt)
        elif self.copters:
            tg = [v.ap.update(t, v.ap.kin) for v in self.copters]
            cmd = nav.multirotor(self.mr, nav.pack(tg), self.mrp, self.land_speed, self.wind)
            self.mr = mr.step(self.mr, cmd, self.mrp, dt, self.wind)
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
                send_all(links.get(v.sysid, []), out)

    # overloaded: let sim time slip rather than spiral; at high speedups 5 s sim is less
    # than a wall tick, so the bound is also at least 0.25 s of wall time
    max_lag = max(max_lag_sim, 0.25 * clock.speedup)
    while not stop.is_set():
        target = clock.now()
        if target - fleet.t > max_lag:
            target = fleet.t + max_lag
        # Catch up in slices, reading the sockets in between: after a stall
        # (a loaded machine) the vehicles answer within a slice, not after
        # the whole catch-up (up to max_lag of sim time).
        while target - fleet.t > CATCH_UP_SLICE and not stop.is_set():
            fleet.advance_to(fleet.t + CATCH_UP_SLICE, on_tick)
            await asyncio.sleep(0)
        fleet.advance_to(target, on_tick)
        try:
            await asyncio.wait_for(stop.wait(), timeout=tick_wall)
        except asyncio.TimeoutError:
            pass
