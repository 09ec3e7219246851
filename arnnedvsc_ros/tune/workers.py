"""Where a tune's trials run: local worker processes, or Dask for the runs.

* **Local processes.** ``python -m arnnedvsc_ros.tune.worker OUT SPEC N SAMPLER INDEX PPID
  SEED``:
  each worker opens the shared SQLite study and runs :func:`study.worker_loop`. A worker
  dies with its parent (``PR_SET_PDEATHSIG``), ignores Ctrl-C (the parent stops it), and a
  trial it leaves RUNNING is requeued by the parent.
* **Dask.** With ``--scheduler``, trials run in threads of the tune process and each
  scenario's runs are split over the cluster's workers, one :func:`evaluate_runs` batch per
  Dask worker, so a batched evaluator stays batched there too.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from arnnedvsc_ros.tune.evaluate import evaluate_runs


def spawn(out: Path, spec_path: Path, n_trials: int, sampler: str, index: int, seed: int
          ) -> subprocess.Popen:
    """Start local worker ``index`` (the study's ``seed``); its output goes to
    ``out/worker-<index>.log``."""
    log = open(Path(out) / f"worker-{index}.log", "wb")  # the child holds its own copy
    try:
        return subprocess.Popen(
            [sys.executable, "-m", "arnnedvsc_ros.tune.worker", str(out), str(spec_path),
             str(n_trials), sampler, str(index), str(os.getpid()), str(seed)],
            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    finally:
        log.close()


def stop(procs: list[subprocess.Popen], timeout: float = 10.0) -> None:
    """SIGTERM every worker still running, then SIGKILL what is left after ``timeout``."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def die_with_parent(ppid: int) -> None:
    """Linux: SIGKILL this process when its parent dies (checked once after, for the race)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != ppid:
        os._exit(1)


class DaskEvaluate:
    """``evaluate_runs`` on a Dask cluster: a batch is split into one chunk per worker."""

    def __init__(self, scheduler: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            from arnnedvsc_ros.tune.study import TuneError

            raise TuneError("--scheduler needs Dask distributed: pip install "
                            "'distributed'") from None
        self.client = Client(scheduler)

    def __call__(self, tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
        n = max(1, min(len(tasks), sum(self.client.nthreads().values())))
        chunks = [tasks[i::n] for i in range(n)]
        futures = self.client.map(evaluate_runs, chunks, pure=False)
        parts = self.client.gather(futures)
        out: list[dict[str, Any]] = [{}] * len(tasks)
        for i, part in enumerate(parts):  # undo the striding: records in task order
            for j, rec in enumerate(part):
                out[i + j * n] = rec
        return out

    def close(self) -> None:
        self.client.close()
