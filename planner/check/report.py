"""The checker's verdicts: one result per named check, PASS, FAIL or SKIP,
with what was sent and what came back for every FAIL, as a table for people
and as JSON for machines."""
from __future__ import annotations

import enum
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path


class Status(str, enum.Enum):
    PASS = "PASS"
    FAIL = "FAIL"
    SKIP = "SKIP"


@dataclass
class CheckResult:
    name: str
    group: str
    status: Status
    required: bool
    summary: str
    evidence: list[str] = field(default_factory=list)
    started: float = 0.0       # checker mission seconds since the run began
    duration: float = 0.0

    @property
    def failed_required(self) -> bool:
        return self.status is Status.FAIL and self.required


@dataclass
class Report:
    target: str
    sysid: int
    speedup: float
    vehicle: str = ""          # "ArduPlane (autopilot 3, type 1)" once known
    results: list[CheckResult] = field(default_factory=list)
    restored: list[str] = field(default_factory=list)   # what was put back at the end
    interrupted: bool = False

    def add(self, result: CheckResult) -> None:
        self.results.append(result)

    def get(self, name: str) -> CheckResult | None:
        return next((r for r in self.results if r.name == name), None)

    @property
    def ok(self) -> bool:
        """Exit 0 only if no required check failed and the run was not cut short."""
        return not self.interrupted and not any(r.failed_required for r in self.results)

    def counts(self) -> dict[str, int]:
        return {s.value: sum(1 for r in self.results if r.status is s) for s in Status}

    def table(self) -> str:
        width = max([len(r.name) for r in self.results] + [5])
        lines = [f"MAVLink conformance of {self.target} sysid {self.sysid}"
                 + (f": {self.vehicle}" if self.vehicle else "")
                 + (f" (checker clock x{self.speedup:g})" if self.speedup != 1 else ""),
                 f"{'check':<{width}}  result  summary"]
        for r in self.results:
            mark = r.status.value if r.required or r.status is not Status.FAIL else "fail*"
            lines.append(f"{r.name:<{width}}  {mark:<6}  {r.summary}")
            if r.status is Status.FAIL:
                lines += [f"{'':<{width}}          | {e}" for e in r.evidence]
        c = self.counts()
        lines.append(f"{c['PASS']} passed, {c['FAIL']} failed, {c['SKIP']} skipped"
                     + ("; fail* = advisory, does not change the exit status"
                        if any(r.status is Status.FAIL and not r.required for r in self.results) else ""))
        if self.restored:
            lines.append("restored: " + "; ".join(self.restored))
        if self.interrupted:
            lines.append("interrupted: the remaining checks did not run")
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {"target": self.target, "sysid": self.sysid, "speedup": self.speedup,
                "vehicle": self.vehicle, "ok": self.ok, "interrupted": self.interrupted,
                "counts": self.counts(), "restored": self.restored,
                "checks": [{**asdict(r), "status": r.status.value} for r in self.results]}

    def write_json(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=2) + "\n")
