"""The plant simulator's counters and /diagnostics: timing percentiles, late periods,
command counts, "falling behind", and who else commands the motors.

A mixin of nodes/plant_simulator.py (the node's own state is read in place: the counters are
bumped on its hot path, so they stay plain attributes).
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from arnnedvsc_ros.core.simulation.events import format_spans
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import status
from arnnedvsc_ros.nodes.plant_guard import foreign_publishers
from arnnedvsc_ros.nodes.stats import Samples

STATS_WINDOW = 4000  # periodic diagnostics: percentiles over the newest samples only
# /diagnostics warns "falling behind" when, over the last second, more than this fraction
# of the ticks were late or the sample clock lost more than this on wall time
BEHIND_LATE_FRACTION = 0.05
BEHIND_LAG_S = 0.02


class PlantDiagnostics:
    """Counters and /diagnostics of PlantSimulator."""

    def _init_statistics(self) -> None:
        """The counters (bumped by the node), zero before the first sample."""
        self.dropped = self.clipped = self.resends = 0
        self.lost_commands = 0  # what the middleware reports lost (a flood, a slow tick)
        self.late = self.missed = self.late_replies = self.commands = 0
        # bounded: a list of every sample grew the RSS by ~16 kB per simulated second
        self.periods = Samples(STATS_WINDOW)
        self.latencies = Samples(STATS_WINDOW)
        self.lag_s = self.lag_max_s = 0.0  # real time: wall time - the sample's stamp
        self._prev_diag = (0, 0, 0.0)  # ticks, late periods, lag at the last diagnostics
        self.falling_behind = False

    def timing(self, window: bool = True) -> dict:
        """Timing and counters; percentiles over the newest samples (``window``) or the whole
        run."""
        n_ticks = max(len(self.periods), 1)
        per, lat, whole = self.periods, self.latencies, not window
        wall = (self._wall_end if self.finished else time.perf_counter()) - self._wall_start
        return {
            "steps": self.k,
            "sim_time": self.k * self.h,
            "finished": int(self.finished),
            "late_periods": self.late,
            "late_fraction": self.late / n_ticks if len(self.periods) else 0.0,
            "missed_deadlines": self.missed,
            "period_p50_ms": per.percentile_ms(50, whole),
            "period_p99_ms": per.percentile_ms(99, whole),
            "period_max_ms": per.max_ms(),
            "latency_p50_ms": lat.percentile_ms(50, whole),
            "latency_p99_ms": lat.percentile_ms(99, whole),
            "latency_max_ms": lat.max_ms(),
            "realtime_factor": (self.k * self.h / wall) if self.started and wall > 0
            else math.nan,
            "clock_lag_s": self.lag_s if not self.lockstep else math.nan,
            "clock_lag_max_s": self.lag_max_s if not self.lockstep else math.nan,
            "falling_behind": int(self.falling_behind),
            "commands": self.commands,
            "dropped_commands": self.dropped,
            "lost_commands": self.lost_commands,
            "late_replies": self.late_replies,
            "clipped_commands": self.clipped,
            "command_timeouts": self.driver.timeouts,
            "command_timeout_spans": format_spans(self.driver.spans, self.k),
            "resends": self.resends,
            "compute_delay": self.compute_delay,
            # REP-103 order, as on the wire
            "u_l": float(self.u_applied[1]),
            "u_r": float(self.u_applied[0]),
            "timed_out": int(self.driver.timed_out),
            "rejected_parameter_changes": self.live.rejected,
            "accepted_parameter_changes": self.live.accepted,
            "command_publishers": self.command_publishers,
            "shared_commands": self.shared_commands,
            "foreign_command_publishers": ",".join(self._foreign) or "none",
        }

    def _check_behind(self) -> str:
        """Real time, once a second: is the loop falling behind (many late ticks in the last
        second, or the sample clock losing ground on wall time)? Returns the reason or ''."""
        ticks, late, lag = len(self.periods), self.late, self.lag_s
        t0, l0, g0 = self._prev_diag
        self._prev_diag = (ticks, late, lag)
        # (not before a second of ticks to compare with: start-up is not "behind")
        if self.lockstep or not self.started or self.finished or ticks <= t0 or t0 == 0:
            self.falling_behind = False
            return ""
        frac = (late - l0) / (ticks - t0)
        lost = lag - g0
        self.falling_behind = frac > BEHIND_LATE_FRACTION or lost > BEHIND_LAG_S
        return (f"falling behind: {100 * frac:.1f} % late periods, sample clock "
                f"{lag:.2f} s behind wall time" if self.falling_behind else "")

    def _check_commanders(self) -> None:
        """Who publishes motor_voltages (rclpy gives no sender per message: the graph,
        once a second); a new stranger is logged once, naming it."""
        infos = self.get_publishers_info_by_topic(self.cmd_sub.topic_name)
        self.command_publishers = len(infos)
        foreign = foreign_publishers(self, wire.MOTOR_VOLTAGES, {self._controller})
        if foreign != self._foreign and foreign:
            self.get_logger().warning(
                f"motor_voltages has {len(infos)} publishers; not {self._controller}: "
                f"{', '.join(foreign)} (their commands are applied and counted as shared)")
        self._foreign = foreign

    def _publish_diagnostics(self) -> None:
        self._check_commanders()
        # while running: over the newest samples (cheap; one callback, not a stall);
        # at the end: over the whole run
        behind = self._check_behind()
        t = self.timing(window=not self.finished)
        level = DiagnosticStatus.WARN if (t["timed_out"] or t["dropped_commands"] or behind) \
            else DiagnosticStatus.OK
        msg = "finished" if self.finished else ("running" if self.started else "waiting")
        if behind:
            msg = f"running, {behind}"
            self.get_logger().warning(behind, throttle_duration_sec=10.0)
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status(self, msg, t, level)]
        self.diag_pub.publish(arr)
