"""``arnnedvsc bench --only identify``: identify a 60 s excitation bag, timed.

A robot whose constants differ from config/excitation.yaml's by up to +-30 % (seeded)
records the 60 s experiment with the preset's encoders and a little rate noise; a second,
different experiment (60 % of the supply, 42 s, its ramps to 0.8 of that) is held out. ``python -m
arnnedvsc_ros.identify.accuracy_bench [SECONDS]`` does the same for every robot of config/robots/.
Figures: the wall and CPU seconds of reading the bag and identifying (the command's work
without its plots), the worst error of an identified quantity against the truth, the
held-out NRMSE, and the machine's load (the fit is single-threaded: on an idle machine its
wall time is its CPU time).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.bag.simbag import write_trace
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.simulation.simulate import simulate
from arnnedvsc_ros.identify.data import load_experiment
from arnnedvsc_ros.identify.fit import validate_on
from arnnedvsc_ros.identify.procedure import identify
from arnnedvsc_ros.identify.quantities import dmr_values

CONFIG = Path(__file__).resolve().parents[2] / "config" / "excitation.yaml"
ROBOTS = Path(__file__).resolve().parents[2] / "config" / "robots"
SCALED = ("inertia", "force_viscous", "torque_viscous", "inductance", "back_emf",
          "torque_constant", "resistance", "force_coulomb", "force_stribeck",
          "torque_coulomb", "torque_stribeck", "rotor_inertia")


def off_robot(values: dict, seed: int) -> dict:
    """``values`` with every constant of SCALED times a factor drawn in [0.7, 1.3]."""
    rng = np.random.default_rng(seed)
    t = dict(values)
    for name in SCALED:
        if f"dmr.{name}" not in values:
            continue
        v = values[f"dmr.{name}"]
        t[f"dmr.{name}"] = [x * rng.uniform(0.7, 1.3) for x in v] if isinstance(v, list) \
            else v * rng.uniform(0.7, 1.3)
    for drop, coul in (("dmr.force_stribeck", "dmr.force_coulomb"),
                       ("dmr.torque_stribeck", "dmr.torque_coulomb")):
        t[drop] = [d if abs(d) < abs(c) else 0.9 * c for d, c in zip(t[drop], t[coul],
                                                                       strict=True)]
    t["plant.noise_std"] = [0.002, 0.005]
    return params.validate(t)


def _record(path: Path, values: dict, truth: dict) -> Path:
    tr = simulate(factory.build_controller(values),
                  factory.build_plant({**truth, "seed": values["seed"]}),
                  factory.build_reference(values), factory.steps_of(values),
                  values["sample_time"])
    return write_trace(tr, values, path)


def excitation_of(config: Path | None, duration: float, **over) -> dict:
    """config/excitation.yaml, or a gallery robot's preset running the excitation at 80 % of
    its supply."""
    if config is None:
        return params.load(CONFIG, {"sim.duration": duration,
                                    "excitation.max_duration": duration, **over})
    robot = params.load(config)
    return params.load(config, {"controller.type": "excitation", "sim.duration": duration,
                                "excitation.max_duration": duration,
                                "excitation.max_voltage": 0.8 * robot["plant.supply_voltage"],
                                **over})


def identify_case(config: Path | None = None, duration: float = 60.0, seed: int = 3
                  ) -> dict[str, float]:
    """Record, identify, check: the figures of one robot (see the module docstring)."""
    values = excitation_of(config, duration)
    truth = off_robot(values, seed)
    held = excitation_of(config, 0.7 * duration, **{
        "excitation.max_voltage": 0.6 * values["plant.supply_voltage"], "seed": seed + 1,
        "excitation.ramp_peak": 0.8})  # another design: ramps to 0.8 of its max_voltage
    with tempfile.TemporaryDirectory() as tmp:
        print(f"  recording a {duration:g} s excitation and a held-out one ...",
              file=sys.stderr, flush=True)
        fit_bag = _record(Path(tmp) / "fit", values, truth)
        val_bag = _record(Path(tmp) / "val", held, truth)
        print("  identifying ...", file=sys.stderr, flush=True)
        w0, c0 = time.perf_counter(), time.process_time()
        e = load_experiment(fit_bag)
        known = {k: truth[k] for k in ("dmr.resistance", "dmr.rotor_inertia") if k in truth}
        ident = identify([e], e.values, known)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        held_e = load_experiment(val_bag)
        score, _ = validate_on(ident.result.params, held_e)
        floor, _ = validate_on(DMRParams.from_values(truth), held_e)  # the true constants'
    true_p = DMRParams.from_values(truth)
    r = ident.result
    errors = {q.name: abs(x / q.read(true_p) - 1.0) for q, x in zip(r.quantities, r.estimate,
                                                                    strict=True)}
    worst = max(errors, key=errors.get)
    return {f"identify{duration:g}_wall_s": wall, f"identify{duration:g}_cpu_s": cpu,
            "identify_worst_error_pct": 100.0 * errors[worst],
            "identify_validation_nrmse_pct": 100.0 * float(np.max(score)),
            "identify_validation_nrmse_truth_pct": 100.0 * float(np.max(floor)),
            "identify_load_1min": os.getloadavg()[0],  # wall over CPU: the machine's load
            "_worst": worst, "_kept": [n for n, _ in ident.kept], "_truth": truth,
            "_identified": dmr_values(r.params)}


def tracking_on(config: Path, model: dict, truth: dict) -> float:
    """The robot preset ``config`` with the controller's dmr.* from ``model`` on a plant
    with the dmr.* of ``truth``: the true path's RMS error after the ramp [m]."""
    from arnnedvsc_ros.core.simulation.fast import simulate_fast
    from arnnedvsc_ros.core.simulation.metrics import tracking_metrics

    dmr = {k: v for k, v in model.items() if k.startswith("dmr.")}
    values = params.load(config, dmr)
    plant_values = params.validate({**values, **{k: v for k, v in truth.items()
                                                 if k.startswith("dmr.")}})
    tr = simulate_fast(factory.build_controller(values), factory.build_plant(plant_values),
                       factory.build_reference(values), factory.steps_of(values),
                       values["sample_time"])
    m = tracking_metrics(tr.t, tr.y, tr.yd, tr.u, tr.pose, tr.pose_d, tr.saturated,
                         tr.sigma, steady_from=values["reference.ramp_time"])
    return float(m["pos_rms_after_ramp"])


