"""Velocity, acceleration, deceleration and jerk limits of one commanded rate (cmd_vel's
linear.x or angular.z), with diff_drive_controller's parameter meanings.

One step from the last two outputs v0 = v(k-1), v1 = v(k-2) towards the target r over dt:

    r'  = clip(r, -v_max, v_max)                          (max_velocity)
    a0  = (v0 - v1) / dt,  a = (r' - v0) / dt
    a   = clip(a, a0 - j_max dt, a0 + j_max dt)           (max_jerk)
    a   = clip(a, -a_lim, a_lim),  a_lim = max_acceleration while |v| grows
                                         = max_deceleration while it falls (braking)
    a   = sign(a) min(|a|, sqrt(2 j_max |r' - v0|))       (towards r': ease in at the jerk)
    v   = v0 + a dt, never past r' (no overshoot of the target)

A limit of 0 is no limit. The output never passes the target, so braking to 0 ends at 0;
with a jerk limit the acceleration eases to 0 on the way in (what is left of it at the
landing is at most sqrt(2 j |r - v0|) of the last step's gap, about j dt). Pure Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class AxisLimits:
    """The four limits of one axis; 0 = none."""

    max_velocity: float = 0.0
    max_acceleration: float = 0.0
    max_deceleration: float = 0.0
    max_jerk: float = 0.0

    def braking_time(self, speed: float) -> float:
        """Upper bound of the time from |speed| to 0 under these limits (0 without a
        deceleration limit): |v|/d, plus d/j for the jerk-limited rise of the deceleration."""
        d = self.max_deceleration
        if d <= 0.0:
            return 0.0
        return abs(speed) / d + (d / self.max_jerk if self.max_jerk > 0.0 else 0.0)


def _clip(x: float, lim: float) -> float:
    return x if lim <= 0.0 else max(-lim, min(lim, x))


def limit_step(target: float, v0: float, v1: float, dt: float, lim: AxisLimits) -> float:
    """The limited rate after one step of dt (the module docstring)."""
    r = _clip(target, lim.max_velocity)
    if dt <= 0.0:
        return v0
    a = (r - v0) / dt
    if lim.max_jerk > 0.0:
        a0 = (v0 - v1) / dt
        a = a0 + _clip(a - a0, lim.max_jerk * dt)
        # ease into the target: an acceleration that can still fall to 0 at the jerk limit
        # before the target is reached, |a| <= sqrt(2 j |r - v0|) (else the landing on the
        # target would drop it to 0 at once: a voltage step)
        gap = r - v0
        if a * gap > 0.0:
            a = math.copysign(min(abs(a), math.sqrt(2.0 * lim.max_jerk * abs(gap))), a)
    growing = (v0 == 0.0 and a != 0.0) or (v0 * a > 0.0)
    a = _clip(a, lim.max_acceleration if growing else lim.max_deceleration)
    v = v0 + a * dt
    if (v - r) * (v0 - r) < 0.0 or math.isclose(v, r, rel_tol=0.0, abs_tol=1e-12):
        return r  # reached or passed the target this step: land on it
    return v


class SpeedLimiter:
    """Limits of both axes with their state: ``step(v, w, dt)`` -> the limited (v, w)."""

    def __init__(self, linear: AxisLimits, angular: AxisLimits) -> None:
        self.limits = (linear, angular)
        self.reset()

    def reset(self, v: float = 0.0, w: float = 0.0) -> None:
        """Start from the rates (v, w), at rest by default (no acceleration)."""
        self._last = [v, w]
        self._before = [v, w]

    @property
    def output(self) -> tuple[float, float]:
        return self._last[0], self._last[1]

    def step(self, v: float, w: float, dt: float) -> tuple[float, float]:
        out = [limit_step(t, self._last[i], self._before[i], dt, self.limits[i])
               for i, t in enumerate((v, w))]
        self._before, self._last = self._last, out
        return out[0], out[1]

    def preview(self, v: float, w: float, dt: float, n: int) -> list[tuple[float, float]]:
        """The next n limited outputs towards a target held at (v, w), the state untouched:
        the reference ahead that the law needs (Y_d(k+1..k+n))."""
        last, before = list(self._last), list(self._before)
        rows = []
        for _ in range(n):
            out = [limit_step(t, last[i], before[i], dt, self.limits[i])
                   for i, t in enumerate((v, w))]
            before, last = last, out
            rows.append((out[0], out[1]))
        return rows
