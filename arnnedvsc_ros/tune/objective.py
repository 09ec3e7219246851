"""The tune's score: a weighted sum of a run's metrics, constraints that count as failures.

For one run (a record of :func:`arnnedvsc_ros.tune.evaluate.evaluate_runs`)::

    score = sum_m  weight_m * metric_m

over the metrics the SPEC's ``objective.weights`` names (lower is better). The run is a
*failure*, scored ``objective.failure_score`` instead, when its status is not ``ok``
(diverged, singular, any error), when a weighted or constrained metric is missing or not
finite, or when a constraint ``{metric: {max: x}}`` / ``{min: x}`` is broken. A trial's score
is the mean of its runs' scores, so one failed run in twenty costs failure_score / 20: far
more than any tracking difference between two working sets, which is the point.

An ``objective.ablation`` ({set, scenarios, min_ratio, weight}) asks that a part of the
controller matter: each run of the named scenarios is run again with ``set`` applied (e.g. the
network's learning off), and the run's score gains

    weight * max(0, min_ratio - score_ablated / score)

so a set whose ablated twin tracks nearly as well (the part carries little) pays for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from arnnedvsc_ros.params import ParameterError

# What a run record's metrics hold (sweep.execute.run_one), plus what the fast path adds.
METRICS = (
    "rms_v", "rms_omega", "rms_v_steady", "rms_omega_steady", "rms_v_true", "rms_omega_true",
    "rms_v_true_steady", "rms_omega_true_steady", "max_abs_v_err_true",
    "max_abs_omega_err_true", "iae_v",
    "iae_omega", "ise_v", "ise_omega", "itae_v", "itae_omega", "chattering",
    "chattering_steady", "peak_voltage", "control_energy", "saturation_fraction",
    "learning_fraction", "rms_pos", "max_pos_err", "final_pos_err", "rms_heading",
    "pos_rms_after_ramp", "pos_max_after_ramp", "du_max",
)

# The default: true [v, w] tracking (w weighted by the half track L/2 = 0.125 m, so both are
# wheel ground speeds in m/s), plus smoothness (V/step) and saturation (a fraction).
DEFAULT_WEIGHTS = {"rms_v_true": 1.0, "rms_omega_true": 0.125, "chattering": 0.01,
                   "saturation_fraction": 0.1}
DEFAULT_FAILURE = 10.0


@dataclass(frozen=True)
class Ablation:
    """Parameters that switch a part off, the scenarios where it must matter, the ratio of
    scores asked for and the weight of the shortfall."""

    set: Mapping[str, Any]
    scenarios: tuple[str, ...]
    min_ratio: float
    weight: float

    def penalty(self, score: float, ablated: float) -> float:
        """weight * max(0, min_ratio - ablated / score); an ablated failure costs nothing."""
        if not (score > 0.0 and math.isfinite(ablated)):
            return 0.0
        return self.weight * max(0.0, self.min_ratio - ablated / score)


@dataclass(frozen=True)
class Objective:
    """Weights, constraints (metric -> (min, max), None for no bound) and the failure score."""

    weights: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    constraints: Mapping[str, tuple[float | None, float | None]] = field(default_factory=dict)
    failure_score: float = DEFAULT_FAILURE
    ablation: Ablation | None = None

    def run_score(self, rec: Mapping[str, Any]) -> tuple[float, str]:
        """(score, '') for a good run; (failure_score, why) for a failed one."""
        if rec.get("status") != "ok":
            why = rec.get("error") or ""
            return self.failure_score, f"{rec.get('status')}" + (f": {why}" if why else "")
        m = rec.get("metrics") or {}
        total = 0.0
        for name, w in self.weights.items():
            x = _number(m.get(name))
            if not math.isfinite(x):
                return self.failure_score, f"metric {name} is missing or not finite"
            total += w * x
        for name, (lo, hi) in self.constraints.items():
            x = _number(m.get(name))
            if not math.isfinite(x):
                return self.failure_score, f"constraint metric {name} is missing or not finite"
            if lo is not None and x < lo:
                return self.failure_score, f"constraint {name} >= {lo:g} broken ({x:.4g})"
            if hi is not None and x > hi:
                return self.failure_score, f"constraint {name} <= {hi:g} broken ({x:.4g})"
        return total, ""


def _number(x: Any) -> float:
    """A metric as a float; None (a NaN stored as JSON null) or missing -> NaN."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return math.nan
    return float(x)


