"""``arnnedvsc tune``: Optuna over a preset's gains, scored on a sweep's scenarios x seeds.

``spec`` parses and checks a SPEC (``space`` the search space, ``objective`` the score),
``study`` keeps the Optuna study in SQLite (resume, pruning, the trial loop), ``workers``
runs trials in local processes or their runs on Dask, ``evaluate`` is the one function that
turns parameter sets into metrics, ``outputs`` writes best.yaml, trials.csv and the plots.
No rclpy here; Optuna is imported only when a study is opened.
"""

from arnnedvsc_ros.tune.driver import run_tune
from arnnedvsc_ros.tune.evaluate import evaluate_runs
from arnnedvsc_ros.tune.spec import TuneSpec, load_tune_spec

__all__ = ["TuneSpec", "evaluate_runs", "load_tune_spec", "run_tune"]
