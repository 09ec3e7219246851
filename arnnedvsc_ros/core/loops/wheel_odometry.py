"""Wheel odometry of a differential drive by exact arc integration (REP-103 wheel order).

Over one update the wheels turn by dphi_l, dphi_r [rad]; with radii r_l, r_r and separation L

    ds = (r_l dphi_l + r_r dphi_r) / 2,    dth = (r_r dphi_r - r_l dphi_l) / L,

and, the path over the update being an arc of constant curvature,

    x += ds / dth (sin(th + dth) - sin th),   y -= ds / dth (cos(th + dth) - cos th)

(the straight line ds (cos th, sin th) for dth -> 0; here below 1e-9 rad, the midpoint
form, whose error is O(ds dth^2)). Exact whenever the wheel rates are constant over the
update, whatever its length. The twist is the update's mean: (ds, dth) / dt. Pure Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class WheelGeometry:
    radius: float
    separation: float
    left_radius_multiplier: float = 1.0
    right_radius_multiplier: float = 1.0
    separation_multiplier: float = 1.0


def arc_step(x: float, y: float, th: float, ds: float, dth: float
             ) -> tuple[float, float, float]:
    """(x, y, th) advanced along the arc of length ds that turns by dth."""
    if abs(dth) < 1e-9:
        mid = th + 0.5 * dth
        return x + ds * math.cos(mid), y + ds * math.sin(mid), th + dth
    k = ds / dth
    return (x + k * (math.sin(th + dth) - math.sin(th)),
            y - k * (math.cos(th + dth) - math.cos(th)), th + dth)


class WheelOdometry:
    """Pose (x, y, heading) and twist (v, w) from wheel angles or wheel rates."""

    def __init__(self, geometry: WheelGeometry, pose: tuple[float, float, float] = (0, 0, 0)
                 ) -> None:
        g = geometry
        self.r_l = g.radius * g.left_radius_multiplier
        self.r_r = g.radius * g.right_radius_multiplier
        self.sep = g.separation * g.separation_multiplier
        self.reset(pose)

    def reset(self, pose: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.x, self.y, self.heading = (float(p) for p in pose)
        self.v = self.w = 0.0
        self._angles: tuple[float, float] | None = None
        self.updates = 0

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.heading

    def update_angles(self, left: float, right: float, dt: float) -> None:
        """New wheel angles [rad] (left, right), dt after the last ones (the first call
        only sets the start)."""
        if self._angles is None:
            self._angles = (left, right)
            return
        dl, dr = left - self._angles[0], right - self._angles[1]
        self._angles = (left, right)
        self._advance(self.r_l * dl, self.r_r * dr, dt)

    def update_rates(self, left: float, right: float, dt: float) -> None:
        """Wheel rates [rad/s] (left, right) held over the last dt."""
        self._advance(self.r_l * left * dt, self.r_r * right * dt, dt)

    def update_body(self, v: float, w: float, dt: float) -> None:
        """Body rates (v, w) held over dt (open loop: the command, not the wheels)."""
        self._advance((v - 0.5 * self.sep * w) * dt, (v + 0.5 * self.sep * w) * dt, dt)

    def _advance(self, sl: float, sr: float, dt: float) -> None:
        ds, dth = 0.5 * (sl + sr), (sr - sl) / self.sep
        self.x, self.y, self.heading = arc_step(self.x, self.y, self.heading, ds, dth)
        if dt > 0.0:
            self.v, self.w = ds / dt, dth / dt
        self.updates += 1
