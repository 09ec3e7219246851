"""Tracking and effort metrics of a run, from arrays (``sim``, ``run`` and ``analyze``)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def rms(x: np.ndarray) -> float:
    """sqrt(mean(x^2)) over every element; NaN for no element."""
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def as_applied(u: np.ndarray) -> np.ndarray:
    """The command the motor driver applied at each sample: a row with no (finite) command
    holds the last one before it, and 0 V before the first (the driver's zero-order hold)."""
    bad = ~np.isfinite(u).all(axis=1)
    if not bad.any():
        return u
    last = np.maximum.accumulate(np.where(~bad, np.arange(len(u)), -1))
    return np.where(last[:, None] >= 0, u[np.maximum(last, 0)], 0.0)


def wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


# The plant's counters (its /diagnostics), the one source of these counts for the run summary,
# metrics.json and the bag analysis (a bag records /diagnostics): the plant is where a period
# is late (> 1.5 h between ticks) or an answer misses its tick; a recorder only sees its own
# receive times, which are a different quantity (``receive_*`` in the analysis).
PLANT_COUNTS = ("steps", "late_periods", "late_fraction", "missed_deadlines",
                "command_timeouts", "dropped_commands", "clipped_commands", "late_replies",
                "shared_commands")  # applied while motor_voltages had several publishers
# the plant's timing of the same run: tick periods and state -> command latency
PLANT_TIMING = ("period_p50_ms", "period_p99_ms", "period_max_ms", "latency_p50_ms",
                "latency_p99_ms", "latency_max_ms", "realtime_factor")


# the controller's counters (its last periodic /diagnostics status: up to a second old at the
# end of a run), under controller_* names: answers held or zeroed, bad messages dropped, the
# law's resets after a non-finite state and whether it kept diverging (law_failing 1)
CONTROLLER_COUNTS = ("held", "zeroed", "errors", "dropped_states", "dropped_references",
                     "old_states", "law_resets", "repeat_resets", "law_failing",
                     "foreign_epochs", "foreign_finished")  # the last two: not from its plant


def controller_counts(diag: Mapping[str, str]) -> dict[str, float | int]:
    """:data:`CONTROLLER_COUNTS` of a controller's diagnostics as ``controller_<key>``."""
    out: dict[str, float | int] = {}
    for key in CONTROLLER_COUNTS:
        try:
            x = float(diag[key])
            out[f"controller_{key}"] = int(x) if x.is_integer() else x
        except (KeyError, ValueError):
            out[f"controller_{key}"] = math.nan
    return out


def plant_counts(diag: Mapping[str, str]) -> dict[str, float | int]:
    """:data:`PLANT_COUNTS` and :data:`PLANT_TIMING` of a plant's diagnostics (key -> text);
    NaN where absent."""
    out: dict[str, float | int] = {}
    for key in PLANT_COUNTS + PLANT_TIMING:
        try:
            x = float(diag[key])
        except (KeyError, ValueError):
            out[key] = math.nan
            continue
        out[key] = int(x) if x.is_integer() and key in PLANT_COUNTS \
            and key != "late_fraction" else x
    return out


# the errors on the true motion that ``tracking_metrics`` adds when it is given the truth
TRUE_KEYS = ("rms_v_true", "rms_omega_true", "max_abs_v_err_true", "max_abs_omega_err_true",
             "rms_v_true_steady", "rms_omega_true_steady")


def learning_fraction(sigma: np.ndarray | None) -> float:
    """Share of the samples the law computed (finite sigma) on which it learned (sigma > 0).

    A held or unanswered sample has no sigma (NaN) and counts in neither part."""
    if sigma is None:
        return 0.0
    s = np.asarray(sigma, float)
    s = s[np.isfinite(s)]
    return float(np.mean(s > 0.0)) if s.size else 0.0


POSE_KEYS = ("rms_pos", "max_pos_err", "final_pos_err", "rms_heading", "pos_rms_after_ramp",
             "pos_max_after_ramp")


def pose_where_known(t: np.ndarray, y: np.ndarray, yd: np.ndarray, u: np.ndarray,
                     pose: np.ndarray | None, pose_d: np.ndarray | None,
                     steady_from: float | None = None) -> dict[str, float | int]:
    """:data:`POSE_KEYS` of :func:`tracking_metrics` on the samples with a finite true and
    desired pose only (a recording whose odometry stops early, or is sparser than the
    samples), plus ``pose_samples``, how many those were; NaN where there are none."""
    out: dict[str, float | int] = dict.fromkeys(POSE_KEYS, math.nan)
    out["pose_samples"] = 0
    if pose is None or pose_d is None:
        return out
    ok = np.isfinite(pose).all(axis=1) & np.isfinite(pose_d).all(axis=1)
    out["pose_samples"] = int(ok.sum())
    if ok.any():
        m = tracking_metrics(t[ok], y[ok], yd[ok], u[ok], pose[ok], pose_d[ok],
                             steady_from=steady_from)
        out.update({k: m.get(k, math.nan) for k in POSE_KEYS})
    return out


def truth_where_known(t: np.ndarray, y: np.ndarray, yd: np.ndarray, u: np.ndarray,
                      y_true: np.ndarray | None, steady_from: float | None = None
                      ) -> dict[str, float | int]:
    """:data:`TRUE_KEYS` of :func:`tracking_metrics` on the samples whose true output is
    known (a run's ground truth may be sparser than its samples, or absent), plus
    ``truth_samples``, how many those were; NaN where there are none."""
    out: dict[str, float | int] = dict.fromkeys(TRUE_KEYS, math.nan)
    out["truth_samples"] = 0
    if y_true is None:
        return out
    ok = np.isfinite(y_true).all(axis=1)
    out["truth_samples"] = int(ok.sum())
    if ok.any():
        m = tracking_metrics(t[ok], y[ok], yd[ok], u[ok], steady_from=steady_from,
                             y_true=y_true[ok])
        out.update({k: m.get(k, math.nan) for k in TRUE_KEYS})
    return out


def tracking_metrics(t: np.ndarray, y: np.ndarray, yd: np.ndarray, u: np.ndarray,
                     pose: np.ndarray | None = None, pose_d: np.ndarray | None = None,
                     saturated: np.ndarray | None = None, sigma: np.ndarray | None = None,
                     voltage_limit: float | None = None, steady_from: float | None = None,
                     y_true: np.ndarray | None = None) -> dict[str, float]:
    """The metrics ``arnnedvsc sim`` writes.

    E = Y_d - Y per channel (channel 0 is v, 1 is w for the DMR): RMS, IAE = int |e| dt,
    ISE = int e^2 dt, ITAE = int t |e| dt (rectangle rule on the sample grid; a constant
    error e over T seconds gives RMS e and IAE e T). Position error: distance from the true
    position to the desired path point at the same time. Chattering: mean |U(k) - U(k-1)| per
    step and channel, in V. Control energy: int ||U||^2 dt (V^2 s).

    ``steady_from`` [s] (e.g. the reference ramp time) adds the same chattering and the RMS
    errors over t >= steady_from only: ``chattering_steady``, ``rms_v_steady``,
    ``rms_omega_steady``, and the position error after the ramp ``pos_rms_after_ramp``,
    ``pos_max_after_ramp`` (NaN when no sample is that late or there is no pose).
    ``du_max`` is the largest |U(k) - U(k-1)| after the first 0.1 s.

    ``y_true`` (the plant's true output, where known: no noise, body rates rather than
    encoder rates) adds the same errors on the true motion, E_true = Y_d - Y_true:
    ``rms_v_true``, ``rms_omega_true``, ``max_abs_v_err_true``, ``max_abs_omega_err_true`` and,
    with ``steady_from``, ``rms_v_true_steady`` and ``rms_omega_true_steady``.
    """
    e = yd - y
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    out: dict[str, float] = {
        "steps": len(t),
        "duration_s": float(len(t) * dt),
        "rms_v": rms(e[:, 0]),
        "rms_omega": rms(e[:, 1]),
        "iae_v": float(np.sum(np.abs(e[:, 0])) * dt),
        "iae_omega": float(np.sum(np.abs(e[:, 1])) * dt),
        "ise_v": float(np.sum(e[:, 0] ** 2) * dt),
        "ise_omega": float(np.sum(e[:, 1] ** 2) * dt),
        "itae_v": float(np.sum(t * np.abs(e[:, 0])) * dt),
        "itae_omega": float(np.sum(t * np.abs(e[:, 1])) * dt),
        "chattering": float(np.mean(np.abs(np.diff(u, axis=0)))) if len(u) > 1 else 0.0,
        "peak_voltage": float(np.max(np.abs(u))) if u.size else 0.0,
        "control_energy": float(np.sum(u * u) * dt),
    }
    dist = None
    if pose is not None and pose_d is not None and np.isfinite(pose).all() \
            and np.isfinite(pose_d).all():
        dist = np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1])
        out["rms_pos"] = rms(dist)
        out["max_pos_err"] = float(np.max(dist)) if dist.size else math.nan
        out["final_pos_err"] = float(dist[-1]) if dist.size else math.nan
        out["rms_heading"] = rms(wrap(pose[:, 2] - pose_d[:, 2]))
    else:
        out["rms_pos"] = out["max_pos_err"] = out["final_pos_err"] = math.nan
    # du_max: the largest step-to-step change of any voltage after the first 0.1 s (the
    # start-up transient), in V
    du = np.abs(np.diff(u, axis=0)) if len(u) > 1 else np.zeros((0, u.shape[1] if u.ndim > 1
                                                                    else 1))
    after = t[1:] >= 0.1 - 1e-12 if len(t) > 1 else np.zeros(0, bool)
    out["du_max"] = float(np.max(du[after])) if after.any() else math.nan
    if saturated is None and voltage_limit is not None:
        saturated = np.any(np.abs(u) >= voltage_limit * (1.0 - 1e-12), axis=1)
    out["saturation_fraction"] = float(np.mean(saturated)) if saturated is not None \
        and len(saturated) else 0.0
    out["learning_fraction"] = learning_fraction(sigma)
    e_true = None
    if y_true is not None:
        e_true = yd - np.asarray(y_true, float)[:len(t)]
        out.update(_true_errors(e_true))
    if steady_from is not None:
        out.update(_after_ramp(t >= steady_from - 1e-12, e, e_true, u,
                               dist if not math.isnan(out["rms_pos"]) else None))
    return out


