"""The controller's side of landing sequencing (planner.landings): turns its
decisions into commands. A fixed wing told to land is queued; the one
cleared flies its mission's landing sequence, the others circle where they
are (LOITER) at their holding altitudes until their turn."""
from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Callable, Coroutine

from ..landings import LandingSequence
from ..mission.model import AircraftStatus, AircraftType

if TYPE_CHECKING:
    from .controller import MissionController
    from .state import Aircraft


def field_sequence(c: "MissionController") -> LandingSequence:
    """Holding altitudes from the cruise altitude up, 2 x ALIM apart (the
    TCAS alert threshold), below the ceiling less one ALIM."""
    t = c.mission.tcas
    return LandingSequence(base=c.mission.cruise_altitude, step=max(t.zthr, 2 * t.alim),
                           ceiling=t.max_altitude - t.alim)


class FieldTower:
    """Who lands when, for one controller; `send(ac, txns)` runs commands."""

    def __init__(self, c: "MissionController", spawn: Callable[[Coroutine], asyncio.Task]) -> None:
        self.c = c
        self._spawn = spawn
        self._sending: set[asyncio.Task] = set()     # commands not yet answered
        self._urgent: dict[str, bool] = {}
        self.sequence = field_sequence(c)

    def send(self, ac: "Aircraft", txns: list, on_failure: Callable[[], None] | None = None) -> None:
        task = self._spawn(self._run(ac, txns, on_failure))
        self._sending.add(task)
        task.add_done_callback(self._sending.discard)

    async def _run(self, ac: "Aircraft", txns: list, on_failure: Callable[[], None] | None) -> None:
        failure = await self.c._commands(ac, txns)
        if failure is not None:
            self.c.timeline.add(self.c.now(), "error", ac.name, failure)
            if on_failure is not None:
                on_failure()

    def _retry_clearance(self, ac: "Aircraft") -> None:
        """The landing command failed (a lossy link): back to the head of
        the queue, so the next cycle clears it again (or holds it)."""
        if ac.name in self.sequence.on_approach and ac.status is AircraftStatus.DEAD:
            self.sequence.on_approach.discard(ac.name)
            ac.landing = False
            self.sequence.request(ac.name, self._urgent.get(ac.name, False), -1.0)

    def _retry_hold(self, ac: "Aircraft") -> None:
        """The hold failed: the next cycle gives it a level and sends it again."""
        if self.sequence.holding(ac.name):
            self.sequence.slots.pop(ac.name, None)

    def land(self, ac: "Aircraft", urgent: bool) -> None:
        """`ac` (already DEAD with landing asked) must land: a multirotor
        now, where it is; a fixed wing when the approach is its turn."""
        assert ac.profile is not None
        if ac.spec.type is not AircraftType.FIXED_WING:
            self.send(ac, ac.profile.land(ac.spec.sysid))
            return
        ac.landing = False           # not yet: sequenced
        self._urgent[ac.name] = urgent or self._urgent.get(ac.name, False)
        self.sequence.request(ac.name, urgent, self.c.now())

    @property
    def pending(self) -> bool:
        """Planes still waiting for their clearance, or a clearance (or
        hold) not yet answered: the run is not over, or the last plane
        would be left circling."""
        return bool(self.sequence.waiting or self._sending)

    def forget(self, ac: "Aircraft") -> None:
        self.sequence.forget(ac.name)
        ac.holding = False

    def cycle(self, now: float) -> None:
        seq = self.sequence
        planes = [a for a in self.c.state.aircraft.values()
                  if a.spec.type is AircraftType.FIXED_WING and a.status is AircraftStatus.DEAD]
        for ac in planes:
            v = self.c.vehicle(ac)
            # coming down by itself (battery failsafe): it has the approach, whoever was cleared
            if v.battery_failing and v.airborne and ac.name not in seq.on_approach:
                seq.landing_alone(ac.name)
                ac.holding, ac.landing = False, True
        named = seq.on_approach | set(seq.waiting)
        if not named:
            return
        decision = seq.step_once({n: self.c.vehicle(self.c.state.aircraft[n]).airborne for n in named})
        for name, altitude in decision.holds:
            ac = self.c.state.aircraft[name]
            assert ac.profile is not None
            ac.holding, ac.planned_altitude = True, altitude
            ahead = ", ".join(sorted(seq.on_approach)) or "the one cleared"
            self.c.timeline.add(now, "landing", name, f"holding at {altitude:.0f} m: the approach is "
                                                      f"taken ({ahead})")
            here = self.c._here(self.c.vehicle(ac))
            self.send(ac, [ac.profile.set_mode(ac.spec.sysid, ac.profile.loiter_mode),
                           *ac.profile.change_altitude(ac.spec.sysid, altitude, here)],
                      lambda ac=ac: self._retry_hold(ac))
        for name in decision.cleared:
            ac = self.c.state.aircraft[name]
            assert ac.profile is not None
            ac.holding, ac.landing = False, True
            self.c.timeline.add(now, "landing", name, "cleared to land: landing sequence commanded")
            self.send(ac, ac.profile.land(ac.spec.sysid), lambda ac=ac: self._retry_clearance(ac))