def identify_benchmark(duration: float = 60.0, seed: int = 3) -> dict[str, float]:
    """``arnnedvsc bench``'s rows: config/excitation.yaml's robot."""
    fig = identify_case(None, duration, seed)
    return {k: v for k, v in fig.items() if not k.startswith("_")}


def gallery(duration: float = 60.0, seed: int = 3, names: list[str] | None = None
            ) -> list[str]:
    """One line per robot of config/robots/ (``python -m arnnedvsc_ros.identify.accuracy_bench
    [SECONDS [ROBOT ...]]``)."""
    rows = ["| robot | worst identified error | held-out NRMSE (true constants) | CPU s | "
            "kept by the rule | path after the ramp, identified / true model |",
            "|---|---|---|---|---|---|"]
    for cfg in sorted(ROBOTS.glob("*.yaml")):
        if names and cfg.stem not in names:
            continue
        f = identify_case(cfg, duration, seed)
        ident = tracking_on(cfg, f["_identified"], f["_truth"])
        true = tracking_on(cfg, f["_truth"], f["_truth"])
        rows.append(f"| {cfg.stem} | {f['identify_worst_error_pct']:.2f} % ({f['_worst']}) | "
                    f"{f['identify_validation_nrmse_pct']:.2f} % "
                    f"({f['identify_validation_nrmse_truth_pct']:.2f} %) | "
                    f"{f[f'identify{duration:g}_cpu_s']:.1f} | {', '.join(f['_kept'])} | "
                    f"{1e3 * ident:.3g} / {1e3 * true:.3g} mm ({ident / true:.2f}x) |")
        print(rows[-1], flush=True)
    return rows


def seeds_table(duration: float = 60.0, seeds: int = 5, names: list[str] | None = None
                ) -> list[str]:
    """The worst identified quantity of each robot over ``seeds`` truths (seeds 3, 4, ...):
    how often a fit lands within 5 %, not only on the one truth of :func:`gallery`."""
    rows = ["| robot | worst identified error per seed | within 5 % | held-out NRMSE, worst "
            "(true constants' floor) |", "|---|---|---|---|"]
    for cfg in sorted(ROBOTS.glob("*.yaml")):
        if names and cfg.stem not in names:
            continue
        cases = [identify_case(cfg, duration, seed) for seed in range(3, 3 + seeds)]
        worst = [f["identify_worst_error_pct"] for f in cases]
        nrmse = [f["identify_validation_nrmse_pct"] for f in cases]
        floor = [f["identify_validation_nrmse_truth_pct"] for f in cases]
        each = "; ".join(f"{w:.3g} % ({f['_worst']})" for w, f in zip(worst, cases, strict=True))
        ok = sum(w <= 5.0 for w in worst)
        rows.append(f"| {cfg.stem} | {each} | {ok} of {seeds} | "
                    f"{max(nrmse):.2f} % ({max(floor):.2f} %) |")
        print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m arnnedvsc_ros.identify.accuracy_bench",
                                 description="identify each gallery robot from a simulated "
                                 "excitation against a seeded +-30 %% truth")
    ap.add_argument("seconds", nargs="?", type=float, default=60.0)
    ap.add_argument("robots", nargs="*", help="config/robots/ names (default: all)")
    ap.add_argument("--seeds", type=int, default=0, help="N truths per robot (worst error "
                    "per seed) instead of the one-truth table")
    a = ap.parse_args()
    rows = (seeds_table(a.seconds, a.seeds, a.robots) if a.seeds
            else gallery(a.seconds, names=a.robots))
    print("\n".join(rows))
