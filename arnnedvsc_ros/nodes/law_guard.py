"""The controller's guard on its law: a step that raises or whose output is not finite
resets the law (the next sample starts from rest), is logged (at most once a second) and
counted (``law_resets``); one again within RECOVERY_S of computed samples after its reset is
"not recovering" (``law_failing``) until it has run RECOVERY_S clean.

A mixin of nodes/controller.py (it steps the node's HoldRecovery and bumps its counters).
"""

from __future__ import annotations

import math
import time

import numpy as np

from arnnedvsc_ros.core.loops.hold_recovery import NO_REFERENCE

# a law reset again within this much of computed samples after its last one is not recovering
RECOVERY_S = 1.0
FAILED = object()  # _step_law: the law failed and was reset


class LawGuard:
    """The law's step through HoldRecovery, and its reset when it fails."""

    def _step_law(self, ns: int, y: np.ndarray, answer: bool):
        """Sample ns through HoldRecovery: the law's output; None if it coasted (the robot
        held); NO_REFERENCE; FAILED (the law reset, said and counted) if it raised or its
        output is not finite."""
        k = self._k_of(ns)
        try:
            out = self.rec.sample(k, y, self._rows_at(ns, k), answer)
            if out is None or out is NO_REFERENCE:
                return out
            bad = _non_finite(out)
        except Exception as exc:
            bad = f"{type(exc).__name__}: {exc}"
        if bad is not None:
            self._reset_law(bad)
            return FAILED
        if self._since_reset is not None:
            self._since_reset += 1
            if self._since_reset >= RECOVERY_S / self.h:
                self.law_failing = False
        return out

    def _reset_law(self, why: str) -> None:
        """The law failed or its state is no longer finite: it must not stay poisoned. Reset it
        (the next sample starts from rest), say so (at most once a second) and count it."""
        self.errors += 1
        self.law_resets += 1
        self.law.reset()
        after = self._since_reset
        again = after is not None and after < RECOVERY_S / self.h
        news = again and not self.law_failing  # said at once, whatever the throttle
        if again:
            self.repeat_resets += 1
            self.law_failing = True
        self._since_reset = 0
        now = time.monotonic_ns()
        if news or now - self._reset_logged_ns > 1_000_000_000:
            self._reset_logged_ns = now
            self.get_logger().error(
                f"control law failed ({why}): law reset, 0 V for this sample, resuming "
                f"(law_resets {self.law_resets})" + (
                    f"; non-finite again {after} samples after its last reset: not "
                    "recovering" if again else ""))


def _non_finite(out) -> str | None:
    """What in a step's output is not finite (the law's state shows in S, U_eq and the
    weight norms; U alone may look fine after saturation)."""
    try:  # one sum of the lot (~1 us, np.isfinite four times ~30): finite unless one is not
        if len(out.u) == 2 and math.isfinite(math.fsum(
                out.u.tolist() + out.u_eq.tolist() + out.s.tolist() + out.w_norms.tolist())):
            return None
    except (AttributeError, TypeError, ValueError, OverflowError):
        pass  # not arrays, or an overflow: the check by name below
    for name in ("u", "u_eq", "s", "w_norms"):
        a = np.asarray(getattr(out, name), dtype=float)
        if not np.all(np.isfinite(a)):
            return f"non-finite {name} {a.tolist()}"
    if len(out.u) != 2:
        return f"command of length {len(out.u)}"
    return None
