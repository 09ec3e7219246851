"""The simulated motor driver's command timeout, without rclpy (plant_simulator's).

The driver applies 0 V once no command has come for ``plant.command_timeout`` of wall time,
until one comes again. Its timeout is a timer of its own, as a driver's is: when the plant
process itself was stopped past it (the last tick and the last command both older than the
timeout), the first sample after gets 0 V, whether the executor takes the commands queued
meanwhile or the overdue tick first; the queued commands act from the next sample.

Each 0 V stretch is kept as its [first, end) samples (the first ``TIMEOUT_SPANS``; the count
has them all): the timeout is wall time, so a stalled plant's can fall on a sample the
controller answered, and the event lists say when.
"""

from __future__ import annotations

TIMEOUT_SPANS = 100


class DriverTimeout:
    def __init__(self, timeout_ns: int) -> None:
        self.timeout_ns = timeout_ns
        self.last_cmd_ns: int | None = None  # steady time the newest valid command was taken
        self.timed_out = False
        self.timeouts = 0
        self.spans: list[list[int]] = []
        self._stall_zero = False  # stopped past the timeout: 0 V on the next sample

    def note_stall(self, now_ns: int, last_tick_ns: int | None) -> None:
        """Called at a tick and at a command (real time): was this process stopped past the
        timeout since its last tick at ``last_tick_ns``?"""
        if (not self.timed_out and last_tick_ns is not None and self.last_cmd_ns is not None
                and now_ns - last_tick_ns > self.timeout_ns
                and now_ns - self.last_cmd_ns > self.timeout_ns):
            self._stall_zero = True

    def zero_now(self, now_ns: int, k: int) -> tuple[bool, str]:
        """Whether sample ``k`` gets 0 V instead of the held command, and news to log ("" if
        none)."""
        if self.last_cmd_ns is None:
            return True, ""  # no command yet: the motors are off
        if self._stall_zero:
            self._stall_zero = False
            self._count([k, k + 1])
            return True, (f"the plant itself stopped past the {self.timeout_ns * 1e-6:.0f} ms "
                          "command timeout: 0 V on this sample")
        if now_ns - self.last_cmd_ns <= self.timeout_ns:
            return False, ""
        if self.timed_out:
            return True, ""
        self.timed_out = True
        self._count([k, -1])
        return True, f"no motor command for {self.timeout_ns * 1e-6:.0f} ms: applying 0 V"

    def received(self, now_ns: int, k: int) -> str:
        """A valid command taken at ``now_ns``, before sample ``k`` is stepped; news to log."""
        news = ("motor commands resumed" if self.timed_out else
                "motor commands received" if self.last_cmd_ns is None else "")
        if self.timed_out and self.spans and self.spans[-1][1] < 0:
            self.spans[-1][1] = k
        self.last_cmd_ns, self.timed_out = now_ns, False
        return news

    def _count(self, span: list[int]) -> None:
        self.timeouts += 1
        if len(self.spans) < TIMEOUT_SPANS:
            self.spans.append(span)
