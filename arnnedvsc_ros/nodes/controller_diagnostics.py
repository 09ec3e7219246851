"""The controller node's counters and its /diagnostics status (what was computed, held,
zeroed, dropped, skipped, lost; compute-time percentiles; whether the law keeps failing).

A mixin of nodes/controller.py: the counters are bumped on the node's hot path, so they stay
plain attributes of the node.
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from arnnedvsc_ros.nodes.base import guard_of, status
from arnnedvsc_ros.nodes.law_guard import RECOVERY_S


class ControllerDiagnostics:
    """Counters and /diagnostics of Controller."""

    def _init_counters(self) -> None:
        """Every counter /diagnostics reports, zero before the first sample."""
        self.computed = self.zeroed = self.errors = 0
        self.dropped_states = self.dropped_refs = self.old_states = self.resent = 0
        self.skipped_states = 0
        self.caught_up = 0
        self.misstamped_states = self.misstamped_refs = 0
        self.lost_states = self.lost_refs = 0
        self.law_resets = self.runs = 0
        self.repeat_resets = 0  # resets within RECOVERY_S of computed samples of the last one
        self.compute_us: list[float] = []

    def _diagnostics(self) -> None:
        cu = np.asarray(self.compute_us[-4000:])
        vals = {
            "computed": self.computed, "held": self.hold.held,
            "zeroed": self.zeroed + self.hold.zeroed,
            "errors": self.errors, "dropped_states": self.dropped_states,
            "dropped_references": self.dropped_refs, "old_states": self.old_states,
            "resent": self.resent, "interpolated": self.refs.interpolated,
            "reference_samples": len(self.refs),  # held now (a test waits for its burst)
            "holds": self.rec.holds, "held_samples": self.rec.held_samples,
            "hold_restarts": self.rec.restarts, "reference_lag_s": self.rec.pace.lag,
            "skipped_states": self.skipped_states, "caught_up": self.caught_up,
            "misstamped_states": self.misstamped_states,
            "misstamped_references": self.misstamped_refs,
            "lost_states": self.lost_states, "lost_references": self.lost_refs,
            "law_resets": self.law_resets, "repeat_resets": self.repeat_resets,
            "law_failing": int(self.law_failing), "runs": self.runs,
            "waiting_for_reference": int(self._pending is not None),
            "compute_p50_us": float(np.percentile(cu, 50)) if cu.size else math.nan,
            "compute_p99_us": float(np.percentile(cu, 99)) if cu.size else math.nan,
            "u_l": float(self.u[1]), "u_r": float(self.u[0]),  # REP-103 order
            "rejected_parameter_changes": self.live.rejected,
            "accepted_parameter_changes": self.live.accepted,
            **guard_of(self).counts(),
        }
        level = DiagnosticStatus.WARN if (self.errors or vals["zeroed"] or self.law_resets) \
            else DiagnosticStatus.OK
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        msg = self.kind if not self.law_resets else \
            f"{self.kind}: law reset {self.law_resets}x after a non-finite state"
        if self.law_failing:
            level = DiagnosticStatus.ERROR
            msg = (f"{self.kind}: the law keeps diverging: non-finite again within "
                   f"{RECOVERY_S:g} s of its reset ({self.repeat_resets}x; law reset "
                   f"{self.law_resets}x)")
        arr.status = [status(self, msg, vals, level)]
        self.diag_pub.publish(arr)
