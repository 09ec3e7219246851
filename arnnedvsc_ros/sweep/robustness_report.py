"""The robustness page written: both studies' rows summed up, the figures drawn, the template
filled (``arnnedvsc robustness``)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arnnedvsc_ros.core.simulation.metrics import ramp_share, tracking_error
from arnnedvsc_ros.params import load_yaml, read_preset, validate
from arnnedvsc_ros.plots import uncertainty_figures
from arnnedvsc_ros.sweep import gallery_page as gp
from arnnedvsc_ros.sweep import robustness_page as pp
from arnnedvsc_ros.sweep.robustness import (
    KNOWN,
    feasibility,
    odometry_floor,
    uncertainty_medians,
    uncertainty_study,
)
from arnnedvsc_ros.sweep.summary import FAIL_V, FAIL_W, failed, summarise
from arnnedvsc_ros.sweep.table import box_plots, write_table

BOXES = (("err", "whole-run tracking error [m/s]"),
         ("err_after", "tracking error after the ramp [m/s]"),
         ("pos_rms_after_ramp", "path error after the ramp [m]"),
         ("chattering", "chattering, mean |dU| per step [V]"),
         ("du_max", "largest |dU| after 0.1 s [V]"))


def add_errors(row: dict[str, Any], half: float, duration: float, ramp: float) -> None:
    """The row's whole-run and after-the-ramp [v, w] errors and the ramp's share of them."""
    row["err"] = tracking_error(row, half)
    row["err_after"] = tracking_error(row, half, after_ramp=True)
    row["ramp_share"] = ramp_share(row["err"], row["err_after"], duration, ramp)


def _size(n_runs: int, n_scen: int, n_ctrl: int, seeds: int, duration: float, extra: str = ""
          ) -> str:
    return (f"{n_runs} runs ({n_scen} scenarios x {n_ctrl} controllers x {seeds} seeds{extra}, "
            f"{duration:g} s each, h = 2.5 ms)")


def paper_fields(meta: Mapping[str, Any], runs: Sequence[Any], rows: list[dict[str, Any]],
                 out: Path, text: Mapping[str, Any], workers: int | None,
                 store: Path | None = None) -> dict[str, str]:
    """The paper robot's study: its template fields, its table, box plots and figures."""
    half = 0.5 * meta["wheel_separation"]
    for r in rows:
        add_errors(r, half, meta["duration"], meta["ramp"])
        r["fail"] = failed(r)
    write_table(rows, out)
    pngs = box_plots(rows, out, metrics=BOXES, dpi=80)
    model_error = pp.model_error_scenarios(runs)
    unc = uncertainty_study(runs, model_error, pp.ROBOT, workers, store)
    pngs += uncertainty_figures(unc, out)
    med = uncertainty_medians(unc)
    summ = summarise(rows)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    n_known = sum(r["controller"] == KNOWN for r in rows)
    size = _size(len(rows), len(summ), len([c for c in ctrls if c != KNOWN]), meta["seeds"],
                 meta["duration"], f", plus {n_known} known-model twins" if n_known else "")
    feas = feasibility(runs)
    extra = {s: f" Steady |u| <= {pp.fmt(u)} V, wheel force <= {pp.fmt(f)} N."
             for s, (u, f) in feas.items()}
    targets = pp.paper_targets(summ, med, model_error)
    missed = [w for w, _, ok in targets if not ok]
    verdict = (f"{len(targets) - len(missed)} of {len(targets)} met"
               + ("." if not missed else "; missed: " + "; ".join(missed) + "."))
    tune = ""
    if meta.get("tune_scores"):
        ts = meta["tune_scores"]
        better = ts.get("tuned", math.inf) <= ts.get(pp.ROBOT, -math.inf)
        tune = ("\nThe tune's score (the objective of `config/tune_robot.yaml`, mean over "
                "every run of the page, lower is better): " + ", ".join(
                    f"`{c}` {pp.fmt(v, 4)}" for c, v in ts.items() if c in (pp.ROBOT, "tuned"))
                + f"; `tuned` is `{meta['tuned']}`: "
                + ("it equals or beats the robot preset.\n" if better
                   else "it does **not** beat the robot preset.\n"))
    return {
        "paper_size": size, "paper_spec": meta["spec"], "paper_runs": size,
        "paper_wall": f"{meta['wall_s']:.0f}", "paper_rate": f"{meta['runs_per_s']:.2f}",
        "workers": str(meta["workers"]), "paper_verdict": verdict,
        "paper_controllers": pp.bullets(ctrls, text["controllers"]),
        "paper_scenarios": pp.bullets(list(summ), text["scenarios"], extra),
        "fail_v": f"{FAIL_V}", "fail_w": f"{FAIL_W}",
        "paper_targets": pp.targets_table(targets), "tune_scores": tune,
        "paper_uncertainty": pp.uncertainty_table(med),
        "paper_learning": pp.learning_table(summ, model_error),
        "paper_tables": pp.scenario_tables(summ, text["scenarios"]),
        "plots": "\n".join(f"![{p.stem}]({out.name}/{p.name})" for p in pngs),
    }


