"""A run read back from its .tlog alone: the mission (recorded at the start
by the journal), the timeline, each aircraft's track from the vehicles' own
GLOBAL_POSITION_INT, where aircraft died, the lanes, the advisories and the
phase timings. The live run's report files are drawn from this same
reading, so a replay redraws exactly what the run wrote."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..coverage import Lane
from ..errors import MavcoopError, MissionFileError
from ..geo import GeoOrigin
from ..link.tlog import read_tlog
from ..link.wire import AUTOPILOT_COMPID
from ..mission.model import Mission
from ..mission.xmlio import load_mission, parse_mission
from ..runtime.timeline import Event
from .journal import JournalReader
from .mapplot import MapData

TRACK_STEP = 0.5     # mission s between kept track points, as the live run keeps them


class ReplayError(MavcoopError):
    pass


@dataclass
class RunLog:
    path: Path
    mission: Mission
    unix0: float
    events: list[Event] = field(default_factory=list)
    tracks: dict[str, list[tuple[float, float, float, float]]] = field(default_factory=dict)
    end: dict | None = None       # the journal's closing record (None: the run was cut short)
    records: int = 0
    by_direction: dict[str, int] = field(default_factory=lambda: {"from vehicles": 0, "to vehicles": 0})

    @property
    def lanes(self) -> dict[str, list[Lane]]:
        raw = (self.end or {}).get("lanes", {})
        return {t: [Lane(i, (sx, sy), (ex, ey)) for i, sx, sy, ex, ey in ls] for t, ls in raw.items()}

    @property
    def advisories(self) -> list[tuple[float, str, int, float, float, float]]:
        return [(a["time"], a["aircraft"], a["sense"], *a["position"])
                for a in (self.end or {}).get("advisories", [])]

    @property
    def phases(self) -> dict | None:
        return (self.end or {}).get("phases")

    def deaths(self) -> dict[str, tuple[float, float, float]]:
        """Where each aircraft was last declared DEAD, from its own track."""
        out = {}
        for e in self.events:
            if e.kind == "status" and "-> DEAD" in e.text:
                track = [p for p in self.tracks.get(e.subject, []) if p[0] <= e.time + 1e-6]
                if track:
                    out[e.subject] = track[-1][1:]
            elif e.kind == "status" and e.subject in out and "DEAD ->" in e.text:
                del out[e.subject]
        return out

    def map_data(self) -> MapData:
        return MapData(self.mission, self.tracks, self.lanes, self.deaths(), self.advisories)


def read_log(path: str | Path, mission_file: str | Path | None = None) -> RunLog:
    """Read a planner's .tlog. The mission comes from the log; `mission_file`
    is only needed for a log without the journal (another tool's tlog)."""
    p = Path(path)
    if not p.is_file():
        raise ReplayError(f"{p}: no such log file")
    journal = JournalReader()
    start: dict | None = None
    end: dict | None = None
    events: list[Event] = []
    positions: list[tuple[float, int, int, int, int]] = []   # unix, sysid, lat, lon, rel alt mm
    records, from_v, to_v = 0, 0, 0
    for _, msg in read_tlog(p):
        kind = msg.get_type()
        records += 1
        if msg.get_srcSystem() == 255 and kind != "TUNNEL":
            to_v += 1
        elif msg.get_srcSystem() != 255:
            from_v += 1
        if kind == "TUNNEL":
            doc = journal.feed(msg)
            if doc is None:
                continue
            if doc["kind"] == "start":
                start = doc
            elif doc["kind"] == "amend" and start is not None:
                start = {**start, "mission_xml": doc["mission_xml"]}   # the operator's `add`
            elif doc["kind"] == "event":
                events.append(Event(doc["t"], doc["event"], doc["subject"], doc["text"]))
            elif doc["kind"] == "end":
                end = doc
        elif kind == "GLOBAL_POSITION_INT" and msg.get_srcComponent() == AUTOPILOT_COMPID:
            positions.append((msg._timestamp, msg.get_srcSystem(), msg.lat, msg.lon,
                              msg.relative_alt))
    if records == 0:
        raise ReplayError(f"{p}: no MAVLink packets in this file (not a .tlog?)")
    if (start is None or start.get("mission_xml") is None) and mission_file is None:
        why = "has no mission record (not written by `planner run`?)" if start is None else \
            f"names the mission {start.get('mission_file')!r} but does not hold it"
        raise ReplayError(f"{p}: the log {why}: give --mission FILE")
    if mission_file is not None:
        mission = load_mission(mission_file)
    else:
        assert start is not None
        try:
            mission = parse_mission(start["mission_xml"].encode(), source=f"{p} (recorded mission)")
        except MissionFileError as exc:
            raise ReplayError(f"{p}: the recorded mission does not read back:\n{exc}") from None
    unix0 = start["unix0"] if start is not None else (positions[0][0] if positions else 0.0)
    log = RunLog(p, mission, unix0, events, {a.name: [] for a in mission.aircraft}, end, records,
                 {"from vehicles": from_v, "to vehicles": to_v})
    origin = GeoOrigin(mission.home.lat, mission.home.lon, mission.home.alt)
    names = {a.sysid: a.name for a in mission.aircraft}
    for unix, sysid, lat, lon, rel in positions:
        name = names.get(sysid)
        if name is None:
            continue
        t = unix - unix0
        track = log.tracks[name]
        if track and t - track[-1][0] < TRACK_STEP:
            continue
        x, y = origin.to_local(lat / 1e7, lon / 1e7)
        track.append((t, x, y, rel / 1000.0))
    return log
