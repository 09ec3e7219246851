"""The metrics of a run of the system: ``arnnedvsc sim``'s, on the samples the monitor
recorded, taken as ``arnnedvsc analyze`` takes them from the run's bag, plus the timing."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.simulation.events import parse_spans, safety_events
from arnnedvsc_ros.core.simulation.metrics import (
    as_applied,
    controller_counts,
    plant_counts,
    pose_where_known,
    tracking_metrics,
    truth_where_known,
)
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.runner.result import RunError, RunResult
from arnnedvsc_ros.safe_json import write_json

TIMING_KEYS = ("late_fraction", "period_p99_ms", "latency_p50_ms", "latency_p99_ms",
               "realtime_factor", "clock_lag_s", "clock_lag_max_s")


def diag_float(d: dict[str, str], key: str) -> float:
    """A diagnostics value as a float; NaN if missing or not a number."""
    try:
        return float(d[key])
    except (KeyError, ValueError):
        return math.nan


def _as_analysed(trace: dict[str, np.ndarray], values: dict[str, Any], reference
                 ) -> tuple[np.ndarray, ...]:
    """(Y, Y_d, U, pose) per sample as docs/bags.md's analysis takes them from a bag."""
    r, sep = values["dmr.wheel_radius"], values["dmr.wheel_separation"]
    y = wire.body_rates(trace["wheel_rates"][:, 0], trace["wheel_rates"][:, 1], r, sep).T
    y = np.where(np.isfinite(y), y, trace["y"])  # no wheel_states heard: the controller's Y
    yd = trace["yd"].copy()
    gap = ~np.isfinite(yd).all(axis=1)
    if gap.any():  # the reference topic carries exactly reference.output(k h)
        yd[gap] = [reference.output(tk) for tk in trace["t"][gap]]
    u = as_applied(trace["u"].copy())  # the driver holds the last command
    pose = trace["pose"].copy()
    have = np.isfinite(pose).all(axis=1)
    if have.sum() > 1:  # linear between odom samples, none outside them
        t, th = trace["t"], trace["t"][have]
        inside = (t >= th[0]) & (t <= th[-1])
        cols = [pose[have, 0], pose[have, 1], np.unwrap(pose[have, 2])]
        pose[inside] = np.column_stack([np.interp(t[inside], th, c) for c in cols])
    return y, yd, u, pose


def metrics_of(trace: dict[str, np.ndarray], values: dict[str, Any],
               plant_diag: dict[str, str], ctrl_diag: dict[str, str] | None = None
               ) -> dict[str, Any]:
    """``arnnedvsc sim``'s metrics on the recorded samples, plus the timing of the run."""
    ok = trace["received"]
    if not ok.any():
        raise RunError("no controller/state sample was received")
    # the samples and sources `arnnedvsc analyze` takes from the run's bag, so both give one
    # number: every sample the plant ran, Y from wheel_states, Y_d of the reference, U the
    # answer the driver held (also over a lost or held answer), the pose between odom samples
    y, yd, u, pose = _as_analysed(trace, values, factory.build_reference(values))
    sel = np.isfinite(y).all(axis=1) & np.isfinite(yd).all(axis=1)
    if not sel.any():
        raise RunError("no sample with a state and a reference was recorded")
    m: dict[str, Any] = tracking_metrics(trace["t"][sel], y[sel], yd[sel], u[sel], None, None,
                                         trace["saturated"][sel], trace["sigma"][sel],
                                         steady_from=values["reference.ramp_time"])
    m.update(pose_where_known(trace["t"][sel], y[sel], yd[sel], u[sel], pose[sel],
                              trace["pose_d"][sel], steady_from=values["reference.ramp_time"]))
    # the error on the true motion: the plant's ground truth (its twist) where it was sent
    m.update(truth_where_known(trace["t"][sel], y[sel], yd[sel], u[sel], trace["y_true"][sel],
                               steady_from=values["reference.ramp_time"]))
    rtf = diag_float(plant_diag, "realtime_factor")  # 0 (or nan) from a plant that never ran
    m["wall_s"] = diag_float(plant_diag, "sim_time") / rtf if rtf > 0 else math.nan
    for key in TIMING_KEYS:
        m[key] = diag_float(plant_diag, key)
    m["latency_max_ms"] = diag_float(plant_diag, "latency_max_ms")
    m["plant_commands"] = diag_float(plant_diag, "commands")
    # the counts of the run: the plant's (core/metrics.PLANT_COUNTS), as the analysis of its
    # bag reports them; "steps" is the run's samples, not only those with a reference
    m.update(plant_counts(plant_diag))
    m.update(controller_counts(ctrl_diag or {}))
    if not isinstance(m["steps"], int):
        m["steps"] = len(ok)
    m["samples_used"] = int(sel.sum())
    m["samples_without_wheel_state"] = int((~np.isfinite(trace["wheel_rates"]).all(axis=1)).sum())
    events = safety_events(trace["t"], values["sample_time"], ok, trace["held"], trace["u"],
                           values["plant.command_timeout"],
                           parse_spans(plant_diag.get("command_timeout_spans")))
    m["safety_events"] = [e.as_dict() for e in events]
    m["unanswered_states"] = int((~ok).sum())
    m["samples_received"] = int(ok.sum())
    m["samples_held"] = int((ok & trace["held"]).sum())
    m["samples_expected"] = len(ok)
    m["mode"] = values["timing.mode"]
    m["compute_delay"] = params.compute_delay_of(values, ros=True)
    m["controller"] = values["controller.type"]
    cu = trace["compute_us"][ok]
    cu = cu[np.isfinite(cu)]
    m["compute_p50_us"] = float(np.percentile(cu, 50)) if cu.size else math.nan
    m["compute_p99_us"] = float(np.percentile(cu, 99)) if cu.size else math.nan
    return m


def write_outputs(result: RunResult, out: Path, preset: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json(result.metrics, out / "metrics.json")
    np.savez_compressed(out / "trace.npz", **result.trace)
    (out / "parameters.yaml").write_text(preset.read_text())
    for name, text in result.logs.items():
        (out / f"{name}.log").write_text(text)
