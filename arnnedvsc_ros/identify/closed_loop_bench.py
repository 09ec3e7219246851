"""The 1.2x target: the robot preset built on the identified model, over the gallery's scenarios.

For a gallery robot and a seeded truth (accuracy_bench.off_robot: every constant +-30 %), the
60 s excitation is identified; then every run of config/sweep_gallery.yaml's ``robot``
controller (its scenarios, ``seeds`` seeds) runs twice on a plant with the TRUE constants
(the scenario applied to them): once with the controller's nominal model (and the gains
derived from it) on the identified constants, once on the true ones. The figures are the
path error after the ramp and the wheel ground-speed error after the ramp
sqrt(e_v^2 + (L/2)^2 e_w^2) of the true motion, identified over true: the mean over the runs
of each, and the worst scenario's (its seeds' mean).

    python -m arnnedvsc_ros.identify.closed_loop_bench [--truths 2] [--seeds 2] [ROBOT ...]
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.identify.accuracy_bench import ROBOTS, identify_case

GALLERY = ROBOTS.parent / "sweep_gallery.yaml"


def scenario_runs(robot: Path, seeds: int) -> list[dict[str, Any]]:
    """The gallery spec's runs of the robot's own preset (controller ``robot``), seeds
    0 .. seeds - 1: (scenario, seed, validated values)."""
    from arnnedvsc_ros.sweep.spec import expand, load_spec

    spec = load_spec(GALLERY)
    spec = {**spec, "base": str(robot), "seeds": seeds,
            "controllers": {"robot": spec["controllers"]["robot"]}}
    return [{"scenario": r.scenario, "seed": r.seed, "values": r.values} for r in expand(spec)]


def _dmr(values: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in values.items() if k.startswith("dmr.")}


def run_pair(task: dict[str, Any]) -> dict[str, Any]:
    """One scenario run on the true plant: the errors after the ramp with the controller's
    model = ``task['model']`` (dmr.*) [path m, speed m/s]."""
    from arnnedvsc_ros.core.simulation.fast import simulate_fast
    from arnnedvsc_ros.core.simulation.metrics import tracking_error
    from arnnedvsc_ros.offline import metrics_of

    values = task["values"]
    ctrl = params.validate({**values, **task["model"]})
    plant = params.validate({**values, **task["truth"]})
    tr = simulate_fast(factory.build_controller(ctrl), factory.build_plant(plant),
                       factory.build_reference(values), factory.steps_of(values),
                       values["sample_time"])
    m = metrics_of(tr, values)
    half = 0.5 * values["dmr.wheel_separation"]
    return {"scenario": task["scenario"], "which": task["which"],
            "path": float(m["pos_rms_after_ramp"]),
            "speed": float(tracking_error(m, half, after_ramp=True))}


def ratios(records: list[dict[str, Any]]) -> dict[str, float]:
    """identified / true of the mean over the runs, and of the worst scenario (seeds'
    means), for the path and the speed errors."""
    out: dict[str, float] = {}
    for metric in ("path", "speed"):
        def mean(which: str, sc: str | None = None, metric: str = metric) -> float:
            return float(np.mean([r[metric] for r in records if r["which"] == which
                                  and (sc is None or r["scenario"] == sc)]))
        out[f"{metric}_ratio"] = mean("identified") / mean("true")
        per = {sc: mean("identified", sc) / mean("true", sc)
               for sc in dict.fromkeys(r["scenario"] for r in records)}
        worst = max(per, key=per.get)
        out[f"{metric}_worst_ratio"] = per[worst]
        out[f"_{metric}_worst_scenario"] = worst
        out[f"{metric}_true_mm"] = 1e3 * mean("true")
    return out


def closed_loop_case(robot: Path, seed: int, seeds: int = 2, workers: int = 2
                     ) -> dict[str, Any]:
    """Identify the truth of ``seed`` and run the scenarios with both models."""
    fig = identify_case(robot, 60.0, seed)
    truth = _dmr(fig["_truth"])
    models = {"identified": _dmr(fig["_identified"]), "true": truth}
    tasks = [{**run, "which": w, "model": m, "truth": truth}
             for run in scenario_runs(robot, seeds) for w, m in models.items()]
    with ProcessPoolExecutor(workers) as ex:
        records = list(ex.map(run_pair, tasks, chunksize=4))
    return {**ratios(records), "identify_worst_error_pct": fig["identify_worst_error_pct"],
            "runs": len(records)}


def table(truths: int = 2, seeds: int = 2, names: list[str] | None = None,
          workers: int = 2) -> list[str]:
    """One line per robot and truth (seeds 3, 4, ...)."""
    rows = ["| robot | truth seed | path after the ramp, identified / true (worst scenario) | "
            "[v, w] after the ramp, identified / true (worst scenario) | true path error |",
            "|---|---|---|---|---|"]
    for cfg in sorted(ROBOTS.glob("*.yaml")):
        if names and cfg.stem not in names:
            continue
        for seed in range(3, 3 + truths):
            r = closed_loop_case(cfg, seed, seeds, workers)
            rows.append(f"| {cfg.stem} | {seed} | {r['path_ratio']:.3f}x "
                        f"({r['path_worst_ratio']:.3f}x, {r['_path_worst_scenario']}) | "
                        f"{r['speed_ratio']:.3f}x ({r['speed_worst_ratio']:.3f}x, "
                        f"{r['_speed_worst_scenario']}) | {r['path_true_mm']:.3g} mm |")
            print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m arnnedvsc_ros.identify.closed_loop_bench",
                                 description="the robot preset on the identified model "
                                 "against the true constants, over the gallery's scenarios")
    ap.add_argument("robots", nargs="*", help="config/robots/ names (default: all)")
    ap.add_argument("--truths", type=int, default=2, help="truths per robot (seeds 3, ...)")
    ap.add_argument("--seeds", type=int, default=2, help="scenario seeds per truth")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    print("\n".join(table(a.truths, a.seeds, a.robots, a.workers)))
