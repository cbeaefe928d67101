"""Shared fixtures."""
from __future__ import annotations

import os

import pytest
from hypothesis import settings

from .support import Processes

# The suite runs the property tests on a fixed sequence of examples, so a
# merge is judged on the same cases every time. MAVCOOP_FUZZ_RANDOM=1 (with
# a larger MAVCOOP_FUZZ_EXAMPLES) explores new ones; what it finds becomes an
# @example.
settings.register_profile("mavcoop", derandomize=os.environ.get("MAVCOOP_FUZZ_RANDOM") != "1",
                          print_blob=True)
settings.load_profile("mavcoop")


@pytest.fixture
def processes():
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()
