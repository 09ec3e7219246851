"""Fixtures shared by the tests that start processes."""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Iterator

import pytest


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen]]:
    """Processes a test starts (each in its own group); all are SIGKILLed at teardown."""
    started: list[subprocess.Popen] = []
    yield started
    for p in started:  # every process of the test, whatever happened
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
