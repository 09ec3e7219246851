"""CPU time and resident memory of the node processes, from /proc, sampled while they run
(a node now ends by itself with its run, and a reaped process has no /proc entry left)."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s] (nan if it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return math.nan


def rss_mb(pid: int) -> float:
    """Resident set size of a process [MB] (nan if it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, IndexError, ValueError):
        pass
    return math.nan


class ProcSampler:
    """Per process: CPU time and RSS every ``period_s`` while it lives. ``metrics`` gives
    ``cpu_<name>_pct`` (% of one core over the run), ``rss_<name>_mb`` (the last sample) and
    ``rss_growth_<name>_pct`` (last against the sample a tenth into the run: what a leak
    adds, after start-up's own growth)."""

    def __init__(self, period_s: float = 1.0) -> None:
        self.period_s = period_s
        self.t0 = time.monotonic()
        self._last = -math.inf
        self.samples: dict[str, list[tuple[float, float, float]]] = {}  # t, cpu s, rss MB

    def sample(self, procs, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.period_s:
            return
        self._last = now
        for p in procs:
            if p.poll() is None:
                cpu, rss = cpu_seconds(p.pid), rss_mb(p.pid)
                if math.isfinite(cpu) and math.isfinite(rss):
                    self.samples.setdefault(p.spec.name, []).append((now - self.t0, cpu, rss))

    def metrics(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for name, rows in self.samples.items():
            t, cpu, rss = rows[-1]
            out[f"cpu_{name}_pct"] = 100.0 * cpu / max(t, 1e-9)
            out[f"rss_{name}_mb"] = rss
            base = next((r for r in rows if r[0] >= 0.1 * t), rows[0])[2]
            out[f"rss_growth_{name}_pct"] = 100.0 * (rss - base) / base if base else math.nan
        return out
