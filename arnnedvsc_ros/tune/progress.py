"""The progress line of a running tune: trials done and pruned, the best score, the ETA.

On a terminal one line is redrawn in place (``\\r``); into a file or a pipe a full line is
written at most every ``every`` seconds (and at the end), so a log stays readable.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from typing import Any, TextIO


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = round(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Progress:
    """Draws :func:`arnnedvsc_ros.tune.study.counts` against the target number of trials."""

    def __init__(self, total: int, start: Mapping[str, Any], stream: TextIO | None = None,
                 enabled: bool = True, every: float = 5.0) -> None:
        self.total = total
        self.start = int(start["finished"]) - int(start["invalid"])
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled, self.every = enabled, every
        self.t0 = self._last = time.perf_counter()
        self._line = ""
        self.last: Mapping[str, Any] = start

    def text(self, c: Mapping[str, Any]) -> str:
        done = int(c["finished"])
        dt = time.perf_counter() - self.t0
        # invalid sets take no time: the rate counts the trials that ran
        rate = (done - int(c["invalid"]) - self.start) / dt if dt > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else math.nan
        best = (f"best {c['best']:.5g} (#{c['best_number']})"
                if c.get("best_number") is not None else "best -")
        return (f"tune: {done}/{self.total} trials ({c['pruned']} pruned, {c['invalid']} "
                f"invalid), {c['running']} running, {best}, {c['failed_runs']} failed runs, "
                f"ETA {_duration(eta if done < self.total else 0.0)}")

    def update(self, c: Mapping[str, Any], force: bool = False) -> None:
        self.last = c
        if not self.enabled:
            return
        line = self.text(c)
        now = time.perf_counter()
        if self.tty:
            pad = " " * max(len(self._line) - len(line), 0)
            self.stream.write(f"\r{line}{pad}")
        elif force or now - self._last >= self.every:
            self.stream.write(line + "\n")
            self._last = now
        else:
            return
        self._line = line
        self.stream.flush()

    def close(self, c: Mapping[str, Any]) -> None:
        self.update(c, force=True)
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
