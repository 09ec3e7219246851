"""Which wire a bag was recorded on: REP-103 (now) or the paper's (before ``topics.WIRE_VERSION``).

Before the change the wheel topics carried the paper's wheel order (its "left" wheel, the
robot's right, first) under the joint names ``topics.PAPER_JOINTS``, and ``odom`` was the
simulator's true pose. Every bag the package writes now carries ``wire: rep103`` in its
``arnnedvsc`` record (``bag.simbag.provenance``). So a bag is of the old wire when its record
says no wire version and either it has a record (ours, from before) or, recorded by
``ros2 bag record`` without one, its wheel_states carry the old joint names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from arnnedvsc_ros import topics


def is_paper_wire(record: Mapping[str, str], wheel_names: Sequence[str]) -> bool:
    """True for a bag recorded before the REP-103 wire (see the module docstring)."""
    if record.get(topics.WIRE_KEY) == topics.WIRE_VERSION:
        return False
    if record.get("parameters"):
        return True  # our own record, written before the wire version was
    return tuple(wheel_names[:2]) == topics.PAPER_JOINTS


def wheel_columns(wheel_names: Sequence[str], values: Mapping[str, object]) -> tuple[int, int]:
    """(left, right) column of a REP-103 wheel_states message: by the recorded
    left_wheel_names/right_wheel_names where the message names them, else (0, 1)."""
    names = list(wheel_names)
    left, right = values["left_wheel_names"][0], values["right_wheel_names"][0]
    if left in names and right in names:
        return names.index(left), names.index(right)
    return 0, 1


def to_wire(pairs: np.ndarray, paper: bool) -> np.ndarray:
    """Per-wheel columns (n, 2) of a bag in the wire's (REP-103) order."""
    return topics.paper_order(pairs) if paper else pairs
