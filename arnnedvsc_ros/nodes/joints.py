"""ros2_control's side of the wire, without rclpy: wheel rates out of a JointState and the
law's voltages into a forward_command_controller's Float64MultiArray (REP-103 order).

The law's pair is in core's (the paper's) wheel order; ``topics.paper_order`` is the one
conversion, used here and nowhere else in the hardware path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from arnnedvsc_ros import topics


class WheelFeedback:
    """(left, right) wheel rates [rad/s] from successive JointStates: the mean of each side's
    joints' velocities, or their positions differenced over the states' own stamps."""

    def __init__(self, left: Sequence[str], right: Sequence[str], feedback: str) -> None:
        self.left, self.right = list(left), list(right)
        self.positions = feedback == "position"
        self._last: tuple[int, float, float] | None = None  # stamp, left, right position

    def _side(self, names: Sequence[str], values: Sequence[float], side: list[str]
              ) -> float | None:
        if len(values) != len(names):
            return None
        idx = [names.index(j) for j in side if j in names]
        if len(idx) != len(side):
            return None
        return sum(values[i] for i in idx) / len(idx)

    def rates(self, names: Sequence[str], position: Sequence[float],
              velocity: Sequence[float], stamp_ns: int) -> tuple[float, float] | None:
        """The wheel rates of this state; None if it lacks a joint, is not finite, or (from
        positions) is the first one or not newer than the last."""
        names = list(names)
        if not self.positions:
            lr = self._side(names, velocity, self.left), self._side(names, velocity, self.right)
            if None in lr or not all(math.isfinite(x) for x in lr):
                return None
            return lr[0], lr[1]
        pl, pr = self._side(names, position, self.left), self._side(names, position, self.right)
        if pl is None or pr is None or not (math.isfinite(pl) and math.isfinite(pr)):
            return None
        last, self._last = self._last, (stamp_ns, pl, pr)
        if last is None or stamp_ns <= last[0]:
            return None
        dt = (stamp_ns - last[0]) * 1e-9
        return (pl - last[1]) / dt, (pr - last[2]) / dt

    def angles(self, names: Sequence[str], position: Sequence[float]
               ) -> tuple[float, float] | None:
        """The mean (left, right) wheel angle of this state, None if a joint is missing."""
        names = list(names)
        pl, pr = self._side(names, position, self.left), self._side(names, position, self.right)
        if pl is None or pr is None or not (math.isfinite(pl) and math.isfinite(pr)):
            return None
        return pl, pr


class CommandMap:
    """The law's (core-order) voltages -> one value per forward_command_controller joint."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        left = set(values["left_wheel_names"])
        self.joints = list(values["hardware.command_joints"])
        self.is_left = [j in left for j in self.joints]
        self.scale = values["hardware.command_scale"]
        self.limit = values["hardware.command_limit"]

    def values(self, u_core: Sequence[float]) -> list[float]:
        ul, ur = topics.wire_order((float(u_core[0]), float(u_core[1])))
        out = [(ul if lt else ur) * self.scale for lt in self.is_left]
        if self.limit > 0.0:
            out = [max(-self.limit, min(self.limit, x)) for x in out]
        return out

    def volts(self, data: Sequence[float]) -> tuple[float, float] | None:
        """The inverse (for the fake robot): the core-order voltages of a command, or None if
        it has the wrong length or a non-finite value."""
        if len(data) != len(self.joints) or not all(math.isfinite(x) for x in data):
            return None
        left = [x for x, lt in zip(data, self.is_left, strict=True) if lt]
        right = [x for x, lt in zip(data, self.is_left, strict=True) if not lt]
        if not left or not right:
            return None
        ul, ur = sum(left) / len(left) / self.scale, sum(right) / len(right) / self.scale
        return topics.paper_order((ul, ur))
