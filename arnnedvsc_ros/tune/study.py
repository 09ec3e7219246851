"""The Optuna study of a tune: stored in SQLite under DIR, resumable, shared by workers.

* **Storage.** ``DIR/study.db`` (SQLite). A trial's state is written when it starts
  (RUNNING) and when it ends, so a tune killed with ``kill -9`` loses nothing finished.
* **Resume.** Only one tune at a time owns DIR (``DIR/tune.lock``). On start it turns every
  trial still RUNNING (its process was killed) into FAIL and enqueues its parameters again
  with ``redo_of`` = its number, so the same point is evaluated once more and counted once.
  ``--trials N`` is the total of finished trials (COMPLETE + PRUNED) in the study.
* **Workers.** Each worker asks for trials while ``finished + running < N``, under a file
  lock (``DIR/ask.lock``) so that several workers never overshoot N.
* **Trials.** The sampled set is validated first (a broken rule prunes the trial, with the
  rule as ``user_attrs['invalid']``); then one scenario's seeds at a time go to the
  evaluator, the running mean score is reported after each scenario, and the pruner may stop
  a hopeless trial there. Failed runs score ``failure_score``; nothing a run does stops the
  study.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros.params import ParameterError
from arnnedvsc_ros.tune.objective import mean_score
from arnnedvsc_ros.tune.space import overrides_of
from arnnedvsc_ros.tune.spec import TuneSpec

OPTUNA = "optuna==5.0.0"
CMAES = "cmaes==0.13.1"
STUDY_NAME = "arnnedvsc-tune"
DB = "study.db"

Evaluate = Callable[[list[dict[str, Any]]], list[dict[str, Any]]]


class TuneError(RuntimeError):
    """A tune cannot start or go on (a missing package, DIR in use, another spec's study)."""


def import_optuna() -> Any:
    """optuna, quiet; a missing install is a one-line error naming the pip command."""
    try:
        import optuna
    except ImportError:
        raise TuneError(f"needs Optuna: pip install '{OPTUNA}' (or the package's [tune] "
                        "extra)") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def storage_url(out: Path) -> str:
    return f"sqlite:///{(Path(out) / DB).resolve()}"


def _storage(out: Path) -> Any:
    import sqlite3

    optuna = import_optuna()
    # WAL (kept in the file): readers do not block the writing workers, and with
    # synchronous=NORMAL a commit survives a killed process (only an OS crash could lose the
    # last commits) at a fraction of the cost of a full sync per commit
    with contextlib.closing(sqlite3.connect(Path(out) / DB, timeout=120)) as db:
        db.execute("PRAGMA journal_mode=WAL")
    storage = optuna.storages.RDBStorage(storage_url(out),
                                         engine_kwargs={"connect_args": {"timeout": 120}})
    from sqlalchemy import event

    @event.listens_for(storage.engine, "connect")
    def _pragmas(conn: Any, _record: Any) -> None:
        conn.execute("PRAGMA synchronous=NORMAL")

    storage.engine.dispose()  # the connection made while creating the tables: without it
    return storage


# The trials the sampler draws at random before it models the scores (TPE's default start-up):
# each one's point is a function of (seed, trial number) alone, so they are the same for any
# number of workers and in any order of asks
STARTUP_TRIALS = 10


def make_sampler(kind: str, seed: int, study_seed: int | None = None) -> Any:
    """The ``kind`` sampler seeded with ``seed`` (its modelling phase), behind the start-up
    of :data:`STARTUP_TRIALS` points drawn from ``study_seed`` (default ``seed``) and the
    trial number."""
    optuna = import_optuna()
    if kind == "tpe":
        inner = optuna.samplers.TPESampler(seed=seed, constant_liar=True,
                                           n_startup_trials=STARTUP_TRIALS)
    elif kind == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError:
            raise TuneError(f"--sampler cmaes needs the cmaes package: pip install "
                            f"'{CMAES}'") from None
        # categorical dimensions (CMA-ES cannot) are drawn by a seeded TPE
        inner = optuna.samplers.CmaEsSampler(
            seed=seed, warn_independent_sampling=False,
            independent_sampler=optuna.samplers.TPESampler(seed=seed))
    else:
        raise TuneError(f"--sampler {kind!r}: tpe|cmaes")
    return _seeded_startup(inner, seed if study_seed is None else study_seed)


def trial_seed(study_seed: int, number: int, key: str) -> int:
    """The seed of one start-up trial's draw of one dimension."""
    import zlib

    return int(np.random.SeedSequence([study_seed, number, zlib.crc32(key.encode())])
               .generate_state(1)[0])


def _seeded_startup(inner: Any, study_seed: int) -> Any:
    """``inner`` with its first STARTUP_TRIALS trials (by number) drawn uniformly (as
    Optuna's RandomSampler draws) from :func:`trial_seed`, not from a shared stream."""
    optuna = import_optuna()

    class SeededStartup(optuna.samplers.BaseSampler):
        def infer_relative_search_space(self, study: Any, trial: Any) -> dict:
            if trial.number < STARTUP_TRIALS:
                return {}
            return inner.infer_relative_search_space(study, trial)

        def sample_relative(self, study: Any, trial: Any, space: dict) -> dict:
            if trial.number < STARTUP_TRIALS:
                return {}
            return inner.sample_relative(study, trial, space)

        def sample_independent(self, study: Any, trial: Any, name: str, dist: Any) -> Any:
            if trial.number < STARTUP_TRIALS:
                one = optuna.samplers.RandomSampler(seed=trial_seed(study_seed, trial.number,
                                                                    name))
                return one.sample_independent(study, trial, name, dist)
            return inner.sample_independent(study, trial, name, dist)

        def before_trial(self, study: Any, trial: Any) -> None:
            inner.before_trial(study, trial)

        def after_trial(self, study: Any, trial: Any, state: Any, values: Any) -> None:
            inner.after_trial(study, trial, state, values)

        def reseed_rng(self) -> None:
            inner.reseed_rng()

    return SeededStartup()


def make_pruner(spec: TuneSpec) -> Any:
    optuna = import_optuna()
    if spec.prune is None:
        return optuna.pruners.NopPruner()
    p = spec.prune
    return optuna.pruners.PercentilePruner(
        float(p["keep_percentile"]), n_startup_trials=int(p["startup_trials"]),
        n_warmup_steps=max(int(p["warmup_scenarios"]) - 1, 0))


def sampler_seed(spec_seed: int, n_existing: int, worker: int) -> int:
    """Fresh random streams after a resume (else the startup points would repeat), yet the
    same ones for the same (spec seed, study size, worker)."""
    return int(np.random.SeedSequence([spec_seed, n_existing, worker]).generate_state(1)[0])


def open_study(spec: TuneSpec, out: Path, sampler: str = "tpe", worker: int = 0) -> Any:
    """The study in ``out`` (created if absent), with this process's sampler."""
    optuna = import_optuna()
    storage = _storage(out)
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    n = 0
    if STUDY_NAME in names:
        n = len(optuna.load_study(study_name=STUDY_NAME, storage=storage).trials)
    study = optuna.create_study(storage=storage, study_name=STUDY_NAME, direction="minimize",
                                load_if_exists=True, pruner=make_pruner(spec),
                                sampler=make_sampler(sampler, sampler_seed(spec.seed, n, worker),
                                                     spec.seed))
    held = study.user_attrs.get("spec_digest")
    if held is None:
        study.set_user_attr("spec_digest", spec.digest)
        study.set_user_attr("spec_path", str(spec.path))
        study.set_user_attr("space", [d.key for d in spec.space])
        study.set_user_attr("seed", spec.seed)
    elif held != spec.digest:
        raise TuneError(f"{out} holds a study of another spec ({study.user_attrs.get('spec_path')}"
                        f", sha256 {held[:12]}); give a new --out")
    elif study.user_attrs.get("seed", spec.seed) != spec.seed:
        raise TuneError(f"{out} holds a study of --seed {study.user_attrs['seed']}, not "
                        f"{spec.seed}; give a new --out or the same seed")
    return study


@contextlib.contextmanager
def file_lock(path: Path, blocking: bool = True) -> Iterator[bool]:
    """An flock on ``path``; yields False (not held) when ``blocking`` is off and it is taken."""
    with open(path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def counts(study: Any) -> dict[str, Any]:
    """finished (COMPLETE + PRUNED + FAIL by an error), pruned, running, interrupted, waiting,
    failed runs, and the best score so far with its trial number."""
    from optuna.trial import TrialState

    c: dict[str, Any] = {"complete": 0, "pruned": 0, "invalid": 0, "running": 0,
                         "interrupted": 0, "waiting": 0, "errors": 0, "failed_runs": 0,
                         "best": math.nan, "best_number": None}
    for t in study.get_trials(deepcopy=False):
        c["failed_runs"] += int(t.user_attrs.get("failed_runs", 0)) \
            if t.state != TrialState.RUNNING else 0
        if t.state == TrialState.COMPLETE:
            c["complete"] += 1
            if t.value is not None and not t.value >= c["best"]:
                c["best"], c["best_number"] = float(t.value), t.number
        elif t.state == TrialState.PRUNED:
            c["pruned"] += 1
            c["invalid"] += "invalid" in t.user_attrs
        elif t.state == TrialState.RUNNING:
            c["running"] += 1
        elif t.state == TrialState.WAITING:
            c["waiting"] += 1
        elif "error" in t.user_attrs:
            c["errors"] += 1
        else:
            c["interrupted"] += 1
    c["finished"] = c["complete"] + c["pruned"] + c["errors"]
    return c


def requeue_interrupted(study: Any) -> int:
    """Every RUNNING trial (its process is gone: we own DIR) -> FAIL, its point enqueued
    again once. A trial killed before all of its point was drawn is redone with the part
    it had. Safe to repeat after a kill in the middle of it."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    queued = {t.user_attrs.get("redo_of") for t in trials
              if t.state in (TrialState.WAITING, TrialState.RUNNING)}
    n = 0
    for t in trials:
        if t.state != TrialState.RUNNING:
            continue
        if t.number not in queued:  # enqueue first: a kill between the two steps leaves
            study.enqueue_trial(dict(t.params), user_attrs={"redo_of": t.number})  # a redo
        study.tell(t.number, state=TrialState.FAIL)
        n += 1
    return n


def run_trial(study: Any, trial: Any, spec: TuneSpec, evaluate: Evaluate) -> None:
    """Evaluate one asked trial and tell the study how it ended."""
    from optuna.trial import TrialState

    try:
        sampled = {d.key: d.suggest(trial) for d in spec.space}
        overrides = overrides_of(spec.space, sampled, spec.base_values)
        try:
            groups = spec.groups(overrides)
        except ParameterError as exc:
            trial.set_user_attr("invalid", str(exc))
            study.tell(trial, state=TrialState.PRUNED)
            return
        scores: list[float] = []
        failures: list[str] = []
        for step, (scenario, tasks) in enumerate(groups):
            part = _score_group(spec, evaluate, tasks, failures, scenario)
            trial.set_user_attr(f"score:{scenario}", mean_score(part))
            scores += part
            trial.report(mean_score(scores), step)
            if step < len(groups) - 1 and trial.should_prune():
                _summary(trial, scores, failures)
                trial.set_user_attr("pruned_after", scenario)
                study.tell(trial, state=TrialState.PRUNED)
                return
        _summary(trial, scores, failures)
        study.tell(trial, mean_score(scores))
    except Exception as exc:  # a bug must not stop the study, nor loop: recorded as an error
        trial.set_user_attr("error", f"{type(exc).__name__}: {exc}")
        trial.set_user_attr("traceback", traceback.format_exc()[-2000:])
        study.tell(trial, state=TrialState.FAIL)


def _summary(trial: Any, scores: list[float], failures: list[str]) -> None:
    # once per trial, not per scenario: every attribute is a database commit
    trial.set_user_attr("runs", len(scores))
    trial.set_user_attr("failed_runs", len(failures))
    trial.set_user_attr("failures", failures[:5])


def _score_group(spec: TuneSpec, evaluate: Evaluate, tasks: list[dict[str, Any]],
                 failures: list[str], scenario: str = "") -> list[float]:
    """The scores of one scenario's runs, with the ablation's penalty where it applies."""
    out = _scores(spec, evaluate, tasks, failures)
    ab = spec.objective.ablation
    if ab is None or scenario not in ab.scenarios:
        return out
    twins = _scores(spec, evaluate, spec.ablated_tasks(tasks), [])
    fs = spec.objective.failure_score
    return [s if s >= fs else s + ab.penalty(s, a if a < fs else math.inf)
            for s, a in zip(out, twins, strict=True)]


def _scores(spec: TuneSpec, evaluate: Evaluate, tasks: list[dict[str, Any]],
            failures: list[str]) -> list[float]:
    """The scores of runs; an evaluator that raises fails all of them."""
    try:
        recs = evaluate(tasks)
        if len(recs) != len(tasks):
            raise RuntimeError(f"the evaluator returned {len(recs)} records for "
                               f"{len(tasks)} tasks")
    except Exception as exc:  # a failed batch: failed runs, not a crash
        recs = [{"status": "error", "error": f"{type(exc).__name__}: {exc}", **t}
                for t in tasks]
    out = []
    for rec in recs:
        score, why = spec.objective.run_score(rec)
        if why:
            failures.append(f"{rec.get('scenario')}/seed {rec.get('seed')}: {why}")
        out.append(score if math.isfinite(score) else spec.objective.failure_score)
    return out


def worker_loop(study: Any, spec: TuneSpec, n_trials: int, out: Path, evaluate: Evaluate,
                on_trial: Callable[[], None] | None = None,
                should_stop: Callable[[], bool] | None = None) -> int:
    """Ask and run trials until the study holds ``n_trials`` finished ones; return how many
    this loop ran."""
    ran = 0
    while not (should_stop and should_stop()):
        with file_lock(Path(out) / "ask.lock"):
            c = counts(study)
            if c["finished"] + c["running"] >= n_trials:
                break
            trial = study.ask()
        run_trial(study, trial, spec, evaluate)
        ran += 1
        if on_trial is not None:
            on_trial()
    return ran
