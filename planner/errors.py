"""Errors the planner reports to its user.

Every error that is the user's doing (a bad file, a bad argument) derives
from :class:`MavcoopError`, so the command line can print it as a message
instead of a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass


class MavcoopError(Exception):
    """Base of every error caused by bad input rather than by a bug."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong in an input file, located like a compiler message.

    ``line`` is 1-based; 0 means the problem concerns the file as a whole
    (it cannot be read, it is empty), so editors and CI annotators that parse
    ``FILE:LINE: message`` still work.
    """

    file: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.message}"


class MissionFileError(MavcoopError):
    """A mission file is unusable; carries every problem found in one pass,
    so the user fixes them all at once instead of one run per mistake."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    def __str__(self) -> str:
        return "\n".join(str(p) for p in self.problems)
