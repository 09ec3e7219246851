"""The robustness page's study: its runs, their twins, and what they are measured against.

The page (``arnnedvsc robustness``) has two studies. The paper robot's (``config/
sweep_full.yaml``: twelve scenarios x the four compared controllers and the robot preset's
ablations) and the gallery's (``config/sweep_gallery.yaml`` run once per robot of
``config/robots/``, each robot's own preset as the spec's ``base``). Beside the runs: the
known-model twins of the learning-off runs of the constant-mismatch scenarios, the network's
estimate against the true uncertainty, and the steady voltages each scenario needs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros.core.plants.dmr_model import steady_voltages
from arnnedvsc_ros.core.simulation.scenarios import steady_true_params
from arnnedvsc_ros.sweep.known_model import is_constant_mismatch, known_model_values
from arnnedvsc_ros.sweep.spec import RunSpec, expand, twin_task
from arnnedvsc_ros.sweep.summary import median

KNOWN = "known_model"  # robot_no_learning with the true robot's constants as its model
NO_LEARNING = "robot_no_learning"


def gallery_runs(spec: Mapping[str, Any], robots: Mapping[str, Path]
                 ) -> dict[str, list[RunSpec]]:
    """robot -> the runs of ``spec`` with that robot's preset as its base."""
    return {name: expand({**spec, "base": str(path)}) for name, path in robots.items()}


def known_model_tasks(runs: Sequence[RunSpec]) -> list[dict[str, Any]]:
    """The known-model twins (controller ``known_model``) of the learning-off runs of the
    constant-mismatch scenarios."""
    return [twin_task(r.task(), known_model_values(r.values), KNOWN) for r in runs
            if r.controller == NO_LEARNING and is_constant_mismatch(r.values)]


def feasibility(runs: Sequence[RunSpec]) -> dict[str, tuple[float, float]]:
    """scenario -> (largest steady |u| [V], largest wheel force [N]) the true robot needs on
    its runs' circles (a disturbance pulse counted against the motion)."""
    out: dict[str, tuple[float, float]] = {}
    for r in runs:
        vals = r.values
        w = vals["reference.omega"]
        v = vals["reference.radius"] * w
        extra = (0.0, 0.0)
        if vals["plant.scenario"] == "disturbance":
            extra = (abs(vals["scenario.disturbance_force"]),
                     abs(vals["scenario.disturbance_torque"]))
        ul, ur, f = steady_voltages(steady_true_params(vals), v, w, extra)
        u0, f0 = out.get(r.scenario, (0.0, 0.0))
        out[r.scenario] = (max(u0, abs(ul), abs(ur)), max(f0, f))
    return out


def odometry_floor(values: Mapping[str, Any]) -> float:
    """The path error after the ramp, RMS [m], of a robot that follows the reference exactly
    *in its wheel odometry* while its true wheel radius and separation are the scenario's:
    the least any controller steering on encoders alone can make. The wheels' true ground
    speeds are s_r times the odometry's, so each sample's step along the desired path, ds
    and dtheta, is s_r ds and s_r dtheta / s_L on the ground (chained from the reference's
    start pose, each step along its mid heading)."""
    from arnnedvsc_ros.factory import build_reference

    if values["plant.scenario"] != "mismatch":
        return 0.0
    s_r, s_l = values["scenario.wheel_radius_scale"], values["scenario.wheel_separation_scale"]
    if s_r == 1.0 and s_l == 1.0:
        return 0.0
    ref = build_reference(values)
    h = values["sample_time"]
    t = np.arange(round(values["sim.duration"] / h) + 1) * h
    desired = np.array([ref.pose(x) for x in t])
    dth = np.diff(np.unwrap(desired[:, 2]))
    ds = np.hypot(np.diff(desired[:, 0]), np.diff(desired[:, 1]))
    th = desired[0, 2] + np.concatenate(([0.0], np.cumsum(s_r * dth / s_l)))
    mid = 0.5 * (th[1:] + th[:-1])
    x = desired[0, 0] + np.concatenate(([0.0], np.cumsum(s_r * ds * np.cos(mid))))
    y = desired[0, 1] + np.concatenate(([0.0], np.cumsum(s_r * ds * np.sin(mid))))
    late = t >= values["reference.ramp_time"]
    dist = np.hypot(x - desired[:, 0], y - desired[:, 1])[late]
    return float(np.sqrt(np.mean(dist ** 2)))


