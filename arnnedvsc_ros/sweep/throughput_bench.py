"""The sweep/tuner throughput benchmark (``arnnedvsc bench --only sweep``).

Runs per second of 15 s DMR closed loops on all cores, measured twice in the same bench run:

* ``single_runs_per_s``: the step-by-step path (``simulate``: one Python call of the
  controller and of the plant per 2.5 ms sample, what the nodes and ``arnnedvsc sim`` do),
  through the sweep executor, on a subset of the matrix;
* ``sweep_runs_per_s``: the compiled whole-run path (core/simulation/fast.py) the sweep and the
tuner
  use, through the same executor, on the whole matrix: config/dmr_robot.yaml and
  config/dmr_circle.yaml x arnnedvsc, dvsc, pi x every DMR scenario (the robot preset reads
  4096-count encoders, so every scenario also runs with encoders);
* ``sweep_speedup``: their ratio; and the kernels' compile (cold cache) and load (warm cache)
  times of a fresh process (``kernels_cold_s``, ``kernels_warm_s``).

The compiled path is timed on the matrix x ``seeds`` seeds, so that the fixed cost of starting
the worker processes (and loading the kernels in each) is spread as it is in a real sweep.
``baseline``: a source tree (e.g. ``git archive main | tar -x -C /tmp/main``) whose
``arnnedvsc_ros`` runs the step-by-step path instead of this one: "today's path" before the
kernels, measured in the same bench run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

CONFIGS = ("dmr_robot.yaml", "dmr_circle.yaml")
CONTROLLERS = ("arnnedvsc", "dvsc", "pi")
CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


def matrix(duration: float = 15.0, seeds: int = 1) -> list[dict[str, Any]]:
    """Every (config, controller, DMR scenario, seed) run of ``duration`` s, as tasks."""
    from arnnedvsc_ros.core.simulation.scenarios import DMR_SCENARIOS
    from arnnedvsc_ros.sweep.spec import expand

    tasks = []
    for cfg in CONFIGS:
        doc = {"base": str(CONFIG_DIR / cfg), "set": {"sim.duration": duration},
               "controllers": list(CONTROLLERS),
               "scenarios": {sc: {} for sc in DMR_SCENARIOS}, "seeds": list(range(seeds))}
        tasks += [r.task() for r in expand(doc)]
    return tasks


def _throughput(tasks: list[dict[str, Any]], workers: int) -> tuple[float, int]:
    """Runs per second of ``tasks`` through the sweep executor; and how many failed."""
    from arnnedvsc_ros.sweep.execute import execute

    with tempfile.TemporaryDirectory(prefix="arnnedvsc_bench_") as out:
        res = execute(tasks, out, workers=workers, progress=False)
    return res["runs_per_s"], res["failed"]


_BASELINE_RUN = """
import json, sys
sys.path.insert(0, sys.argv[1])
from arnnedvsc_ros.sweep.execute import execute
tasks = json.load(open(sys.argv[2]))
print(json.dumps(execute(tasks, sys.argv[3], workers=int(sys.argv[4]), progress=False)))
"""


def _baseline_throughput(src: str, tasks: list[dict[str, Any]], workers: int
                         ) -> tuple[float, int]:
    """``_throughput`` with the ``arnnedvsc_ros`` of the source tree ``src``."""
    import json

    with tempfile.TemporaryDirectory(prefix="arnnedvsc_bench_") as tmp:
        spec = Path(tmp) / "tasks.json"
        spec.write_text(json.dumps(tasks))
        env = {**os.environ, "PYTHONPATH": str(Path(src).resolve())}
        out = subprocess.run([sys.executable, "-c", _BASELINE_RUN, str(Path(src).resolve()),
                              str(spec), str(Path(tmp) / "out"), str(workers)], env=env,
                             check=True, capture_output=True, text=True, cwd=tmp).stdout
    res = json.loads(out.strip().splitlines()[-1])
    return res["runs_per_s"], res["failed"]


def kernel_start_times() -> tuple[float, float]:
    """(cold, warm) seconds a fresh process takes to have every kernel ready
    (``warmup.warm_kernels``): with an empty numba cache, then with the cache it left."""
    code = "from arnnedvsc_ros import warmup; print(warmup.warm_kernels())"
    times = []
    with tempfile.TemporaryDirectory(prefix="arnnedvsc_numba_") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                 capture_output=True, text=True).stdout
            times.append(float(out.strip().splitlines()[-1]))
    return times[0], times[1]


def sweep_benchmark(workers: int | None = None, single_runs: int = 12, seeds: int = 5,
                    baseline: str | None = None) -> dict[str, float]:
    """The figures of the module docstring."""
    workers = workers or os.cpu_count() or 1
    tasks = matrix(seeds=seeds)
    # the step-by-step path on a spread subset (every k-th run: each config and controller)
    one_seed = [t for t in tasks if t["seed"] == 0]
    stride = max(1, len(one_seed) // single_runs)
    single = [{**t, "fast": False} for t in one_seed[::stride][:single_runs]]
    which = f"step-by-step runs of 15 s ({baseline or 'this tree'})"
    print(f"  {len(single)} {which} on {workers} workers ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    single_rate, single_failed = (_baseline_throughput(baseline, single, workers) if baseline
                                  else _throughput(single, workers))
    print(f"  {len(tasks)} compiled runs of 15 s on {workers} workers ...", file=sys.stderr,
          flush=True)
    sweep_rate, sweep_failed = _throughput(tasks, workers)
    print(f"  (both took {time.perf_counter() - t0:.0f} s); kernel start-up ...",
          file=sys.stderr, flush=True)
    cold, warm = kernel_start_times()
    return {"single_runs_per_s": single_rate, "sweep_runs_per_s": sweep_rate,
            "sweep_speedup": sweep_rate / single_rate if single_rate else float("nan"),
            "sweep_matrix_runs": float(len(tasks)),
            "sweep_failed_runs": float(single_failed + sweep_failed),
            "kernels_cold_s": cold, "kernels_warm_s": warm}
