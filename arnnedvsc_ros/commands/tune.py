"""``arnnedvsc tune``: search a preset's gains with Optuna; write best.yaml and the study."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

NAME = "tune"
HELP = ("Tune a preset's parameters with Optuna over scenarios x seeds (resumable, parallel); "
        "write best.yaml, trials.csv and plots (docs/tuning.md).")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.yaml", help="tune spec (see config/tune_robot.yaml)")
    p.add_argument("--trials", type=int, required=True,
                   help="finished trials the study in DIR should hold (earlier ones count)")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="output directory; its study.db is resumed when run again")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores); with --scheduler, "
                        "trials in flight at once")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the trials' runs on a Dask distributed scheduler")
    p.add_argument("--sampler", choices=("tpe", "cmaes"), default="tpe",
                   help="Optuna sampler (seeded by the spec's seed; default tpe)")
    p.add_argument("--seed", type=int, default=None,
                   help="the study's seed (default: the spec's seed): with one worker the "
                        "same spec, seed and --trials give the same trials; see "
                        "docs/tuning.md for several workers")
    p.add_argument("--resume", action="store_true",
                   help="require an existing study in DIR and continue it")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def best_run_plots(spec, values: dict, out: Path) -> list[Path]:
    """The best set's run on the spec's first scenario and seed, plotted like Fig. 8."""
    from arnnedvsc_ros import params
    from arnnedvsc_ros.offline import run_set
    from arnnedvsc_ros.params import surface_lines
    from arnnedvsc_ros.plots import plot_runs

    (scenario, tasks), = spec.groups(values)[:1]
    run = params.validate(tasks[0]["values"])
    trace = run_set(run).trace
    return plot_runs({f"best ({scenario}, seed {tasks[0]['seed']})": trace}, out / "best_run",
                     s_lines=surface_lines(run))


def write_outputs(spec, study, out: Path, plots: bool) -> tuple[list[Path], bool]:
    """trials.csv, best.yaml (if a trial completed) and the plots; (paths, has best)."""
    from arnnedvsc_ros.tune.outputs import best_trial, plot_study, write_best, write_trials
    from arnnedvsc_ros.tune.space import overrides_of

    written = [write_trials(spec, study, out)]
    best = write_best(spec, study, out)
    if best is not None:
        written.append(best)
    if plots:
        written += plot_study(study, out)
        trial = best_trial(study)
        if trial is not None:
            written += best_run_plots(spec, overrides_of(spec.space, trial.params,
                                                         spec.base_values), out)
    return written, best is not None


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.tune import load_tune_spec, run_tune
    from arnnedvsc_ros.tune.study import TuneError, open_study

    out = Path(args.out)
    try:
        spec, study, c = run_tune(args.spec, out, args.trials, args.workers, args.scheduler,
                                  args.sampler, args.resume, progress=not args.quiet,
                                  seed=args.seed)
    except TuneError as exc:
        print(f"arnnedvsc tune: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # what finished is kept: write it out, then stop (running again goes on)
        spec = load_tune_spec(args.spec, args.seed)
        written, _ = write_outputs(spec, open_study(spec, out, args.sampler), out, False)
        print(f"arnnedvsc tune: interrupted; wrote {', '.join(map(str, written))}; run the "
              "same command again to go on", file=sys.stderr)
        return 130
    written, has_best = write_outputs(spec, study, out, not args.no_plots)
    summary = {k: c[k] for k in ("finished", "complete", "pruned", "invalid", "errors",
                                 "failed_runs", "best", "best_number", "wall_s")}
    summary["written"] = [str(p) for p in written]
    from arnnedvsc_ros.tune.outputs import base_trial, versus_base

    base = base_trial(spec, study)
    summary["seed"] = spec.seed
    summary["base_number"] = None if base is None else base.number
    summary["base_score"] = None if base is None or base.value is None else base.value
    summary["versus_base"] = versus_base(spec, study)
    print(json.dumps(summary, indent=2))
    if not has_best:
        from arnnedvsc_ros.tune.outputs import no_best_reason

        print(f"arnnedvsc tune: {no_best_reason(study)}", file=sys.stderr)
        return 3
    return 0
