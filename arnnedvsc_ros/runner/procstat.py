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
    ``rss_growth_<name>_pct``: steady-state growth, from the first sample taken once the run
    is ``STEADY_FROM`` of the way through (imports, JIT and DDS buffers done) to the last
    sample taken while it still ran. ``sample(..., progress=)`` says how far the run is
    (0..1); samples without it (start-up, teardown) count for CPU and size, never for growth.
    The plant starts last, so a base taken by wall time alone could be a bare interpreter's
    11 MB against 260 MB running (the 1792 % once seen in ``make bench``)."""

    def __init__(self, period_s: float = 1.0) -> None:
        self.period_s = period_s
        self.t0 = time.monotonic()
        self._last = -math.inf
        # t, cpu s, rss MB, how far the run was (nan: not running)
        self.samples: dict[str, list[tuple[float, float, float, float]]] = {}

    def sample(self, procs, force: bool = False, progress: float | None = None) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.period_s:
            return
        self._last = now
        for p in procs:
            if p.poll() is None:
                cpu, rss = cpu_seconds(p.pid), rss_mb(p.pid)
                if math.isfinite(cpu) and math.isfinite(rss):
                    done = math.nan if progress is None else float(progress)
                    self.samples.setdefault(p.spec.name, []).append(
                        (now - self.t0, cpu, rss, done))

    def metrics(self, sim_s: float | None = None) -> dict[str, float]:
        """With ``sim_s`` (the run's simulated seconds) also ``cpu_<name>_per_sim_s``."""
        out: dict[str, float] = {}
        for name, rows in self.samples.items():
            t, cpu, rss, _ = rows[-1]
            out[f"cpu_{name}_pct"] = 100.0 * cpu / max(t, 1e-9)
            out[f"rss_{name}_mb"] = rss
            out[f"rss_growth_{name}_pct"] = steady_growth_pct(rows)
            if sim_s is not None:
                out[f"cpu_{name}_per_sim_s"] = cpu_per_sim_s(rows, sim_s)
        return out


STEADY_FROM = 0.2  # the part of the run after which a node is taken to be warmed up


def steady_growth_pct(rows: list[tuple[float, float, float, float]]) -> float:
    """RSS growth [%] from the first sample at ``STEADY_FROM`` of the run or later to the
    last sample while the run went on; nan with fewer than two such samples (a run too
    short to say)."""
    steady = [r for r in rows if math.isfinite(r[3]) and STEADY_FROM <= r[3] < 1.0]
    if len(steady) < 2 or steady[0][2] <= 0:
        return math.nan
    base, last = steady[0][2], steady[-1][2]
    return 100.0 * (last - base) / base


def cpu_per_sim_s(rows: list[tuple[float, float, float, float]], sim_s: float) -> float:
    """CPU seconds per simulated second while the loop ran (start-up, kernel loading and
    teardown left out): between the first sample after the first step and the last one before
    the end. A share of a core that hardly depends on how busy the machine is (a loaded
    machine stretches wall time, not the work per sample); nan if under 10 % of the run was
    sampled."""
    running = [r for r in rows if math.isfinite(r[3]) and 0.0 < r[3] < 1.0]
    if len(running) < 2 or running[-1][3] - running[0][3] < 0.1:
        return math.nan
    return (running[-1][1] - running[0][1]) / ((running[-1][3] - running[0][3]) * sim_s)
