"""A planner Hub that answers every command at once, for controller tests
without sockets: it records what was sent and fails the commands it is
told to."""
from __future__ import annotations

from planner.link.command_client import CommandOutcome, CommandResult
from planner.link.hub import Hub


class ScriptedHub(Hub):
    """Accepts every command but the first `failures[command]` of each kind
    (TIMEOUT, as a lossy link would)."""

    def __init__(self, clock, failures: dict[int, int] | None = None) -> None:
        super().__init__(clock)
        self.failures = dict(failures or {})
        self.sent: list[tuple[int, int, tuple]] = []     # (sysid, command, params)

    async def run(self, txn):
        self.sent.append((txn.target_system, txn.command, tuple(txn.params)))
        failed = self.failures.get(txn.command, 0) > 0
        if failed:
            self.failures[txn.command] -= 1
        return CommandOutcome(txn.command, CommandResult.TIMEOUT if failed else CommandResult.ACCEPTED, 1)
