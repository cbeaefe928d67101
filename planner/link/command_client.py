"""Client side of the MAVLink command microservice.

`CommandTransaction` sends a COMMAND_LONG (or COMMAND_INT for positional
commands), resends with an incremented `confirmation` until a COMMAND_ACK for
that command arrives, and waits longer after IN_PROGRESS, as MAVSDK does.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from .wire import MAV, enum_name

ACK_TIMEOUT = 1.0        # mission seconds before a resend
IN_PROGRESS_TIMEOUT = 5.0
# MAVSDK gives up after 3 resends. On a link that loses 30 % each way a round
# trip fails half the time, so 4 attempts still fail 1 command in 15; 6 (the
# mission protocol's 5 retries, mavlink.md) fail 1 in 60, and a command the
# planner gives up on costs a whole re-plan.
MAX_RETRIES = 5


class CommandResult(enum.Enum):
    ACCEPTED = MAV.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = MAV.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = MAV.MAV_RESULT_DENIED
    UNSUPPORTED = MAV.MAV_RESULT_UNSUPPORTED
    FAILED = MAV.MAV_RESULT_FAILED
    IN_PROGRESS = MAV.MAV_RESULT_IN_PROGRESS
    CANCELLED = 6   # MAV_RESULT_CANCELLED, newer than this pymavlink
    TIMEOUT = -1

    @classmethod
    def of(cls, value: int) -> "CommandResult":
        try:
            return cls(value)
        except ValueError:
            return cls.FAILED


@dataclass(frozen=True)
class CommandOutcome:
    command: int
    result: CommandResult
    attempts: int

    @property
    def ok(self) -> bool:
        return self.result is CommandResult.ACCEPTED

    def __str__(self) -> str:
        return f"{enum_name('MAV_CMD', self.command)}: {self.result.name} after {self.attempts} attempt(s)"


class CommandTransaction:
    def __init__(self, target_system: int, target_component: int, command: int,
                 params: tuple[float, ...] = (), *, use_int: bool = False,
                 frame: int = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT) -> None:
        p = tuple(params) + (0.0,) * (7 - len(params))
        if len(p) != 7:
            raise ValueError("a command has at most 7 parameters")
        self.target_system = target_system
        self.target_component = target_component
        self.command = command
        self.params = p
        self.use_int = use_int
        self.frame = frame
        self.attempts = 0
        self.ack_timeout = ACK_TIMEOUT   # mission seconds before a resend (TCAS: one period)
        self.deadline = 0.0
        self.outcome: CommandOutcome | None = None

    @property
    def done(self) -> bool:
        return self.outcome is not None

    def _message(self):
        p = self.params
        if self.use_int:
            # COMMAND_INT: x/y are degE7 integers; it has no confirmation field.
            return MAV.MAVLink_command_int_message(
                self.target_system, self.target_component, self.frame, self.command, 0, 0,
                p[0], p[1], p[2], p[3], int(p[4]), int(p[5]), p[6])
        return MAV.MAVLink_command_long_message(
            self.target_system, self.target_component, self.command,
            min(self.attempts - 1, 255), *p)

    def start(self, now: float) -> list:
        self.attempts = 1
        self.deadline = now + self.ack_timeout
        return [self._message()]

    def handle(self, msg, now: float) -> list:
        if (self.done or msg.get_type() != "COMMAND_ACK" or msg.command != self.command
                or msg.get_srcSystem() != self.target_system
                or (self.target_component and msg.get_srcComponent() != self.target_component)):
            return []
        result = CommandResult.of(msg.result)
        if result is CommandResult.IN_PROGRESS:
            self.deadline = now + IN_PROGRESS_TIMEOUT
            return []
        self.outcome = CommandOutcome(self.command, result, self.attempts)
        return []

    def tick(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        if self.attempts > MAX_RETRIES:
            self.outcome = CommandOutcome(self.command, CommandResult.TIMEOUT, self.attempts)
            return []
        self.attempts += 1
        self.deadline = now + self.ack_timeout
        return [self._message()]
