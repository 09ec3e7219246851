"""``run_tune``: one tune from a SPEC to a finished study in DIR (outputs are written by
:mod:`arnnedvsc_ros.tune.outputs`)."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Any

from arnnedvsc_ros.params import ParameterError
from arnnedvsc_ros.tune import workers as wk
from arnnedvsc_ros.tune.evaluate import evaluate_runs
from arnnedvsc_ros.tune.progress import Progress
from arnnedvsc_ros.tune.space import base_point
from arnnedvsc_ros.tune.spec import TuneSpec, load_tune_spec
from arnnedvsc_ros.tune.study import (
    TuneError,
    counts,
    file_lock,
    make_sampler,
    open_study,
    requeue_interrupted,
    worker_loop,
)


def _check_counts(trials: Any, workers: Any) -> None:
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ParameterError("--trials", trials, "the number of trials: an integer >= 1")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ParameterError("--workers", workers, "worker processes: an integer >= 1")


def run_tune(spec_path: str | Path, out: str | Path, trials: int, workers: int | None = None,
             scheduler: str | None = None, sampler: str = "tpe", resume: bool = False,
             progress: bool = True, seed: int | None = None
             ) -> tuple[TuneSpec, Any, dict[str, Any]]:
    """Run (or resume) the study until it holds ``trials`` finished trials; return the spec,
    the study and the final counts. ``seed`` replaces the spec's ``seed``."""
    _check_counts(trials, workers)
    spec = load_tune_spec(spec_path, seed)
    make_sampler(sampler, spec.seed)  # a missing optuna or cmaes is refused before DIR is made
    out = Path(out)
    if resume and not (out / "study.db").exists():
        raise TuneError(f"--resume: no study in {out} to resume")
    out.mkdir(parents=True, exist_ok=True)
    with file_lock(out / "tune.lock", blocking=False) as held:
        if not held:
            raise TuneError(f"{out} is in use by another running tune")
        study = open_study(spec, out, sampler)
        if not study.trials:  # trial 0 is the base preset itself: the best is never worse
            study.enqueue_trial(base_point(spec.space, spec.base_values),
                                user_attrs={"base": True})
        requeue_interrupted(study)
        bar = Progress(trials, counts(study), enabled=progress)
        n = workers or os.cpu_count() or 1
        t0 = time.perf_counter()
        try:
            if scheduler:
                _threads(study, spec, trials, out, scheduler, n, bar)
            elif n == 1:
                worker_loop(study, spec, trials, out, evaluate_runs,
                            on_trial=lambda: bar.update(counts(study)))
            else:
                _processes(study, spec, trials, out, sampler, n, bar)
        finally:
            requeue_interrupted(study)  # what a stopped worker left RUNNING is redone next time
            final = counts(study)
            bar.close(final)
        final["wall_s"] = time.perf_counter() - t0
        if final["finished"] < trials:
            raise TuneError(f"only {final['finished']} of {trials} trials finished (see the "
                            f"worker logs in {out}); run the same command again to go on")
        return spec, study, final


def _processes(study: Any, spec: TuneSpec, trials: int, out: Path, sampler: str, n: int,
               bar: Progress) -> None:
    procs = [wk.spawn(out, spec.path, trials, sampler, i, spec.seed) for i in range(n)]
    try:
        while any(p.poll() is None for p in procs):
            time.sleep(0.5)
            bar.update(counts(study))
    finally:
        wk.stop(procs)
    bad = [(i, p.returncode) for i, p in enumerate(procs) if p.returncode]
    if bad:
        i, rc = bad[0]
        lines = (out / f"worker-{i}.log").read_text(errors="replace").strip().splitlines()
        raise TuneError(f"worker {i} exited with {rc}: {lines[-1] if lines else 'no output'}")


def _threads(study: Any, spec: TuneSpec, trials: int, out: Path, scheduler: str, n: int,
             bar: Progress) -> None:
    """Trials in ``n`` threads here, their runs on the Dask cluster."""
    evaluate = wk.DaskEvaluate(scheduler)
    errors: list[BaseException] = []
    stop = threading.Event()

    def loop() -> None:
        try:
            worker_loop(study, spec, trials, out, evaluate, should_stop=stop.is_set)
        except BaseException as exc:  # reported by the main thread
            errors.append(exc)

    threads = [threading.Thread(target=loop, daemon=True) for _ in range(n)]
    try:
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            time.sleep(0.5)
            bar.update(counts(study))
    finally:
        stop.set()
        for t in threads:
            t.join()
        evaluate.close()
    if errors:
        raise TuneError(f"a Dask trial thread failed: {errors[0]}")