def tune_scores(records: Sequence[Mapping[str, Any]], objective: Any) -> dict[str, float]:
    """controller -> the tune objective's mean run score over the page's runs (lower is
    better): how a tuned preset and the robot preset compare on the page itself."""
    by: dict[str, list[float]] = {}
    for rec in records:
        by.setdefault(rec["controller"], []).append(objective.run_score(rec)[0])
    return {c: float(np.mean(v)) for c, v in by.items()}


# --- the network's estimate against the truth -------------------------------------------------

def _uncertainty_task(task: dict[str, Any]) -> dict[str, Any]:
    from arnnedvsc_ros.sweep.uncertainty import correlation_after, uncertainty_trace

    tr = uncertainty_trace(task["values"])
    t0 = task["values"]["reference.ramp_time"]
    corr = correlation_after(tr, t0)
    sel = (tr["t"] >= t0) & np.isfinite(tr["delta"]).all(axis=1)
    d, e = tr["delta"][sel], tr["delta_hat"][sel]
    carried = [1.0 - float(np.sqrt(np.mean((d[:, i] - e[:, i]) ** 2))
                           / np.sqrt(np.mean(d[:, i] ** 2))) for i in range(2)]
    # how much Delta2 moves after the ramp, against its size: std / RMS
    moves = [float(np.std(d[:, i]) / np.sqrt(np.mean(d[:, i] ** 2))) for i in range(2)]
    out = {"scenario": task["scenario"], "seed": task["seed"], "corr": corr, "carried": carried,
           "corr_run": correlation_after(tr, 0.0), "moves": moves}
    if task.get("keep"):
        out["trace"] = {k: np.asarray(v).tolist() for k, v in tr.items()}
    return out


def uncertainty_study(runs: Sequence[RunSpec], scenarios: Sequence[str], controller: str,
                      workers: int | None, store: Path | None = None) -> list[dict[str, Any]]:
    """``controller``'s runs of ``scenarios``, rerun with the network's estimate and the true
    Delta2 recorded (seed 0 keeps its whole trace for the figure). With ``store`` (a folder)
    each result is kept in its ``uncertainty.jsonl`` under the run's key and reused."""
    tasks = [{"scenario": r.scenario, "seed": r.seed, "values": r.values, "keep": r.seed == 0,
              "key": r.key} for r in runs if r.controller == controller
             and r.scenario in scenarios]
    path = store / "uncertainty.jsonl" if store is not None else None
    done: dict[str, dict[str, Any]] = {}
    if path is not None and path.is_file():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:  # a torn last line: that run is redone
                continue
            done[rec["key"]] = rec["result"]
    todo = [t for t in tasks if t["key"] not in done]
    if todo:
        with ProcessPoolExecutor(workers) as ex:
            fresh = list(ex.map(_uncertainty_task, todo))
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("a") as f:
                for t, res in zip(todo, fresh, strict=True):
                    f.write(json.dumps({"key": t["key"], "result": res}) + "\n")
        done.update({t["key"]: res for t, res in zip(todo, fresh, strict=True)})
    return [done[t["key"]] for t in tasks]


def uncertainty_medians(results: Sequence[Mapping[str, Any]]
                        ) -> dict[str, dict[str, list[float]]]:
    """scenario -> {corr, carried, moves: [v, w] medians over the seeds, corr_run: [.., w]}."""
    by_sc: dict[str, list[Mapping[str, Any]]] = {}
    for res in results:
        by_sc.setdefault(res["scenario"], []).append(res)
    return {sc: {k: [median([r[k][i] for r in rs]) for i in range(2)]
                 for k in ("corr", "carried", "moves", "corr_run")}
            for sc, rs in by_sc.items()}
