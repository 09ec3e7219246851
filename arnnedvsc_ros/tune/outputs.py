"""What a tune writes in DIR: best.yaml, trials.csv, and the study's PNG plots.

The best trial's own run (Fig. 8 style) needs the simulator and the plotting helpers; the
command draws it (``arnnedvsc_ros.commands.tune``), from :func:`best_values`.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
from pathlib import Path
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.tune.space import overrides_of
from arnnedvsc_ros.tune.spec import TuneSpec
from arnnedvsc_ros.tune.study import counts

BEST, TRIALS = "best.yaml", "trials.csv"


def failed_trial(t: Any) -> bool:
    """Whether every run of a finished trial failed (diverged, an error, a broken
    constraint): its score is the failure score and says nothing about its values."""
    runs = t.user_attrs.get("runs", 0)
    return runs > 0 and t.user_attrs.get("failed_runs", 0) >= runs


def complete_trials(study: Any) -> list[Any]:
    from optuna.trial import TrialState

    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if t.value is not None and math.isfinite(t.value)]


def best_trial(study: Any) -> Any | None:
    """The complete trial with the lowest score of those with at least one run that did not
    fail (None if there is none: no best.yaml)."""
    done = [t for t in complete_trials(study) if not failed_trial(t)]
    return min(done, key=lambda t: (t.value, t.number)) if done else None


def no_best_reason(study: Any) -> str:
    """Why there is no best trial, in a line: none completed, or every one failed (with the
    first failure of the first trial)."""
    done = complete_trials(study)
    if not done:
        return "no trial completed, so there is no best.yaml"
    runs = sum(t.user_attrs.get("runs", 0) for t in done)
    first = next((t.user_attrs["failures"][0] for t in done if t.user_attrs.get("failures")),
                 "")
    return (f"every trial failed ({len(done)} complete trials, all {runs} of their runs "
            f"failed" + (f"; e.g. {first}" if first else "") + "), so there is no best.yaml")


def base_trial(spec: TuneSpec, study: Any) -> Any | None:
    """The first finished trial at the base preset's own point (trial 0, or its redo)."""
    from arnnedvsc_ros.tune.space import base_point

    point = base_point(spec.space, spec.base_values)
    return next((t for t in study.get_trials(deepcopy=False)
                 if t.state.name in ("COMPLETE", "PRUNED") and t.params == point), None)


def versus_base(spec: TuneSpec, study: Any) -> str:
    """One line: the best trial's score next to the base preset's, on the same runs, and
    whether the best is better at all."""
    best, base = best_trial(study), base_trial(spec, study)
    if base is None:
        return "the base preset's trial has not finished: no comparison"
    runs = base.user_attrs.get("runs", "?")
    if base.state.name != "COMPLETE":
        return (f"the base preset (trial #{base.number}) was pruned after scenario "
                f"{base.user_attrs.get('pruned_after', '?')}: no score on all the runs")
    if best is None:
        return f"the base preset (trial #{base.number}) scored {base.value:.6g} on its {runs} runs"
    if best.number == base.number or not best.value < base.value:
        return (f"the best is the base preset itself: no trial scored below its "
                f"{base.value:.6g} (trial #{base.number}, {runs} runs); best.yaml is the base")
    gain = 100.0 * (1.0 - best.value / base.value) if base.value > 0 else math.nan
    return (f"best trial #{best.number} scored {best.value:.6g} against the base preset's "
            f"{base.value:.6g} (trial #{base.number}) on the same {runs} runs: "
            f"{gain:.3g} % lower")


def best_values(spec: TuneSpec, trial: Any) -> dict[str, Any]:
    """The preset best.yaml holds: the base, the spec's ``set`` and the trial's values."""
    return spec.preset(overrides_of(spec.space, trial.params, spec.base_values))


def write_best(spec: TuneSpec, study: Any, out: Path) -> Path | None:
    """``best.yaml``: a complete ``/**: ros__parameters:`` preset with a header comment."""
    trial = best_trial(study)
    if trial is None:
        return None
    n_done = counts(study)["finished"]
    tuned = ", ".join(f"{k} = {_fmt(v)}" for k, v in trial.params.items())
    fails = trial.user_attrs.get("failed_runs", 0)
    header = [
        f"# arnnedvsc tune: the best of {n_done} trials is #{trial.number}, score "
        f"{trial.value:.6g} (the mean over its {trial.user_attrs.get('runs', '?')} runs, "
        f"{fails} failed; lower is better)",
        f"# spec: {spec.path} (sha256 {spec.digest[:16]})",
        f"# date: {dt.datetime.now(dt.UTC).strftime('%Y-%m-%dT%H:%M:%SZ')}",
        f"# tuned: {tuned}",
        f"# {versus_base(spec, study)}",
        "# Check it: arnnedvsc sim --config best.yaml --out out/check (docs/tuning.md).",
    ]
    path = out / BEST
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text("\n".join(header) + "\n" + params.to_preset(best_values(spec, trial)))
    tmp.replace(path)  # never a half-written best.yaml
    return path


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _reason(t: Any, redone_as: dict[int, int]) -> str:
    a = t.user_attrs
    if "invalid" in a:
        return f"invalid: {a['invalid']}"
    if "pruned_after" in a:
        return f"pruned after scenario {a['pruned_after']}"
    if "error" in a:
        return f"error: {a['error']}"
    if t.number in redone_as:
        return f"interrupted; redone as #{redone_as[t.number]}"
    if t.state.name == "RUNNING":
        return "running"
    if a.get("base"):
        return "the base preset's values"
    return "; ".join(a.get("failures", []))


