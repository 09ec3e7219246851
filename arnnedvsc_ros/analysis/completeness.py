"""What a bag says beyond the samples: how far each topic reaches, how the recording falls
short of the run, and the loop's timing as the recorder saw it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.analysis.grid import match
from arnnedvsc_ros.analysis.run import Run


def _pct(x: np.ndarray, q: float, scale: float = 1e3) -> float:
    return float(np.percentile(x, q) * scale) if x.size else math.nan


def extents(data: dict[str, dict[str, np.ndarray]], t0: int) -> dict[str, tuple[float, float,
                                                                             int]]:
    """Topic -> (first, last header stamp [s from ``t0``], count) of what was read."""
    out = {}
    for topic, d in data.items():
        st = d.get("header.stamp")
        if st is None or not st.size:
            continue
        out[topic] = ((int(st.min()) - t0) / 1e9, (int(st.max()) - t0) / 1e9, int(st.size))
    return out


def shortfalls(run: Run, values: dict[str, Any] | None, samples: str,
               others: list[str]) -> list[str]:
    """How the recording falls short of the run: the samples end before the planned
    duration, or a topic the metrics need ends well before the samples do."""
    out = []
    if not len(run.t):
        return out
    h = (values or params.defaults())["sample_time"]
    end = float(run.t[-1])
    planned = values.get("sim.duration", 0.0) if values is not None else 0.0
    if planned and end < planned - 1.5 * h:
        out.append(f"the samples end at t = {end:.3f} s of the {planned:g} s run (the "
                   "recording was cut short: the metrics cover what is there)")
    for topic in others:
        if topic not in run.extents:
            continue
        first, last, n = run.extents[topic]
        period = (last - first) / max(n - 1, 1)
        if end - last > max(3 * period, 10 * h):
            out.append(f"{topic} ends at t = {last:.3f} s, {end - last:.3f} s before the "
                       f"samples ({samples}); figures from it cover t <= {last:.3f} s")
    return out


def bag_timing(grid: np.ndarray, log: np.ndarray, cs_stamps: np.ndarray | None,
            cs_log: np.ndarray | None, compute_us: np.ndarray | None, h: float,
            unanswered: int | None) -> dict[str, float]:
    """Period jitter and late periods from the receive times of the states; state -> answer
    latency from the receive times of a state and of the controller's answer to it (both as
    seen by the recorder)."""
    per = np.diff(log.astype(np.int64)) / 1e9 if len(log) > 1 else np.zeros(0)
    out: dict[str, float] = {
        "period_mean_ms": float(np.mean(per) * 1e3) if per.size else math.nan,
        "period_p50_ms": _pct(per, 50), "period_p99_ms": _pct(per, 99),
        "period_max_ms": float(per.max() * 1e3) if per.size else math.nan,
        "period_jitter_ms": float(np.std(per) * 1e3) if per.size else math.nan,
        "late_periods": int(np.sum(per > 1.5 * h)),
        "late_fraction": float(np.mean(per > 1.5 * h)) if per.size else 0.0,
    }
    if cs_stamps is not None and cs_log is not None:
        idx = match(cs_stamps, grid)
        ok = idx >= 0
        lat = (cs_log[ok].astype(np.int64) - log[idx[ok]].astype(np.int64)) / 1e9
        out.update({"latency_mean_ms": float(np.mean(lat) * 1e3) if lat.size else math.nan,
                    "latency_p50_ms": _pct(lat, 50), "latency_p99_ms": _pct(lat, 99),
                    "latency_max_ms": float(lat.max() * 1e3) if lat.size else math.nan})
    else:
        out.update(dict.fromkeys(("latency_mean_ms", "latency_p50_ms", "latency_p99_ms",
                                  "latency_max_ms"), math.nan))
    if unanswered is not None:
        out["unanswered_states"] = unanswered
    if compute_us is not None:
        c = compute_us[np.isfinite(compute_us)]
        out["compute_p50_us"] = _pct(c, 50, 1.0)
        out["compute_p99_us"] = _pct(c, 99, 1.0)
    return out
