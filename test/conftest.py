"""Fixtures shared by the tests that start processes."""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Iterator

import pytest


@pytest.fixture(scope="session", autouse=True)
def warm_kernels() -> None:
    """Compile the numba kernels (or load them from the cache) once, before any test starts
    node processes: otherwise parallel nodes would each compile them at the same time."""
    from arnnedvsc_ros import warmup

    warmup.warm_kernels()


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
