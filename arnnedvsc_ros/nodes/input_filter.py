"""The controller's plausibility filter, without rclpy: a wheel state or a reference sample
beyond what the motors could give (``params.plausible_*``; NaN too) is dropped before it
reaches the law."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.nodes import wire


class InputFilter:
    """Parses and bounds the law's inputs; :meth:`update` takes a live change."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self.joints = (values["left_wheel_names"][0], values["right_wheel_names"][0])
        self.update(values)

    def update(self, values: Mapping[str, Any]) -> None:
        self.geom = (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
        self.v_max, self.w_max = params.plausible_body_rates(values)
        self.wheel_max = params.plausible_wheel_rate(values)

    def reference_ok(self, v: float, w: float) -> bool:
        return abs(v) <= self.v_max and abs(w) <= self.w_max  # NaN fails this too

    def state(self, names: Sequence[str], velocity: Sequence[float]) -> np.ndarray | None:
        """[v, w] of a JointState's wheel rates (named joints, or two unnamed in REP-103
        order); None if malformed or implausible."""
        if len(velocity) < 2:
            return None
        jl, jr = self.joints
        if len(names) == len(velocity) and jl in names and jr in names:
            left, right = velocity[names.index(jl)], velocity[names.index(jr)]
        elif len(velocity) == 2 and not names:
            left, right = velocity[0], velocity[1]
        else:
            return None
        if not (abs(left) <= self.wheel_max and abs(right) <= self.wheel_max):  # and NaN
            return None
        return wire.body_rates(left, right, *self.geom)
