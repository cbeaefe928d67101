"""What the live map page is told: the run's state as JSON, read from the
controller. A page that joins gets one snapshot; after that every update
carries the fleet's current state plus only the track points and timeline
events added since the previous update (deltas), so a long run does not
resend its whole history four times a second."""
from __future__ import annotations

import math
from typing import Any

from ..mission.model import InspectTask, Mission
from ..runtime.controller import MissionController

OPERATOR_ACTIONS = ("kill", "revive", "land")   # the console's verbs, the page's buttons
EVENT_HISTORY = 200                             # timeline events a joining page is shown


def _num(value: float, digits: int = 1) -> float | None:
    """JSON has no NaN: an unknown position is null."""
    return None if value is None or not math.isfinite(value) else round(value, digits)


def mission_view(mission: Mission) -> dict[str, Any]:
    """What never changes during a run: waypoints, zones, the fleet's colours."""
    zones = []
    for task in mission.tasks:
        if isinstance(task, InspectTask):
            x, y = mission.waypoint(task.point).xy
            zones.append({"task": task.name, "point": [x, y]})
        else:
            zones.append({"task": task.name, "polygon": [list(p) for p in mission.zone(task)]})
    return {
        "name": mission.name,
        "loiter_radius": mission.loiter_radius,
        "waypoints": [{"name": w.name, "x": w.x, "y": w.y} for w in mission.waypoints.values()],
        "zones": zones,
        "aircraft": [{"name": a.name, "sysid": a.sysid, "color": a.color, "type": a.type.value}
                     for a in mission.aircraft],
    }


def fleet_view(c: MissionController) -> dict[str, Any]:
    """The state that changes: each aircraft and task now. Compared between
    updates to decide whether anything needs sending at all."""
    now = c.now()
    latest_advisory = {r.name: r for r in c.advisories}
    aircraft = []
    for ac in c.state.aircraft.values():
        v = c.vehicle(ac)
        ra = latest_advisory.get(ac.name)
        active = ra is not None and c.in_resolution(ac.spec.sysid)
        aircraft.append({
            "name": ac.name,
            "status": ac.status.value,
            "task": ac.task,
            "x": _num(v.x), "y": _num(v.y), "alt": _num(v.alt),
            "heading": _num(math.degrees(math.atan2(v.vx, v.vy)) % 360, 0)
            if (v.vx or v.vy) else None,
            "battery": v.battery_remaining,
            "heard_ago": _num(now - v.heard) if v.heard >= 0 else None,
            "advisory": {"sense": "CLIMB" if ra.sense > 0 else "DESCEND",
                         "target": _num(ra.target), "intruder": ra.intruder} if active else None,
            "death": [_num(p) for p in ac.death] if ac.death is not None else None,
            "death_reason": ac.death_reason,
        })
    tasks = [{
        "name": t.name,
        "status": t.status.value,
        "aircraft": t.aircraft,
        "flown_by": list(t.flown_by),
        "lanes_done": t.next_lane,
        "lanes_total": len(t.lanes),
        "lanes": [[*lane.start, *lane.end] for lane in t.lanes],
    } for t in c.state.tasks.values()]
    advisories = [{"time": _num(r.time), "aircraft": r.name,
                   "sense": "CLIMB" if r.sense > 0 else "DESCEND", "target": _num(r.target),
                   "x": _num(r.position[0]), "y": _num(r.position[1])} for r in c.advisories]
    return {"version": c.state.version, "aircraft": aircraft, "tasks": tasks,
            "advisories": advisories, "finished": c.finished_reason}


class LiveFeed:
    """Snapshots and deltas of one controller's run for the page's websocket."""

    def __init__(self, controller: MissionController) -> None:
        self.c = controller
        self._track_sent = {name: 0 for name in controller.tracks}
        self._events_sent = 0
        self._last_fleet: dict[str, Any] | None = None

    def _events(self, start: int, stop: int) -> list[dict[str, Any]]:
        return [{"time": round(e.time, 1), "kind": e.kind, "subject": e.subject, "text": e.text}
                for e in self.c.timeline.events[start:stop]]

    def snapshot(self) -> dict[str, Any]:
        """Everything sent so far, for a page that joins now; the next
        delta continues exactly where this leaves off."""
        fleet = self._last_fleet if self._last_fleet is not None else fleet_view(self.c)
        return {
            "type": "snapshot",
            "time": _num(self.c.now()),
            "mission": mission_view(self.c.mission),
            **fleet,
            "tracks": {name: [[_num(x), _num(y), _num(alt)] for _, x, y, alt in
                              self.c.tracks[name][:sent]]
                       for name, sent in self._track_sent.items()},
            "events": self._events(max(0, self._events_sent - EVENT_HISTORY), self._events_sent),
        }

    def delta(self) -> dict[str, Any] | None:
        """What changed since the last delta, or None when nothing did."""
        fleet = fleet_view(self.c)
        points: dict[str, list[list[float | None]]] = {}
        for name, sent in self._track_sent.items():
            track = self.c.tracks[name]
            if len(track) > sent:
                points[name] = [[_num(x), _num(y), _num(alt)] for _, x, y, alt in track[sent:]]
                self._track_sent[name] = len(track)
        total = len(self.c.timeline.events)
        events = self._events(self._events_sent, total)
        self._events_sent = total
        if not points and not events and fleet == self._last_fleet:
            return None
        self._last_fleet = fleet
        return {"type": "delta", "time": _num(self.c.now()), **fleet, "tracks": points,
                "events": events}

    def operator(self, request: dict[str, Any]) -> dict[str, Any]:
        """A button press from the page -> the console's code path."""
        action, name = request.get("action"), request.get("aircraft")
        if action not in OPERATOR_ACTIONS or not isinstance(name, str):
            return {"type": "reply", "ok": False,
                    "text": f"bad operator request {request!r}: expected action in "
                            f"{', '.join(OPERATOR_ACTIONS)} and an aircraft name"}
        return {"type": "reply", "ok": True, "text": self.c.operator(action, name)}