def gallery_fields(meta: Mapping[str, Any], gallery: Mapping[str, Sequence[Any]],
                   rows: Mapping[str, list[dict[str, Any]]],
                   values: Mapping[str, Mapping[str, Mapping[str, Any]]],
                   robots: Mapping[str, Path], out: Path, text: Mapping[str, Any]
                   ) -> dict[str, str]:
    """The gallery's template fields and its table (``gallery/results.csv``): ``rows`` and
    ``values`` (run key -> parameter set, the known-model twins' too) per robot."""
    summs, targets, model_error, lines = {}, {}, {}, []
    every: list[dict[str, Any]] = []
    for name, runs in gallery.items():
        preset = validate(read_preset(robots[name]))
        rs = rows[name]
        floors: dict[tuple[str, int], float] = {}
        for r in rs:
            vals = values[name][r["key"]]
            at = (r["scenario"], r["seed"])
            if at not in floors:  # the same circle and true wheels for every controller
                floors[at] = odometry_floor(vals) if r["controller"] != KNOWN else 0.0
            add_errors(r, 0.5 * preset["dmr.wheel_separation"], vals["sim.duration"],
                    vals["reference.ramp_time"])
            gp.add_relative(r, vals, floors[at])
            r["robot"] = name
        every += rs
        summs[name] = summarise(rs, gp.GALLERY_METRICS)
        model_error[name] = pp.model_error_scenarios(runs)
        targets[name] = gp.targets(summs[name], rs, model_error[name])
        steady = max(u for u, _ in feasibility(runs).values())
        lines.append(f"  * `{name}`: " + gp.robot_line(
            preset, text["gallery_robots"].get(name, name), steady) + ".")
    if every:
        (out / "gallery").mkdir(parents=True, exist_ok=True)
        write_table(every, out / "gallery")
    n_scen = len(next(iter(summs.values()), {}))
    size = (f"{sum(len(r) for r in rows.values())} runs: {len(gallery)} robots x {n_scen} "
            f"scenarios x {len(gp.COMPARED)} controllers x {meta['gallery_seeds']} seeds, plus "
            "the known-model twins of the learning-off runs of the constant model errors.")
    tables = []
    for name, summ in summs.items():
        tables += [f"#### {name}", "", gp.robot_table(summ), ""]
    return {
        "gallery_size": size, "gallery_spec": meta["gallery_spec"],
        "summary_table": gp.summary_table(targets),
        "summary_notes": gp.floor_notes(summs, model_error),
        "gallery_robots": "\n".join(lines),
        "gallery_controllers": pp.bullets((*gp.COMPARED, KNOWN), text["gallery_controllers"]),
        "gallery_scenarios": pp.bullets(list(next(iter(summs.values()), {})),
                                        text["gallery_scenarios"]),
        "gallery_learning": gp.learning_table(summs, model_error),
        "gallery_tables": "\n".join(tables),
    }


def write_report(out: Path, meta: Mapping[str, Any], runs: Sequence[Any],
                 rows: list[dict[str, Any]], gallery: Mapping[str, Sequence[Any]],
                 gallery_rows: Mapping[str, list[dict[str, Any]]],
                 gallery_values: Mapping[str, Mapping[str, Mapping[str, Any]]],
                 robots: Mapping[str, Path], *, workers: int | None, template: Path,
                 text: Path, store: Path | None = None) -> Path:
    """The page (``out``.md), its PNGs and tables (in ``out``)."""
    out.mkdir(parents=True, exist_ok=True)
    words = load_yaml(text.read_text())
    fields = {"out_arg": meta["out_arg"], "commit": meta["commit"]}
    fields |= paper_fields(meta, runs, rows, out, words, workers, store)
    fields |= gallery_fields(meta, gallery, gallery_rows, gallery_values, robots, out,
                             words)
    page = out.parent / f"{out.name}.md"
    page.write_text(pp.fill(template, fields))
    return page
