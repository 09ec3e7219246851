"""``arnnedvsc robustness``: run the report's sweep and write docs/robustness.md.

``arnnedvsc robustness --out docs/robustness`` runs ``config/sweep_full.yaml`` (resumable, in
``--work``), then writes ``docs/robustness.md`` (the ``--out`` folder's name + ``.md``) and its
PNGs and ``results.csv`` in ``docs/robustness/``. Every number in the page is computed from
the runs of that command; the explanations are fixed text and say what they rest on.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NAME = "robustness"
ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "config" / "sweep_full.yaml"
COMPARED = ("robot", "paper", "dvsc", "pi")  # the spec's controllers that are not ablations
WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def ablations(spec: Path = SPEC) -> list[str]:
    """The spec's controllers beside the four compared ones: the ablations of the robot."""
    from arnnedvsc_ros.params import load_yaml

    try:
        doc = load_yaml(spec.read_text())
        return [str(c) for c in doc.get("controllers", {}) if c not in COMPARED]
    except Exception:  # no spec here (an installed package without config/): say less
        return []


def _help() -> str:
    n = len(ablations())
    count = WORDS[n] if n < len(WORDS) else str(n)
    return (f"Run the robustness sweep (robot ARNNEDVSC, paper ARNNEDVSC, DVSC, PI and {count} "
            f"ablations of the robot, from {SPEC.name}) and write docs/robustness.md.")


HELP = _help()
FAIL_V, FAIL_W = 0.05, 0.05  # steady-state true RMS error above which a run "fails to track"
ROBOT = "robot"
KNOWN = "known_model"  # robot_no_learning with the true robot's constants as its model
OTHERS = ("paper", "dvsc", "pi")  # the robot preset is compared with these
# the scenarios with a model error (the robot's network must carry it: issue 8, "Adapts")
MODEL_ERROR = ("mass_0.7", "mass_1.5", "friction_0.5", "friction_1.5", "resistance_1.2",
               "floor_change", "payload")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="docs/robustness",
                   help="folder for the PNGs and results.csv; the page is OUT.md")
    p.add_argument("--spec", default=str(SPEC), help="sweep spec (default sweep_full.yaml)")
    p.add_argument("--work", default="out/robustness",
                   help="the sweep's run store (resumable)")
    p.add_argument("--workers", type=int, default=None, help="local processes (all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--tuned", metavar="PRESET", default=None,
                   help="also run a tuned preset (an `arnnedvsc tune` best.yaml) as the "
                   "controller 'tuned', and compare the tune's score of it and of the robot "
                   "preset over the page's runs")
    p.add_argument("--tune-spec", default=str(ROOT / "config" / "tune_robot.yaml"),
                   help="the tune spec whose objective scores --tuned (default tune_robot.yaml)")
    p.add_argument("--seeds", type=int, default=None,
                   help="use seeds 0..N-1 instead of the spec's (a quicker, coarser page)")
    p.add_argument("--quiet", action="store_true")



def tracking_error(row: Mapping[str, Any], half_track: float, after_ramp: bool = False) -> float:
    """RMS wheel ground-speed error sqrt(e_v^2 + (L/2)^2 e_w^2) [m/s] (true outputs), over the
    whole run or after the ramp."""
    suffix = "_steady" if after_ramp else ""
    v, w = row.get(f"rms_v_true{suffix}"), row.get(f"rms_omega_true{suffix}")
    if not isinstance(v, float) or not isinstance(w, float):
        return math.nan
    return math.sqrt(v * v + (half_track * w) ** 2)


def failed(row: Mapping[str, Any]) -> str:
    """Why a run failed ('' if it did not)."""
    if row.get("status") != "ok":
        return str(row.get("status"))
    v, w = row.get("rms_v_true_steady"), row.get("rms_omega_true_steady")
    why = []
    if not isinstance(v, float) or v > FAIL_V:
        why.append("v")
    if not isinstance(w, float) or w > FAIL_W:
        why.append("omega")
    return "+".join(why)


def _median(vals: Sequence[Any]) -> float:
    a = np.array([v for v in vals if isinstance(v, float) and math.isfinite(v)])
    return float(np.median(a)) if a.size else math.nan


METRICS = ("err", "err_after", "chattering", "du_max", "saturation_fraction",
           "pos_rms_after_ramp", "rms_v_true_steady", "rms_omega_true_steady", "ramp_share")
SLOW = ("robot_slow_feedback", "robot_slow_feedback_no_learning")  # the feedback ablation


