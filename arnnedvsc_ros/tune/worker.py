"""The entry point of one local tune worker process (started by ``workers.spawn``)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

from arnnedvsc_ros.tune.evaluate import evaluate_runs
from arnnedvsc_ros.tune.spec import load_tune_spec
from arnnedvsc_ros.tune.study import open_study, worker_loop
from arnnedvsc_ros.tune.workers import die_with_parent


def main(argv: list[str]) -> int:
    """``OUT SPEC N SAMPLER INDEX PPID SEED``: run trials of the study in OUT until it holds
    N."""
    out, spec_path, n_trials, sampler, index, ppid, seed = argv
    die_with_parent(int(ppid))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    spec = load_tune_spec(spec_path, int(seed))
    study = open_study(spec, Path(out), sampler, worker=int(index) + 1)
    worker_loop(study, spec, int(n_trials), Path(out), evaluate_runs)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
