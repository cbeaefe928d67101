"""Telemetry scheduler: per-message intervals in *sim* seconds, changeable with
SET_MESSAGE_INTERVAL; pure (`due(now)` returns the message ids to send now)."""
from __future__ import annotations

HEARTBEAT, SYS_STATUS, SYSTEM_TIME, GPS_RAW_INT, ATTITUDE, GLOBAL_POSITION_INT = 0, 1, 2, 24, 30, 33
MISSION_CURRENT, VFR_HUD, BATTERY_STATUS, AUTOPILOT_VERSION, HOME_POSITION, EXTENDED_SYS_STATE = 42, 74, 147, 148, 242, 245

DEFAULT_INTERVALS: dict[int, float] = {
    HEARTBEAT: 1.0, SYS_STATUS: 1.0, BATTERY_STATUS: 1.0, GLOBAL_POSITION_INT: 0.25,
    ATTITUDE: 0.25, VFR_HUD: 0.25, GPS_RAW_INT: 1.0, HOME_POSITION: 5.0,
    EXTENDED_SYS_STATE: 1.0, SYSTEM_TIME: 1.0, MISSION_CURRENT: 1.0,
}
# messages that may be requested once / streamed even if off by default
KNOWN = set(DEFAULT_INTERVALS) | {AUTOPILOT_VERSION}


class TelemetryScheduler:
    def __init__(self, phase: float = 0.0) -> None:
        """Every stream is sent at once, then at (k - phase) * interval: `phase` in [0, 1)
        staggers vehicles so that a fleet does not send all its 1 Hz messages in one tick."""
        self.interval: dict[int, float | None] = dict(DEFAULT_INTERVALS)
        self._next: dict[int, float] = {k: -(phase % 1.0) * iv for k, iv in self.interval.items()}
        self._earliest = 0.0

    def set_interval(self, msgid: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 disables, 0 restores the default."""
        if msgid not in KNOWN:
            return False
        if interval_us < 0:
            self.interval[msgid] = None
        elif interval_us == 0:
            self.interval[msgid] = DEFAULT_INTERVALS.get(msgid)
        else:
            self.interval[msgid] = interval_us / 1e6
        self._next[msgid] = now
        self._earliest = now
        return True

    def due(self, now: float) -> list[int]:
        if now < self._earliest:
            return []
        out = []
        for mid, iv in self.interval.items():
            if iv is None:
                continue
            nxt = self._next.get(mid, 0.0)
            if now >= nxt:
                out.append(mid)
                # keep phase, but never try to catch up a backlog
                self._next[mid] = nxt + iv if now - nxt < iv else now + iv
        self._earliest = min((self._next[m] for m, iv in self.interval.items() if iv is not None), default=1e18)
        return out