def ramp_share(err: float, after: float, duration: float, ramp: float) -> float:
    """The share of a run's squared tracking error that falls inside the ramp:
    1 - after^2 (T - T_r) / (err^2 T), from the whole-run and after-ramp RMS errors."""
    if not (err > 0.0 and math.isfinite(after)):
        return math.nan
    return 1.0 - after * after * (duration - ramp) / (err * err * duration)


def summarise(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """scenario -> controller -> {metric: median over the seeds, n, fails}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        out[sc] = {}
        for ct in dict.fromkeys(r["controller"] for r in rows):
            rs = [r for r in rows if r["scenario"] == sc and r["controller"] == ct]
            if not rs:
                continue
            d: dict[str, Any] = {"n": len(rs)}
            for m in METRICS:
                d[m] = _median([r.get(m) for r in rs])
            d["du_max_worst"] = max((r.get("du_max") for r in rs
                                     if isinstance(r.get("du_max"), float)), default=math.nan)
            fails = [failed(r) for r in rs]
            d["fails"] = sum(bool(f) for f in fails)
            out[sc][ct] = d
    return out


def _f(x: float, nd: int = 3) -> str:
    if not isinstance(x, float | int) or not math.isfinite(x):
        return "–"
    if x != 0 and (abs(x) < 10 ** -nd or abs(x) >= 1e4):
        return f"{x:.1e}"
    return f"{x:.{nd}g}"


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# --- feasibility ----------------------------------------------------------------------------

def steady_voltages(values: Mapping[str, Any], v: float, w: float,
                    extra: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float, float]:
    """(u_l, u_r, the larger wheel force) the TRUE robot of ``values`` needs to hold the rates
    (v, w) in steady state: slip friction (40) plus ``extra`` [N, N m] against the motion,
    currents from (33)-(34) with zero acceleration, voltages from (35)-(36) with di/dt = 0."""
    from arnnedvsc_ros.core.plants.dmr import DMRParams, steady_state
    from arnnedvsc_ros.core.scenarios import Scenario, scale_friction, true_params

    sc = Scenario.from_values(values)
    p = true_params(DMRParams.from_values(values), sc)
    if sc.kind == "floor_change":
        p = scale_friction(p, sc.floor_friction_scale)
    force = p.force_law().slip(v) + extra[0]
    torque = p.torque_law().slip(w) + extra[1]
    ul, ur, il, ir = steady_state(p, v, w, force, torque)
    kl, kr = p.force_gains()
    return ul, ur, max(abs(kl * il), abs(kr * ir))


def feasibility(runs: Sequence[Any]) -> dict[str, tuple[float, float]]:
    """scenario -> (largest steady |u| [V], largest wheel force [N]) over its runs' circles
    (the disturbance pulse counted against the motion)."""
    out: dict[str, tuple[float, float]] = {}
    for r in runs:
        vals = r.values
        w = vals["reference.omega"]
        v = vals["reference.radius"] * w
        extra = (0.0, 0.0)
        if vals["plant.scenario"] == "disturbance":
            extra = (abs(vals["scenario.disturbance_force"]),
                     abs(vals["scenario.disturbance_torque"]))
        ul, ur, f = steady_voltages(vals, v, w, extra)
        u0, f0 = out.get(r.scenario, (0.0, 0.0))
        out[r.scenario] = (max(u0, abs(ul), abs(ur)), max(f0, f))
    return out


def known_model_tasks(runs: Sequence[Any]) -> list[dict[str, Any]]:
    """The known-model twins (controller ``known_model``) of the learning-off ablation's runs
    of the constant-mismatch scenarios."""
    from arnnedvsc_ros.sweep.known_model import is_constant_mismatch, known_model_values
    from arnnedvsc_ros.sweep.spec import twin_task

    return [twin_task(r.task(), known_model_values(r.values), KNOWN) for r in runs
            if r.controller == "robot_no_learning" and is_constant_mismatch(r.values)]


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


def uncertainty_study(runs: Sequence[Any], workers: int | None) -> list[dict[str, Any]]:
    """The robot controller's runs of the model-error scenarios, rerun with the estimate and
    the true Delta2 recorded (seed 0 keeps its whole trace for the figure)."""
    from concurrent.futures import ProcessPoolExecutor

    tasks = [{"scenario": r.scenario, "seed": r.seed, "values": r.values, "keep": r.seed == 0}
             for r in runs if r.controller == ROBOT and r.scenario in MODEL_ERROR]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_uncertainty_task, tasks))


def uncertainty_figures(results: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    """One PNG per model-error scenario: Delta2_hat against Delta2 (seed 0), v and w."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for res in results:
        if "trace" not in res:
            continue
        tr = res["trace"]
        t, d, e = np.array(tr["t"]), np.array(tr["delta"]), np.array(tr["delta_hat"])
        fig, axes = plt.subplots(2, 1, figsize=(7.5, 4.2), sharex=True)
        for i, (ax, name) in enumerate(zip(axes, ("v [m/s per step]", "w [rad/s per step]"),
                                           strict=True)):
            ax.plot(t, d[:, i], lw=0.8, color="tab:blue", label="true Delta2")
            ax.plot(t, e[:, i], lw=1.2, color="tab:orange", label="network's estimate")
            ax.set_ylabel(name, fontsize=8)
            ax.grid(True, alpha=0.3)
            lo, hi = np.nanpercentile(np.concatenate([d[:, i], e[:, i]]), [1, 99])
            pad = 0.2 * (hi - lo) + 1e-9
            ax.set_ylim(lo - pad, hi + pad)
        axes[0].legend(fontsize=7, loc="upper right")
        axes[0].set_title(f"{res['scenario']} (seed 0): the lumped uncertainty and its "
                          "estimate", fontsize=9)
        axes[1].set_xlabel("t [s]")
        fig.tight_layout()
        path = out / f"delta_{res['scenario']}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


# --- the page ---------------------------------------------------------------------------------

SCENARIO_TEXT = {
    "nominal": "the true robot is the nominal model's robot (Table I values), exact rates.",
    "encoders_noise": "4096-count wheel encoders (angles quantised to 2 pi / 4096, the rate "
                      "the driver derives from one period's count difference: v in steps "
                      "of 0.049 m/s, w of 0.2 rad/s) plus Gaussian noise of 0.005 m/s and "
                      "0.005 rad/s.",
    "mass_0.7": "mass and yaw inertia x0.7 from the start.",
    "mass_1.5": "mass and yaw inertia x1.5 from the start.",
    "friction_0.5": "every friction constant (Coulomb, Stribeck drop, viscous; force and "
                    "torque) x0.5 from the start.",
    "friction_1.5": "every friction constant x1.5 from the start.",
    "resistance_1.2": "armature resistance x1.2 from the start.",
    "floor_change": "nominal, then every friction constant x1.5 from a time drawn in 5-10 s.",
    "payload": "+10 kg at the body's centre from a time drawn in 0.5-12 s (it matters only "
               "while the robot accelerates: on the steady circle it needs no extra force).",
    "disturbance": "an external force of 15 N and torque of 3 N m on the body for 1 s, from "
                   "a time drawn in 5-9 s.",
    "slip": "each wheel transmits at most 30 N to the ground; a wheel pushed harder spins and "
            "the measured [v, w] is the wheel odometry, not the body's motion.",
    "timing": "every command acts one sample later than the controller's timing model says, "
              "and 5 % of them are lost (the driver holds the last one it received).",
}

CONTROLLER_TEXT = {
    "robot": "the robot-ready ARNNEDVSC, `config/dmr_robot.yaml` (its controller "
             "parameters: internal-model feedback, input hold, surface decay, friction band, "
             "innovation learning, velocity estimator, pose loop; docs/design-notes.md).",
    "paper": "ARNNEDVSC with the paper's Fig. 8 gains (`config/dmr_circle.yaml`), causal "
             "mode, exact nominal model.",
    "dvsc": "DVSC with the paper's Fig. 7 gains.",
    "pi": "one PI per wheel with back-EMF feed-forward and anti-windup "
          "(`core/baseline.py`), tuned on the nominal linear model.",
    "robot_no_learning": "ablation: `robot` with gamma1..3 = 1e-12 (learning off; the "
                         "network's initial output is 0, so it contributes nothing).",
    "robot_no_network": "ablation: `robot` with DVSC as the inner law (the whole network "
                        "off).",
    KNOWN: "`robot_no_learning` whose nominal model holds the true robot's constants (the "
           "constant-mismatch scenarios only; sweep/known_model.py): the scenario's model "
           "error is gone, so it shows how much of the learning-off error those constants "
           "make.",
    "robot_slow_feedback": "ablation: `robot` with the internal-model filter slowed to "
                           "0.05 s (robot.filter_time_constant), so the feedback carries less "
                           "and the network more.",
    "robot_slow_feedback_no_learning": "ablation: `robot_slow_feedback` with learning off.",
    "robot_open_model": "ablation: `robot` with its model run open loop "
                        "(robot.model_correction_time_constant = 0, as before that "
                        "parameter).",
    "tuned": "`robot` with the gains `arnnedvsc tune config/tune_robot.yaml` found "
             "(its best.yaml, given with --tuned).",
}


def tune_scores(records: Sequence[Mapping[str, Any]], objective: Any) -> dict[str, float]:
    """controller -> the tune objective's mean run score over the page's runs (lower is
    better): how a tuned preset and the robot preset compare on the page itself."""
    by: dict[str, list[float]] = {}
    for rec in records:
        by.setdefault(rec["controller"], []).append(objective.run_score(rec)[0])
    return {c: float(np.mean(v)) for c, v in by.items()}


def _ratio(a: float, b: float) -> float:
    return a / b if b and math.isfinite(a) and math.isfinite(b) else math.nan


def targets(summ: Mapping[str, Mapping[str, Mapping[str, Any]]],
            unc: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, bool]]:
    """Issue 8's targets: (what, measured, met)."""
    rows: list[tuple[str, str, bool]] = []
    scen = [s for s in summ if ROBOT in summ[s]]

    def worst(metric: str, where: Sequence[str]) -> tuple[float, str]:
        vals = [(summ[s][ROBOT][metric], s) for s in where]
        return max(vals, key=lambda x: x[0] if math.isfinite(x[0]) else math.inf)

    v, s = worst("chattering", scen)
    rows.append(("chattering <= 0.05 V/step in every scenario", f"worst {_f(v)} ({s})",
                 v <= 0.05))
    v, s = worst("du_max", scen)
    rows.append(("no step above 2 V after 0.1 s, every scenario (median du_max)",
                 f"worst {_f(v)} V ({s})", v <= 2.0))
    v, s = worst("saturation_fraction", scen)
    rows.append(("<= 1 % of steps saturated, every scenario", f"worst {_f(100 * v, 2)} % ({s})",
                 v <= 0.01))
    if "nominal" in summ:
        v = summ["nominal"][ROBOT]["pos_rms_after_ramp"]
        rows.append(("path error after the ramp <= 0.02 m RMS, nominal", f"{_f(v)} m",
                     v <= 0.02))
    v, s = worst("pos_rms_after_ramp", [x for x in scen if x != "slip"])
    rows.append(("path error after the ramp <= 0.05 m RMS, every scenario but slip",
                 f"worst {_f(v)} m ({s})", v <= 0.05))
    bad = []
    for sc in scen:
        best = min(summ[sc][c]["err_after"] for c in OTHERS if c in summ[sc])
        r = _ratio(summ[sc][ROBOT]["err_after"], best)
        if not r <= 1.2:
            bad.append(f"{sc} {_f(r, 2)}x")
    rows.append(("[v, w] error after the ramp within 1.2x of the best other, every scenario",
                 "missed in " + ", ".join(bad) if bad else "all within", not bad))
    bad = []
    for sc in (x for x in MODEL_ERROR if x in summ):
        mine = summ[sc][ROBOT]["err"]
        if any(summ[sc][c]["err"] < mine for c in OTHERS if c in summ[sc]):
            bad.append(sc)
    rows.append(("whole-run error the lowest of the four, every model-error scenario",
                 "not lowest in " + ", ".join(bad) if bad else "lowest in all", not bad))
    ratios = [(sc, _ratio(summ[sc]["robot_no_learning"]["err"], summ[sc][ROBOT]["err"]))
              for sc in MODEL_ERROR if sc in summ and "robot_no_learning" in summ[sc]]
    ok = [r >= 2.0 for _, r in ratios]

    def known(sc: str) -> str:  # what exact knowledge of the true constants gives
        if KNOWN not in summ[sc]:
            return ""
        b = _ratio(summ[sc]["robot_no_learning"]["err"], summ[sc][KNOWN]["err"])
        return f" (known model {_f(b, 2)}x)"

    rows.append(("learning off raises the whole-run error >= 2x, every model-error scenario",
                 ", ".join(f"{sc} {_f(r, 2)}x{known(sc)}" for sc, r in ratios),
                 bool(ok) and all(ok)))
    by_sc: dict[str, list[float]] = {}
    for res in unc:
        by_sc.setdefault(res["scenario"], []).append(res["corr"][1])
    meds = {sc: _median(v) for sc, v in by_sc.items()}
    rows.append(("estimate follows Delta2: correlation >= 0.8 after the ramp (w, median)",
                 ", ".join(f"{sc} {_f(c, 2)}" for sc, c in meds.items()),
                 bool(meds) and all(c >= 0.8 for c in meds.values())))
    if "timing" in summ and "nominal" in summ:
        r = _ratio(summ["timing"][ROBOT]["err_after"], summ["nominal"][ROBOT]["err_after"])
        rp = _ratio(summ["timing"][ROBOT]["pos_rms_after_ramp"],
                    summ["nominal"][ROBOT]["pos_rms_after_ramp"])
        rows.append(("timing faults track within 1.5x of nominal",
                     f"[v, w] error {_f(r, 2)}x, path {_f(rp, 2)}x", r <= 1.5 and rp <= 1.5))
    return rows


