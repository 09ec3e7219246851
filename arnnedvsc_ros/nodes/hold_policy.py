"""The controller's hold/zero policy, without rclpy: without a usable input the last voltage
is held for ``controller.input_timeout``, then 0 V is commanded; the first 0 V is said once
until a good sample comes again."""

from __future__ import annotations

import numpy as np


class HoldPolicy:
    def __init__(self, timeout_ns: int) -> None:
        self.timeout_ns = timeout_ns
        self.last_good_ns: int | None = None
        self.held = self.zeroed = 0
        self.stale_said = False

    def good(self, now_ns: int) -> None:
        """A command was computed at ``now_ns`` (steady clock)."""
        self.last_good_ns = now_ns
        self.stale_said = False

    def command(self, now_ns: int, last_u: np.ndarray) -> tuple[np.ndarray, bool]:
        """The command without a usable input, and whether this is news to say (the first 0 V
        since the last good sample)."""
        if self.last_good_ns is not None and now_ns - self.last_good_ns <= self.timeout_ns:
            self.held += 1
            return last_u, False
        self.zeroed += 1
        news = not self.stale_said
        self.stale_said = True
        return np.zeros(2), news

    def stale(self, since_ns: int | None, now_ns: int) -> bool:
        """Whether an input last seen at ``since_ns`` is older than the timeout."""
        return since_ns is not None and now_ns - since_ns > self.timeout_ns