def mean_score(scores: Sequence[float]) -> float:
    """A trial's (or a partial trial's) score: the mean over its runs."""
    return math.fsum(scores) / len(scores) if scores else math.nan


def _metric(key: str, name: Any, value: Any) -> str:
    if name not in METRICS:
        raise ParameterError(f"objective.{key}.{name}", value,
                             f"unknown metric; known: {', '.join(METRICS)}")
    return str(name)


def _bound(name: str, spec: Mapping[str, Any], which: str) -> float | None:
    x = spec.get(which)
    if x is None:
        return None
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ParameterError(f"objective.constraints.{name}", dict(spec),
                             f"{which} must be a finite number")
    return float(x)


def parse_objective(doc: Any) -> Objective:
    """The SPEC's ``objective`` mapping (absent: the defaults)."""
    if doc is None:
        return Objective()
    if not isinstance(doc, Mapping):
        raise ParameterError("objective", doc, "a mapping {weights, constraints, failure_score}")
    unknown = sorted(set(doc) - {"weights", "constraints", "failure_score", "ablation"})
    if unknown:
        raise ParameterError("objective", unknown, "unknown keys; the objective takes "
                             "weights, constraints, failure_score, ablation")
    raw_w = doc.get("weights", DEFAULT_WEIGHTS)
    if not isinstance(raw_w, Mapping) or not raw_w:
        raise ParameterError("objective.weights", raw_w, "a non-empty mapping metric: weight")
    weights = {}
    for name, w in raw_w.items():
        _metric("weights", name, w)
        if isinstance(w, bool) or not isinstance(w, int | float) or not w >= 0 \
                or not math.isfinite(w):
            raise ParameterError(f"objective.weights.{name}", w, "a finite weight >= 0")
        weights[name] = float(w)
    if not any(weights.values()):
        raise ParameterError("objective.weights", raw_w, "at least one weight must be > 0")
    raw_c = doc.get("constraints") or {}
    if not isinstance(raw_c, Mapping):
        raise ParameterError("objective.constraints", raw_c, "a mapping metric: {min, max}")
    constraints = {}
    for name, spec in raw_c.items():
        _metric("constraints", name, spec)
        if not isinstance(spec, Mapping) or not spec or set(spec) - {"min", "max"}:
            raise ParameterError(f"objective.constraints.{name}", spec,
                                 "a mapping {min: x} and/or {max: y}")
        lo, hi = _bound(name, spec, "min"), _bound(name, spec, "max")
        if lo is not None and hi is not None and lo > hi:
            raise ParameterError(f"objective.constraints.{name}", dict(spec), "min > max")
        constraints[name] = (lo, hi)
    fs = doc.get("failure_score", DEFAULT_FAILURE)
    if isinstance(fs, bool) or not isinstance(fs, int | float) or not math.isfinite(fs) \
            or fs <= 0:
        raise ParameterError("objective.failure_score", fs, "a finite number > 0")
    return Objective(weights, constraints, float(fs), _ablation(doc.get("ablation")))


def _ablation(doc: Any) -> Ablation | None:
    """``objective.ablation`` (its set and scenarios are checked against the runs by the
    spec loader, which knows them)."""
    if doc is None:
        return None
    key = "objective.ablation"
    if not isinstance(doc, Mapping) or set(doc) - {"set", "scenarios", "min_ratio", "weight"} \
            or not {"set", "scenarios"} <= set(doc):
        raise ParameterError(key, doc, "a mapping {set, scenarios, min_ratio, weight}")
    sets, scen = doc["set"], doc["scenarios"]
    if not isinstance(sets, Mapping) or not sets:
        raise ParameterError(f"{key}.set", sets, "a non-empty mapping parameter: value")
    if not isinstance(scen, list) or not scen or not all(isinstance(x, str) for x in scen):
        raise ParameterError(f"{key}.scenarios", scen, "a non-empty list of scenario names")
    nums = {}
    for name, default in (("min_ratio", 2.0), ("weight", 1.0)):
        x = doc.get(name, default)
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) \
                or x <= 0:
            raise ParameterError(f"{key}.{name}", x, "a finite number > 0")
        nums[name] = float(x)
    return Ablation(dict(sets), tuple(scen), nums["min_ratio"], nums["weight"])
