"""``arnnedvsc bench --only identify``: identify a 60 s excitation bag, timed.

A robot whose constants differ from config/excitation.yaml's by up to +-30 % (seeded)
records the 60 s experiment with the preset's encoders and a little rate noise; a second,
different experiment (15 V, 42 s) is held out. Figures: the wall and CPU seconds of reading
the bag and identifying (the command's work without its plots), the worst error of an
identified quantity against the truth, the held-out NRMSE, and the machine's load (the fit
is single-threaded: on an idle machine its wall time is its CPU time).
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
from arnnedvsc_ros.core.plants.dmr import DMRParams
from arnnedvsc_ros.core.simulate import simulate
from arnnedvsc_ros.identify.data import load_experiment
from arnnedvsc_ros.identify.fit import validate_on
from arnnedvsc_ros.identify.procedure import identify

CONFIG = Path(__file__).resolve().parents[2] / "config" / "excitation.yaml"
SCALED = ("inertia", "force_viscous", "torque_viscous", "inductance", "back_emf",
          "torque_constant", "resistance", "force_coulomb", "force_stribeck",
          "torque_coulomb", "torque_stribeck")


def off_robot(values: dict, seed: int) -> dict:
    """``values`` with every constant of SCALED times a factor drawn in [0.7, 1.3]."""
    rng = np.random.default_rng(seed)
    t = dict(values)
    for name in SCALED:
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


def identify_benchmark(duration: float = 60.0, seed: int = 3) -> dict[str, float]:
    values = params.load(CONFIG, {"sim.duration": duration,
                                  "excitation.max_duration": duration})
    truth = off_robot(values, seed)
    held = params.load(CONFIG, {"sim.duration": 0.7 * duration,
                                "excitation.max_duration": 0.7 * duration,
                                "excitation.max_voltage": 15.0, "seed": seed + 1})
    with tempfile.TemporaryDirectory() as tmp:
        print(f"  recording a {duration:g} s excitation and a held-out one ...",
              file=sys.stderr, flush=True)
        fit_bag = _record(Path(tmp) / "fit", values, truth)
        val_bag = _record(Path(tmp) / "val", held, truth)
        print("  identifying ...", file=sys.stderr, flush=True)
        w0, c0 = time.perf_counter(), time.process_time()
        e = load_experiment(fit_bag)
        ident = identify([e], e.values, {"dmr.resistance": truth["dmr.resistance"]})
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        score, _ = validate_on(ident.result.params, load_experiment(val_bag))
    true_p = DMRParams.from_values(truth)
    r = ident.result
    errors = [abs(x / q.read(true_p) - 1.0) for q, x in zip(r.quantities, r.estimate,
                                                              strict=True)]
    return {f"identify{duration:g}_wall_s": wall, f"identify{duration:g}_cpu_s": cpu,
            "identify_worst_error_pct": 100.0 * max(errors),
            "identify_validation_nrmse_pct": 100.0 * float(np.max(score)),
            "identify_load_1min": os.getloadavg()[0]}  # wall over CPU: the machine's load
