"""The one place a tune turns parameter sets into metrics.

``evaluate_runs`` takes a batch of tasks (what :func:`arnnedvsc_ros.sweep.execute.run_one`
takes: ``values``, a full validated parameter set, plus the labels ``key``, ``scenario``,
``controller``, ``set``, ``seed``, ``drawn``) and returns one record per task, in order
(``status``, ``metrics``, ``error``, the labels). A tune hands it one scenario's seeds at a
time, so a batched fast path can replace the body without any change to the tuner.
"""

from __future__ import annotations

from typing import Any


def evaluate_runs(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run every task; a failing run is a record with ``status`` diverged/error, never an
    exception."""
    from arnnedvsc_ros.sweep.execute import run_one

    return [run_one(t) for t in tasks]