def worth_of_learning(summ: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> list[str]:
    """The section that says what turning learning off costs, and what the error is made of."""
    scen = [sc for sc in MODEL_ERROR if sc in summ and "robot_no_learning" in summ[sc]]
    if not scen:
        return []
    lines = ["", "## What learning is worth", "",
             "Medians over the seeds. off/on = the whole-run error of `robot_no_learning` over "
             "`robot`'s, and the same after the ramp; known model = `robot_no_learning`'s over "
             "`known_model`'s: what exact knowledge of the true constants would give the "
             "learning-off controller (near or below 1: its error is not made by the "
             "scenario's constants, and what the network wins it wins by learning more than "
             "them, the breakaway from stick); in ramp = the share of "
             "`robot_no_learning`'s squared error that falls inside the 3 s ramp (mostly the "
             "breakaway of w from stick); slow feedback = the same two ratios with the "
             "internal-model filter slowed to 0.05 s (`robot_slow_feedback*`), and that "
             "controller's whole-run error against `robot`'s.", "",
             "| scenario | off/on, whole run | off/on, after the ramp | known model | in ramp "
             "| slow feedback: off/on | slow feedback: its error / robot's |",
             "|---|---|---|---|---|---|---|"]
    for sc in scen:
        d = summ[sc]
        off = d["robot_no_learning"]
        known = _f(_ratio(off["err"], d[KNOWN]["err"]), 2) if KNOWN in d else "-"
        slow = slow_cost = "-"
        if all(c in d for c in SLOW):
            slow = _f(_ratio(d[SLOW[1]]["err"], d[SLOW[0]]["err"]), 2)
            slow_cost = _f(_ratio(d[SLOW[0]]["err"], d[ROBOT]["err"]), 2)
        lines.append(f"| {sc} | {_f(_ratio(off['err'], d[ROBOT]['err']), 2)} | "
                     f"{_f(_ratio(off['err_after'], d[ROBOT]['err_after']), 2)} | {known} | "
                     f"{_f(100 * off['ramp_share'], 3)} % | {slow} | {slow_cost} |")
    return lines


def write_report(rows: list[dict[str, Any]], out: Path, meta: dict[str, Any],
                 unc: Sequence[Mapping[str, Any]] = (),
                 feasible: Mapping[str, tuple[float, float]] | None = None) -> Path:
    """The markdown page (``out``.md) and its PNGs (in ``out``)."""
    from arnnedvsc_ros.sweep.table import box_plots, write_table

    out.mkdir(parents=True, exist_ok=True)
    half = 0.5 * meta["wheel_separation"]
    for r in rows:
        r["err"] = tracking_error(r, half)
        r["err_after"] = tracking_error(r, half, after_ramp=True)
        r["ramp_share"] = ramp_share(r["err"], r["err_after"], meta["duration"], meta["ramp"])
        r["fail"] = failed(r)
    write_table(rows, out)
    pngs = box_plots(rows, out, metrics=(
        ("err", "whole-run tracking error [m/s]"),
        ("err_after", "tracking error after the ramp [m/s]"),
        ("pos_rms_after_ramp", "path error after the ramp [m]"),
        ("chattering", "chattering, mean |dU| per step [V]"),
        ("du_max", "largest |dU| after 0.1 s [V]"),
    ), dpi=80)
    pngs += uncertainty_figures(unc, out)
    summ = summarise(rows)
    scen = list(summ)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    main = [c for c in ctrls if c != KNOWN]
    n_known = sum(r["controller"] == KNOWN for r in rows)
    known = f", plus {n_known} known-model twins" if n_known else ""
    rel = out.name
    lines = [
        "# Robustness: the robot-ready ARNNEDVSC against the paper's, DVSC and a wheel PI",
        "",
        f"Generated by `arnnedvsc robustness --out {meta['out_arg']}` from "
        f"`{meta['spec']}` (page written at commit `{meta['commit']}`; the runs are kept in "
        "the `--work` store and reused while their parameters and the kernels do not change: "
        f"delete it to recompute): {len(rows)} runs ({len(scen)} scenarios x {len(main)} "
        f"controllers x {meta['seeds']} seeds{known}, {meta['duration']:g} s each, "
        "h = 2.5 ms), computed in "
        f"{meta['wall_s']:.0f} s on {meta['workers']} worker processes "
        f"({meta['runs_per_s']:.2f} runs/s). Every number below comes from those runs (and, "
        "for the estimate of the uncertainty, from the robot controller's runs of the "
        "model-error scenarios rerun with the estimate recorded); `results.csv` beside the "
        "plots has each run.",
        "",
        "The laws and the model are those of [equations.md](equations.md); where the robot "
        "preset goes beyond them, [design-notes.md](design-notes.md) says why.",
        "",
        "## Setup",
        "",
        "* **Controllers:**",
    ]
    lines += [f"  * `{c}`: {CONTROLLER_TEXT.get(c, '')}" for c in ctrls]
    lines += [
        "* **Reference.** A circle from rest with a 3 s ramp; per seed radius U(2.5, 3.25) m "
        "and rate U(0.42, 0.50) rad/s, the same draw for every controller and scenario.",
        "* **Scenarios** (they change the true robot only; the controllers keep the nominal "
        "model). Feasibility: the steady voltages the true robot needs on the fastest "
        "circle of the scenario's runs (zero acceleration, slip friction plus any "
        "disturbance against the motion), against the 24 V supply, and the larger wheel "
        "force against slip's 30 N traction:",
    ]
    for s in scen:
        u, f = (feasible or {}).get(s, (math.nan, math.nan))
        lines.append(f"  * `{s}`: {SCENARIO_TEXT.get(s, '')} Steady |u| <= {_f(u)} V, "
                     f"wheel force <= {_f(f)} N.")
    lines += [
        "* **Metrics** (on the *true* body motion, not the measurement; medians over the "
        "seeds): tracking error = RMS wheel ground-speed error sqrt(e_v^2 + (L/2)^2 e_w^2) "
        "(m/s), over the whole run (`err`) and after the ramp (`after`); path = distance to "
        "the desired pose after the ramp, RMS (m); chat = mean |U(k) - U(k-1)| per step and "
        "wheel (V); du_max = the largest |U(k) - U(k-1)| after the first 0.1 s (V); sat = "
        "fraction of steps at the voltage limit. A run **fails** when its true RMS error "
        f"after the ramp exceeds {FAIL_V} m/s (v) or {FAIL_W} rad/s (w), or it diverges.",
        "",
        "## Targets (issue 8)",
        "",
        "| target | measured | met |",
        "|---|---|---|",
    ]
    lines += [f"| {what} | {val} | {'yes' if ok else '**no**'} |"
              for what, val, ok in targets(summ, unc)]
    if meta.get("tune_scores"):
        ts = meta["tune_scores"]
        lines += ["", "The tune's score (the objective of `config/tune_robot.yaml`, mean over "
                  "every run of the page, lower is better): " + ", ".join(
                      f"`{c}` {_f(v, 4)}" for c, v in ts.items() if c in (ROBOT, "tuned"))
                  + f"; `tuned` is `{meta['tuned']}`: "
                  + ("it equals or beats the robot preset." if ts.get("tuned", math.inf)
                     <= ts.get(ROBOT, -math.inf) else "it does **not** beat the robot preset.")]
    if unc:
        by_sc: dict[str, list[Mapping[str, Any]]] = {}
        for res in unc:
            by_sc.setdefault(res["scenario"], []).append(res)
        lines += ["", "## The network's estimate against the true uncertainty", "",
                  "Medians over the seeds. corr = Pearson correlation of the estimate with "
                  "the true Delta2 after the ramp, and over the whole run (ramp included, "
                  "where Delta2 moves); carried = 1 - RMS(Delta2 - estimate) / RMS(Delta2) "
                  "after the ramp, the share of the uncertainty the network carries (1: all, "
                  "0: none, < 0: worse than none); moves = std(Delta2) / RMS(Delta2) after "
                  "the ramp (0: a constant, which no correlation can follow).", "",
                  "| scenario | corr v | corr w | corr w, whole run | carried v | carried w "
                  "| moves v | moves w |",
                  "|---|---|---|---|---|---|---|---|"]
        for sc, rs in by_sc.items():
            med = [_median([r["corr"][i] for r in rs]) for i in range(2)]
            car = [_median([r["carried"][i] for r in rs]) for i in range(2)]
            mov = [_median([r["moves"][i] for r in rs]) for i in range(2)]
            whole = _median([r["corr_run"][1] for r in rs])
            lines.append(f"| {sc} | {_f(med[0], 2)} | {_f(med[1], 2)} | {_f(whole, 2)} | "
                         f"{_f(car[0], 2)} | {_f(car[1], 2)} | {_f(mov[0], 2)} | "
                         f"{_f(mov[1], 2)} |")
    lines += worth_of_learning(summ)
    lines += ["", "## Per scenario", "",
              "Medians over the seeds (du_max: median and worst); fails = runs that do not "
              "track after the ramp.", ""]
    for s in scen:
        lines += [f"### {s}", "", SCENARIO_TEXT.get(s, ""), "",
                  "| controller | err | after | e_v after | e_w after | path | chat | "
                  "du_max (worst) | sat | fails |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for c, d in summ[s].items():
            lines.append(
                f"| {c} | {_f(d['err'])} | {_f(d['err_after'])} | "
                f"{_f(d['rms_v_true_steady'])} | {_f(d['rms_omega_true_steady'])} | "
                f"{_f(d['pos_rms_after_ramp'])} | {_f(d['chattering'])} | "
                f"{_f(d['du_max'])} ({_f(d['du_max_worst'])}) | "
                f"{_f(d['saturation_fraction'], 2)} | {d['fails']}/{d['n']} |")
        lines.append("")
    lines += ["## Plots", ""]
    lines += [f"![{p.stem}]({rel}/{p.name})" for p in pngs]
    lines += ["", WHY, "## Reproducing", "",
              "`arnnedvsc robustness --out docs/robustness` (resumes from `out/robustness`; "
              "delete it to recompute). The same sweep alone: "
              "`arnnedvsc sweep config/sweep_full.yaml --out out/sweep_full [--workers N] "
              "[--scheduler tcp://HOST:8786]`.", ""]
    page = out.parent / f"{out.name}.md"
    page.write_text("\n".join(lines))
    return page


WHY = """\
## Why

The numbers above are computed; this section is fixed text. It names the mechanism behind
the results and what it rests on; numbers quoted here come from docs/design-notes.md,
which says how each was measured.

* **The paper's law bangs.** Its equivalent control inverts the nominal model over two
  samples, in which one volt moves v by about 4e-5 m/s: every m/s of measurement noise or
  model error becomes ~2e4 V. Closed around the measurement, it chatters at start-up in the
  stick band, and with encoder-level noise or a model error it sits at the supply limits.
  DVSC is the same law without the network, and behaves the same.
* **The robot preset is smooth because the law is closed around its model** (internal-model
  control): the measurement reaches the voltages only through a second-order filter of the
  model error (tau = 18 ms), and the model's -0.97 zero, its friction jump at rest and the
  switching term's start-up bang are taken out (robot.input_hold, robot.friction_band,
  robot.switching_scale). Its feedback has integral action (F(1) = 1), so a constant model
  error leaves no steady-state error with or without the network. The model does not run
  open loop: the part of the model error faster than 0.1 s is moved into the model's state
  (robot.model_correction_*, with the target, so the command does not jump). Open loop
  (`robot_open_model`), an offset from an event the model does not know, such as the
  breakaway from stick, decayed only at the model's own mechanical rate, and the filter's
  lag on that slow change went into the output: open loop, the whole-run error is
  1.06-1.7x the preset's in every scenario, and 4.9x in slip.
* **What the network adds.** It learns the nominal model's one-step error from the measured
  history (Y and U through one low-pass) and corrects the model with it: fast (an output-layer
  step of gamma1 = 9.6 in the normalised gradient) where that error is a bias, a drift or a
  step, hardly at all where it is encoder noise (robot.learning_noise_level scales each step
  by 1 / (1 + (v / s^2)^2), v the running mean of the error's squared sample-to-sample
  change).
  After the ramp it carries all but a few per cent of the true Delta2 in w; it rejects the
  disturbance pulse as a disturbance observer would, as fast as the paper's bang-bang law and
  without its +-24 V; and in the ramp it learns the breakaway of w from stick, where most of
  the learning-off controller's error is made (the internal-model feedback removes a
  constant model error by itself, so without learning the error after the ramp stays small;
  exact knowledge of the true constants, `known_model`, does not remove the breakaway
  either). A slower feedback makes the network more indispensable still, but the robot worse.
  Where the rates come from the 4096-count encoders, the one-step error is quantisation
  noise: the network, by design, learns almost nothing there, and costs nothing.
* **The pose loop.** The paper tracks [v, w] only, so an error made during the ramp is never
  corrected: the paper's preset ends about half a metre off the circle on a nominal robot.
  The robot preset's Kanayama loop (on wheel odometry) brings the path error to millimetres;
  under slip the odometry itself is wrong, which no controller on encoders can see.
* **Slip.** A wheel pushed past its 30 N of traction spins, and its encoder reports a
  motion the body does not make. The robot preset pushes that hard in few runs (in the
  ramp, when w breaks away from stick; docs/design-notes.md counts them), so its median
  error after the ramp is a fifth of the PI's; the runs that do slip track after the ramp at
  1.6-2.9x the PI's median (results.csv), the spinning wheel's rate taken for the body's.
  With its model open loop (`robot_open_model`) it slipped in more runs (13 of 20, not 5):
  error after the ramp 1.5x the PI's, and 2 of 20 runs failed.
* **The PI** is smooth on every scenario but has no pose loop and a slow start.

## The distributed engine

`arnnedvsc sweep --scheduler tcp://HOST:8786` sends the same runs to a Dask distributed
cluster. Dask over Ray: it is pure Python from PyPI (`pip install 'dask[distributed]'`,
pinned in `requirements/dev.txt`), small, needs no daemon beyond `dask scheduler` /
`dask worker` processes a user can start on any machines with the package installed, and
`LocalCluster` gives the test a real multi-process cluster on loopback in a few seconds.
Each run is a pure function of its parameter set, so a Dask run and a local run give
identical results (tested).
"""


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.sweep import execute, expand, load_results, load_spec, rows_of

    spec = load_spec(args.spec)
    if args.seeds is not None:
        if args.seeds < 1:
            print(f"arnnedvsc robustness: --seeds {args.seeds}: needs at least 1",
                  file=sys.stderr)
            return 2
        spec["seeds"] = args.seeds
    if args.tuned:
        tuned = Path(args.tuned).resolve()
        if not tuned.is_file():
            print(f"arnnedvsc robustness: --tuned {args.tuned}: no such preset", file=sys.stderr)
            return 2
        spec["controllers"] = {**spec["controllers"], "tuned": {"preset": str(tuned)}}
    runs = expand(spec)
    tasks = [r.task() for r in runs] + known_model_tasks(runs)
    t0 = time.perf_counter()
    summary = execute(tasks, args.work, args.workers, args.scheduler,
                      progress=not args.quiet)
    wall = time.perf_counter() - t0
    done = load_results(args.work)
    keys = [t["key"] for t in tasks]
    rows = rows_of([done[k] for k in keys if k in done], order=keys)
    # the wall time of the computation (a resumed run reports the runs' own wall time sum)
    compute = wall if summary["skipped"] == 0 else sum(r.get("wall_s") or 0 for r in rows) / (
        args.workers or __import__("os").cpu_count() or 1)
    v0 = runs[0].values
    spec_rel = Path(args.spec).resolve()
    try:
        spec_rel = spec_rel.relative_to(ROOT)
    except ValueError:
        pass
    meta = {"out_arg": args.out, "spec": str(spec_rel), "commit": _git_commit(),
            "seeds": len({r.seed for r in runs}), "duration": v0["sim.duration"],
            "wall_s": compute, "workers": args.workers or __import__("os").cpu_count(),
            "runs_per_s": len(rows) / compute if compute > 0 else math.nan,
            "wheel_separation": v0["dmr.wheel_separation"], "ramp": v0["reference.ramp_time"]}
    if args.tuned:
        from arnnedvsc_ros.tune.spec import load_tune_spec

        meta["tune_scores"] = tune_scores([done[k] for k in keys if k in done],
                                          load_tune_spec(args.tune_spec).objective)
        meta["tuned"] = args.tuned
    unc = uncertainty_study(runs, args.workers)
    page = write_report(rows, Path(args.out), meta, unc, feasibility(runs))
    print(json.dumps({**summary, "page": str(page)}, indent=2))
    print(f"wrote {page}", file=sys.stderr)
    return 0