def trial_rows(spec: TuneSpec, study: Any) -> list[dict[str, Any]]:
    """One row per trial: number, state, score (a pruned trial's running mean is its
    partial_score), reason, runs, failed runs, every searched key, and the mean score of
    each scenario it ran."""
    trials = study.get_trials(deepcopy=False)
    redone_as = {t.user_attrs["redo_of"]: t.number for t in trials
                 if "redo_of" in t.user_attrs}
    scen = [s for s, _ in spec.groups({})]
    rows = []
    for t in trials:
        row: dict[str, Any] = {
            "number": t.number, "state": t.state.name,
            "score": t.value if t.state.name == "COMPLETE" else None,
            "partial_score": t.value if t.state.name == "PRUNED" else None,
            "reason": _reason(t, redone_as), "runs": t.user_attrs.get("runs", 0),
            "failed_runs": t.user_attrs.get("failed_runs", 0),
            "redo_of": t.user_attrs.get("redo_of", ""),
            "duration_s": t.duration.total_seconds() if t.duration else None}
        for d in spec.space:
            row[d.key] = t.params.get(d.key)
        for s in scen:
            row[f"score:{s}"] = t.user_attrs.get(f"score:{s}")
        rows.append(row)
    return rows


def write_trials(spec: TuneSpec, study: Any, out: Path) -> Path:
    rows = trial_rows(spec, study)
    path = out / TRIALS
    cols = list(rows[0]) if rows else ["number", "state", "score", "reason"]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    return path


def importances(study: Any) -> dict[str, float]:
    """Parameter importances (PED-ANOVA, no scikit-learn); {} with too few trials."""
    import optuna

    try:
        return optuna.importance.get_param_importances(
            study, evaluator=optuna.importance.PedAnovaImportanceEvaluator())
    except (ValueError, RuntimeError, ZeroDivisionError):
        return {}


def plot_study(study: Any, out: Path, dpi: int = 100) -> list[Path]:
    """history.png (every trial's score and the best so far) and importances.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.trial import TrialState

    written = []
    trials = study.get_trials(deepcopy=False)
    fig, ax = plt.subplots(figsize=(7, 4))
    done = [t for t in trials if t.state == TrialState.COMPLETE and t.value is not None]
    pruned = [t for t in trials if t.state == TrialState.PRUNED]
    if done:
        ax.plot([t.number for t in done], [t.value for t in done], "o", ms=3, label="complete")
        best, xs, ys = math.inf, [], []
        for t in sorted(done, key=lambda t: t.number):
            best = min(best, t.value)
            xs.append(t.number)
            ys.append(best)
        ax.step(xs, ys, where="post", color="k", lw=1.2, label="best so far")
    if pruned:  # a partial score is over the first scenarios only: not on the score axis
        ax.plot([t.number for t in pruned], [0.03] * len(pruned), "|", ms=8, color="gray",
                transform=ax.get_xaxis_transform(), label="pruned or invalid")
    vals = [t.value for t in done]
    if vals and min(vals) > 0 and max(vals) > 10 * min(vals):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("score (lower is better)")
    ax.set_title("optimisation history")
    ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(out / "history.png")
    fig.savefig(written[-1], dpi=dpi)
    plt.close(fig)

    imp = importances(study)
    fig, ax = plt.subplots(figsize=(7, 0.35 * max(len(imp), 3) + 1.2))
    if imp:
        names = list(imp)[::-1]
        ax.barh(names, [imp[n] for n in names])
        ax.set_xlabel("importance (PED-ANOVA, normalised)")
    else:
        ax.text(0.5, 0.5, "too few complete trials", ha="center", va="center")
    ax.set_title("parameter importances")
    fig.tight_layout()
    written.append(out / "importances.png")
    fig.savefig(written[-1], dpi=dpi)
    plt.close(fig)
    return written
