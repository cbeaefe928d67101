"""Shared fixtures."""
from __future__ import annotations

import pytest

from .support import Processes


@pytest.fixture
def processes():
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()
