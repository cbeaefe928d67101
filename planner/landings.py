"""Landing sequencing at the field: one fixed wing on the approach at a time.

Every fixed wing lands at home through its mission's landing sequence
(DO_LAND_START, the approach, NAV_LAND), so two sent to land at once fly
the same approach together and one on final cannot get out of the other's
way (the soak, seed 100177: 4.7 m apart). As a tower does, the planner
clears one plane at a time; a plane that must land while the approach is
taken holds: it circles where it is, at a holding altitude of its own,
holding altitudes stacked `step` apart (at least TCAS's 2 x ALIM, so two
holders circling close by raise no alert), and is cleared once the plane
before it is on the ground. A battery that is failing goes before an
operator's landing; ties go in the order asked.

A plane that lands on its own (its battery failsafe) cannot be held: it
takes the approach as it is heard coming down, and the others wait for it.
Multirotors land where they stand (ArduCopter LAND, PX4 NAV_LAND at NaN
lat/lon) and never use the approach, so they are not sequenced here.

Pure: the controller says who asked, who lands on its own and who is still
airborne, and carries out the decisions."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class LandingRequest:
    name: str
    urgent: bool      # battery failing or too low for the task: before the operator's
    since: float      # mission time asked


@dataclass(frozen=True)
class LandingDecision:
    cleared: tuple[str, ...] = ()                       # land now
    holds: tuple[tuple[str, float], ...] = ()           # newly told to hold: (name, altitude)


@dataclass
class LandingSequence:
    """The field's landing order. `base` is the lowest holding altitude,
    `step` the spacing of the stack, `ceiling` the highest one allowed."""

    base: float
    step: float
    ceiling: float
    waiting: dict[str, LandingRequest] = field(default_factory=dict)
    slots: dict[str, int] = field(default_factory=dict)      # holder -> its stack level
    on_approach: set[str] = field(default_factory=set)       # cleared or landing on its own

    def hold_altitude(self, slot: int) -> float:
        top = max(0, int((self.ceiling - self.base) // self.step))
        return self.base + min(slot, top) * self.step

    def request(self, name: str, urgent: bool, now: float) -> None:
        """`name` must land (an urgent request upgrades a waiting one)."""
        if name in self.on_approach:
            return
        old = self.waiting.get(name)
        if old is None or (urgent and not old.urgent):
            self.waiting[name] = LandingRequest(name, urgent or (old is not None and old.urgent),
                                                old.since if old is not None else now)

    def landing_alone(self, name: str) -> None:
        """`name` is coming down by itself (its failsafe): it has the approach."""
        self.waiting.pop(name, None)
        self.slots.pop(name, None)
        self.on_approach.add(name)

    def forget(self, name: str) -> None:
        """`name` no longer lands (revived, lost): out of the sequence."""
        self.waiting.pop(name, None)
        self.slots.pop(name, None)
        self.on_approach.discard(name)

    def holding(self, name: str) -> bool:
        return name in self.slots

    def step_once(self, airborne: dict[str, bool]) -> LandingDecision:
        """One look: who has landed (frees the approach), who is cleared
        next, and who must hold. `airborne` maps every sequenced aircraft
        to whether it is still in the air."""
        for name in [n for n in self.on_approach if not airborne.get(n, False)]:
            self.on_approach.discard(name)            # on the ground: the approach is free
        for name in [n for n in self.waiting if not airborne.get(n, True)]:
            self.forget(name)                         # already down: nothing to sequence
        order = sorted(self.waiting.values(), key=lambda r: (not r.urgent, r.since, r.name))
        cleared: list[str] = []
        if not self.on_approach and order:
            first = order.pop(0)
            del self.waiting[first.name]
            self.slots.pop(first.name, None)
            self.on_approach.add(first.name)
            cleared.append(first.name)
        holds = []
        for r in order:
            if r.name not in self.slots:
                used = set(self.slots.values())
                slot = next(i for i in range(len(self.slots) + 1) if i not in used)
                self.slots[r.name] = slot
                holds.append((r.name, self.hold_altitude(slot)))
        return LandingDecision(tuple(cleared), tuple(holds))
