"""cmd_vel as the law's reference: the stamp rule, the timeout and the limits.

diff_drive_controller's rules (Jazzy), kept here:

* a command stamped 0 is stamped with the time it arrived; one already older than the
  timeout when it arrives is ignored (counted); a non-finite one is ignored;
* a command older than the timeout (by its stamp) brakes: the target becomes 0, and the
  limiter brings the rates there within its deceleration (and jerk) limits, never in a jump;
* every rate the law sees passes the limiter (core/loops/speed_limiter.py).

The law needs Y_d(k..k+n): the limited rate now and its next n steps towards the target held,
which is what the limiter will give if no new command comes (``rows``). Pure Python; times
are integer nanoseconds of one clock (the node's ROS clock).
"""

from __future__ import annotations

import math

from arnnedvsc_ros.core.loops.speed_limiter import AxisLimits, SpeedLimiter


class CmdVelReference:
    def __init__(self, linear: AxisLimits, angular: AxisLimits, timeout_s: float) -> None:
        self.limiter = SpeedLimiter(linear, angular)
        self.timeout_ns = int(timeout_s * 1e9)
        self.target = (0.0, 0.0)
        self.stamp_ns: int | None = None
        self.ignored_stale = self.ignored_bad = self.accepted = self.timeouts = 0
        self.timed_out = True  # no command yet: brake (stand still)

    def command(self, v: float, w: float, stamp_ns: int, now_ns: int) -> bool:
        """A cmd_vel message; False (counted) if the stamp rule or a non-finite rate drops it."""
        if not (math.isfinite(v) and math.isfinite(w)):
            self.ignored_bad += 1
            return False
        stamp = now_ns if stamp_ns == 0 else stamp_ns
        if self.timeout_ns > 0 and now_ns - stamp >= self.timeout_ns:
            self.ignored_stale += 1
            return False
        if self.stamp_ns is not None and stamp < self.stamp_ns:
            self.ignored_stale += 1  # older than the command in force
            return False
        self.target, self.stamp_ns = (float(v), float(w)), stamp
        self.timed_out = False
        self.accepted += 1
        return True

    def _target(self, now_ns: int) -> tuple[float, float]:
        if self.stamp_ns is None:
            return 0.0, 0.0
        if self.timeout_ns > 0 and now_ns - self.stamp_ns > self.timeout_ns:
            if not self.timed_out:
                self.timed_out = True
                self.timeouts += 1
            return 0.0, 0.0
        return self.target

    def step(self, now_ns: int, dt: float) -> tuple[float, float]:
        """The limited (v, w) for now (one limiter step of dt)."""
        v, w = self._target(now_ns)
        return self.limiter.step(v, w, dt)

    def rows(self, now_ns: int, dt: float, n: int) -> list[tuple[float, float]]:
        """Y_d(k..k+n): the limited rate this step, then n more towards the same target."""
        first = self.step(now_ns, dt)
        v, w = self._target(now_ns)
        return [first, *self.limiter.preview(v, w, dt, n)]

    def ahead(self, now_ns: int, dt: float, n: int) -> tuple[float, float]:
        """The limited rate n steps after this one (after :meth:`rows` or :meth:`step`)
        towards the target in force."""
        v, w = self._target(now_ns)
        return self.limiter.preview(v, w, dt, n)[-1]

    def at_rest(self) -> bool:
        """The target and the limited rates are 0 (nothing to track)."""
        return self._target_is_zero() and self.limiter.output == (0.0, 0.0)

    def _target_is_zero(self) -> bool:
        return self.timed_out or self.target == (0.0, 0.0)

    def reset(self) -> None:
        self.limiter.reset()
        self.target, self.stamp_ns, self.timed_out = (0.0, 0.0), None, True
