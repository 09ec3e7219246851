"""A study's runs summed up: which runs failed, and each metric's median over the seeds."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

# the paper robot's study: steady-state true RMS error above which a run "fails to track"
FAIL_V, FAIL_W = 0.05, 0.05  # [m/s], [rad/s]
METRICS = ("err", "err_after", "chattering", "du_max", "saturation_fraction",
           "pos_rms_after_ramp", "rms_v_true_steady", "rms_omega_true_steady", "ramp_share")


def median(vals: Sequence[Any]) -> float:
    """The median of the finite floats among ``vals`` (NaN if none)."""
    a = np.array([v for v in vals if isinstance(v, float) and math.isfinite(v)])
    return float(np.median(a)) if a.size else math.nan


def failed(row: Mapping[str, Any], fail_v: float = FAIL_V, fail_w: float = FAIL_W) -> str:
    """Why a run failed ('' if it did not): not ``ok`` (an error or a divergence), or a true
    RMS error after the ramp above ``fail_v`` (v) or ``fail_w`` (w)."""
    if row.get("status") != "ok":
        return str(row.get("status"))
    v, w = row.get("rms_v_true_steady"), row.get("rms_omega_true_steady")
    why = []
    if not isinstance(v, float) or v > fail_v:
        why.append("v")
    if not isinstance(w, float) or w > fail_w:
        why.append("omega")
    return "+".join(why)


def summarise(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str] = METRICS
              ) -> dict[str, dict[str, dict[str, Any]]]:
    """scenario -> controller -> {metric: median over the seeds, n, fails, du_max_worst}
    (a row's ``fail`` is its :func:`failed` reason, computed here if absent)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        out[sc] = {}
        for ct in dict.fromkeys(r["controller"] for r in rows):
            rs = [r for r in rows if r["scenario"] == sc and r["controller"] == ct]
            if not rs:
                continue
            d: dict[str, Any] = {"n": len(rs)}
            for m in metrics:
                d[m] = median([r.get(m) for r in rs])
            d["du_max_worst"] = max((r.get("du_max") for r in rs
                                     if isinstance(r.get("du_max"), float)), default=math.nan)
            d["fails"] = sum(bool(r["fail"] if "fail" in r else failed(r)) for r in rs)
            d["diverged"] = sum(r.get("status") != "ok" for r in rs)
            out[sc][ct] = d
    return out
