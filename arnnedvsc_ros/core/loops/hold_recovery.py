"""After a hold: the law, its model and the pose loop continue from the measured state, and a
timed path waits for the robot (``controller.hold_recovery``; docs/ros.md, "Overload").

A real-time controller that stalls (a busy machine, no real-time priority) answers some
samples late or not at all; the motor driver applies 0 V once a command is older than
``plant.command_timeout``. Replaying the missed samples through the law afterwards (as if its
commands had been applied) leaves its model and histories on a robot that never got them,
and the timed path has run on: the first answer after the stall banged between the supply
limits, and the pose loop chased the desired point at full voltage for good (issue 20). So
each sample k is one of

* stepped: the law as usual (answered, or unanswered to keep its histories on the grid when
  the robot was not held);
* held (more than the timeout after the last answered sample): the law is not stepped; the
  odometry advances by the measured rates, the path by the robot's own pace
  (``core.references.reference.ReferencePace``);
* the first answer after a hold: the law restarts from the measured Y, its model cruising
  there (``restart``: the input history at the steady input of Y; at the 0 V the robot had,
  the model brakes from Y and the first answers overshoot), then steps. Its reference starts
  at the measured Y too and blends into the path's over ``resume_time``
  (:class:`StartBlend`): a law that inverts its model over
  d = 2 samples asks ~500 V per m/s of error, so a restart on a step of the reference (a
  robot that rolled back 0.2 m/s at 0 V, a path that went on) saturates at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from arnnedvsc_ros.core.references.reference import ReferencePace

MAX_COAST = 4000  # samples coasted through at most in one call
NO_REFERENCE = "no reference"  # sample()'s answer when the reference rows are not available
# Y_d at the given reference times [s since the run's epoch], (len, 2); None: not available
RowsAt = Callable[[np.ndarray], "np.ndarray | None"]


class StartBlend:
    """Y_d + (Y0 - Y_d(k0)) b(k - k0) from a restart at k0 with the measured Y0 on: b falls
    from 1 to 0 as a half cosine over ``time`` (C^1 at both ends), so the reference starts
    where the robot is and joins the path without a step."""

    def __init__(self, h: float, time: float) -> None:
        self.n = max(1, round(time / h))
        self.offset: np.ndarray | None = None
        self.i = 0

    def begin(self, y: np.ndarray, yd0: np.ndarray) -> None:
        self.offset = np.asarray(y[:2], float) - np.asarray(yd0[:2], float)
        self.i = 0

    def apply(self, yd: np.ndarray) -> np.ndarray:
        """The rows Y_d(k..k+p+1) blended (one call per sample; unchanged when not blending)."""
        if self.offset is None:
            return yd
        j = np.minimum(self.i + np.arange(yd.shape[0]), self.n)
        b = 0.5 * (1.0 + np.cos(np.pi * j / self.n))
        out = yd + b[:, None] * self.offset
        self.i += 1
        if self.i >= self.n:
            self.offset = None
        return out


class HoldRecovery:
    """The per-sample decision above around ``law`` (``enabled`` false: every sample steps
    the law on the path's own time, the paper's timing)."""

    def __init__(self, law, h: float, command_timeout: float, resume_time: float,
                 enabled: bool, max_lag: float = math.inf) -> None:
        self.law, self.h, self.enabled = law, h, enabled
        self.offs = law.sample_offsets()
        self.timeout_samples = command_timeout / h
        self.max_lag = max_lag
        self.pace = ReferencePace(h, resume_time, max_lag)
        self.last_yd: np.ndarray | None = None  # the rows of the last step (as the law saw them)
        self.blend = StartBlend(h, resume_time)
        self.last_answered: int | None = None
        self.last_seen: int | None = None
        self.restart_due = False
        self.holds = self.held_samples = self.restarts = 0
        self._v_d = 0.0

    def reset(self) -> None:
        """A new run: nothing answered yet, the path on its own time."""
        self.pace = ReferencePace(self.h, self.pace.resume_time, self.max_lag)
        self.blend.offset = None
        self.last_answered = self.last_seen = None
        self.restart_due = False

    def held(self, k: int) -> bool:
        """Whether the robot had 0 V at sample k (the last answer older than the timeout)."""
        return (self.enabled and self.last_answered is not None
                and k - self.last_answered > self.timeout_samples)

    def rows(self, k: int, rows_at: RowsAt) -> np.ndarray | None:
        """sigma Y_d(k..k+p+1) at the pace's reading (the path's own time when disabled)."""
        raw = rows_at(self.pace.times(k * self.h, self.offs + 1))
        if raw is None:
            return None
        self._v_d = float(raw[0, 0])
        return raw if self.pace.sigma == 1.0 else self.pace.sigma * raw

    def sample(self, k: int, y: np.ndarray, rows_at: RowsAt, answer: bool):
        """Sample k with the measured ``y``: the law's output if it stepped, None if it did
        not (held), or NO_REFERENCE."""
        if self.enabled and self.last_seen is not None:
            # samples never seen: coast on this y (a gap longer than MAX_COAST is a new start
            # more than a stall: its oldest part is skipped)
            for j in range(max(self.last_seen + 1, k - MAX_COAST), k):
                self._coast(j, y, rows_at)
        self.last_seen = k
        held = self.held(k)
        if held and not answer:
            return self._coast(k, y, rows_at)
        if self.enabled:
            self.pace.advance(held, float(y[0]), self._v_d)
        yd = self.rows(k, rows_at)
        if yd is None:
            return NO_REFERENCE
        if self.restart_due or held:
            self.restart_due = False
            self.restarts += 1
            restart = getattr(self.law, "restart", None)
            if restart is not None:
                corr = restart(y, yd0=yd[0])
            else:
                self.law.reset()
                corr = None
            est = getattr(self.law, "estimate", None)
            start = est if est is not None and np.all(np.isfinite(est)) else np.asarray(y)
            # the pose loop's correction joins through the blend, not as a step
            self.blend.begin(start - (0.0 if corr is None else corr), yd[0])
        if self.blend.offset is None:
            self.last_yd = yd
            out = self.law.step(y, yd)
        else:  # the law on the blended rows, the desired pose on the path's own
            path = getattr(self.law, "path_state", None)
            before = path() if path is not None else None
            self.last_yd = self.blend.apply(yd)
            out = self.law.step(y, self.last_yd)
            if before is not None:
                self.law.set_path(before, yd[0])
        if answer:
            self.last_answered = k
        return out

    def _coast(self, k: int, y: np.ndarray, rows_at: RowsAt) -> None:
        if not self.restart_due:
            self.holds += 1
        self.restart_due = True
        self.held_samples += 1
        self.pace.advance(True, float(y[0]), self._v_d)
        yd = self.rows(k, rows_at)
        coast = getattr(self.law, "coast", None)
        if yd is not None and coast is not None:
            coast(y, yd[0])
        return None
