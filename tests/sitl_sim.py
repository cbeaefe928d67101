"""An in-process SITL fleet for tests of vehicle logic without sockets: a
fake GCS feeds each vehicle MAVLink messages and everything the vehicles
send is kept per sysid."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.fleet import Fleet
from sitl.geo import Geo
from sitl.testing import FakeGCS, mission_items

HOME = (43.5645, 1.4790, 150.0)
GEO = Geo(*HOME)


class Sim:
    def __init__(self, kinds, step: float = 1.0):
        self.fleet = Fleet(GEO, kinds, spacing=0.0)
        self.g = FakeGCS()
        self.step = step   # sim seconds between checks of run()'s `until`
        self.log = {v.sysid: [] for v in self.fleet.vehicles}

    def v(self, sysid=1):
        return self.fleet.by_sysid(sysid)

    def send(self, msg, sysid=1):
        out = self.v(sysid).handle(self.g.wire(msg), self.fleet.t)
        self.log[sysid] += out
        return out

    def cmd(self, command, *p, sysid=1, confirmation=0):
        p = list(p) + [0.0] * (7 - len(p))
        out = self.send(mav.MAVLink_command_long_message(sysid, 1, command, confirmation, *p), sysid)
        return out[0].result

    def upload(self, wps, sysid=1):
        items = mission_items(sysid, HOME, wps)
        self.send(mav.MAVLink_mission_count_message(sysid, 1, len(items), 0), sysid)
        for it in items:
            out = self.send(it, sysid)
        assert out[0].get_type() == "MISSION_ACK" and out[0].type == 0

    def run(self, seconds, until=None):
        end = self.fleet.t + seconds

        def on_tick(t):
            for v in self.fleet.vehicles:
                self.log[v.sysid] += v.tick(t)
        while self.fleet.t < end - 1e-9:
            self.fleet.advance_to(min(end, self.fleet.t + self.step), on_tick)
            if until is not None and until():
                return True
        return False

    def msgs(self, typ, sysid=1):
        return [m for m in self.log[sysid] if m.get_type() == typ]

    def texts(self, sysid=1):
        return [m.text for m in self.msgs("STATUSTEXT", sysid)]

    def reached(self, sysid=1):
        return [m.seq for m in self.msgs("MISSION_ITEM_REACHED", sysid)]

    def last_current(self, sysid=1):
        return self.msgs("MISSION_CURRENT", sysid)[-1]