def _true_errors(e_true: np.ndarray) -> dict[str, float]:
    """The errors on the true motion, E_true = Y_d - Y_true."""
    n = len(e_true)
    return {"rms_v_true": rms(e_true[:, 0]), "rms_omega_true": rms(e_true[:, 1]),
            "max_abs_v_err_true": float(np.max(np.abs(e_true[:, 0]))) if n else math.nan,
            "max_abs_omega_err_true": float(np.max(np.abs(e_true[:, 1]))) if n else math.nan}


def _after_ramp(late: np.ndarray, e: np.ndarray, e_true: np.ndarray | None, u: np.ndarray,
                dist: np.ndarray | None) -> dict[str, float]:
    """The metrics over the samples ``late`` (t >= steady_from) only."""
    out: dict[str, float] = {}
    if e_true is not None:
        out["rms_v_true_steady"] = rms(e_true[late, 0])
        out["rms_omega_true_steady"] = rms(e_true[late, 1])
    ul = u[late]
    out["chattering_steady"] = float(np.mean(np.abs(np.diff(ul, axis=0)))) \
        if len(ul) > 1 else math.nan
    out["rms_v_steady"] = rms(e[late, 0])
    out["rms_omega_steady"] = rms(e[late, 1])
    if dist is not None:
        # the distance to the desired pose once the reference has ramped up, in m
        out["pos_rms_after_ramp"] = rms(dist[late])
        out["pos_max_after_ramp"] = float(np.max(dist[late])) if late.any() else math.nan
    else:
        out["pos_rms_after_ramp"] = out["pos_max_after_ramp"] = math.nan
    return out


def tracking_error(row: Mapping[str, Any], half_track: float, after_ramp: bool = False) -> float:
    """RMS wheel ground-speed error sqrt(e_v^2 + (L/2)^2 e_w^2) [m/s] of a run's metrics (its
    true outputs ``rms_v_true``, ``rms_omega_true``), over the whole run or after the ramp
    (``*_steady``); NaN where a metric is missing."""
    suffix = "_steady" if after_ramp else ""
    v, w = row.get(f"rms_v_true{suffix}"), row.get(f"rms_omega_true{suffix}")
    if not isinstance(v, float) or not isinstance(w, float):
        return math.nan
    return math.sqrt(v * v + (half_track * w) ** 2)


def ramp_share(err: float, after: float, duration: float, ramp: float) -> float:
    """The share of a run's squared tracking error that falls inside the ramp,
    1 - after^2 (T - T_r) / (err^2 T), from the whole-run and after-ramp RMS errors."""
    if not (err > 0.0 and math.isfinite(after)):
        return math.nan
    return 1.0 - after * after * (duration - ramp) / (err * err * duration)

