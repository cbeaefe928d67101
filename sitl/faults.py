"""Protocol faults, for testing MAVLink checkers and clients only.

`python -m sitl --protocol-fault NAME` (repeatable) makes every vehicle of
the process break the protocol in one named, deliberate way; all are off by
default and nothing else in the SITL changes with them. Each fault is a bug
real firmware has been known to have:

- skip-item-request: during a mission upload of 3 or more items, never ask
  for item 1 (item 0 is stored twice) and still answer ACCEPTED;
- wrong-seq: answer a request for mission item N >= 1 with the right item
  numbered N + 1;
- wrong-ack-result: answer a command it has no handler for ACCEPTED instead
  of UNSUPPORTED;
- missing-capability: claim MISSION_RALLY in AUTOPILOT_VERSION (as always)
  but refuse every rally transfer with MAV_MISSION_UNSUPPORTED;
- lying-param-count: announce one parameter more in param_count than it has.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

NAMES = ("skip-item-request", "wrong-seq", "wrong-ack-result", "missing-capability", "lying-param-count")


@dataclass
class ProtocolFaults:
    skip_item_request: bool = False
    wrong_seq: bool = False
    wrong_ack_result: bool = False
    missing_capability: bool = False
    lying_param_count: bool = False

    def enable(self, name: str) -> None:
        if name not in NAMES:
            raise ValueError(f"unknown --protocol-fault {name!r} (known: {', '.join(NAMES)})")
        setattr(self, name.replace("-", "_"), True)

    def active(self) -> list[str]:
        return [f.name.replace("_", "-") for f in fields(self) if getattr(self, f.name)]


# Process-wide, like the command line that sets it; read at the few places a fault acts.
FAULTS = ProtocolFaults()
