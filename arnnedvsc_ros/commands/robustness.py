"""``arnnedvsc robustness``: run the page's studies and write docs/robustness.md.

``arnnedvsc robustness --out docs/robustness`` runs the paper robot's study
(``config/sweep_full.yaml``) and the gallery's (``config/sweep_gallery.yaml`` once per robot
of ``config/robots/``), resumable in ``--work``, then fills ``docs/templates/robustness.md.in``
with their numbers as ``docs/robustness.md`` (the ``--out`` folder's name + ``.md``), and writes
its PNGs and the runs' tables in ``docs/robustness/``. The study is sweep/robustness.py, the
tables sweep/robustness_page.py and sweep/gallery_page.py, the figures plots.py.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

NAME = "robustness"
ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "config" / "sweep_full.yaml"
GALLERY = ROOT / "config" / "sweep_gallery.yaml"
ROBOTS = ROOT / "config" / "robots"
TEMPLATE = ROOT / "docs" / "templates" / "robustness.md.in"
TEXT = ROOT / "docs" / "templates" / "robustness.yaml"
COMPARED = ("robot", "paper", "dvsc", "pi")  # the spec's controllers that are not ablations
WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def ablations(spec: Path = SPEC) -> list[str]:
    """The spec's controllers beside the four compared ones: the ablations of the robot."""
    from arnnedvsc_ros.params import load_yaml

    try:
        doc = load_yaml(spec.read_text())
        return [str(c) for c in doc.get("controllers", {}) if c not in COMPARED]
    except Exception:  # no spec here (an installed package without config/): say less
        return []


def _help() -> str:
    n = len(ablations())
    count = WORDS[n] if n < len(WORDS) else str(n)
    return (f"Run the robustness studies (robot ARNNEDVSC, paper ARNNEDVSC, DVSC, PI and {count} "
            f"ablations of the robot, from {SPEC.name}; the robot gallery, from "
            f"{GALLERY.name}) and write docs/robustness.md.")


HELP = _help()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="docs/robustness",
                   help="folder for the PNGs and results.csv; the page is OUT.md")
    p.add_argument("--spec", default=str(SPEC), help="the paper robot's sweep spec "
                   "(default sweep_full.yaml)")
    p.add_argument("--gallery-spec", default=str(GALLERY),
                   help="the gallery's sweep spec, run once per robot (default "
                   "sweep_gallery.yaml)")
    p.add_argument("--robots", nargs="*", default=None, metavar="PRESET",
                   help="the gallery's robot presets (default config/robots/*.yaml); none: "
                   "no gallery")
    p.add_argument("--work", default="out/robustness",
                   help="the studies' run store (resumable)")
    p.add_argument("--workers", type=int, default=None, help="local processes (all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--tuned", metavar="PRESET", default=None,
                   help="also run a tuned preset (an `arnnedvsc tune` best.yaml) as the "
                   "controller 'tuned', and compare the tune's score of it and of the robot "
                   "preset over the page's runs")
    p.add_argument("--tune-spec", default=str(ROOT / "config" / "tune_robot.yaml"),
                   help="the tune spec whose objective scores --tuned (default tune_robot.yaml)")
    p.add_argument("--seeds", type=int, default=None,
                   help="use seeds 0..N-1 instead of the specs' (a quicker, coarser page)")
    p.add_argument("--quiet", action="store_true")


def gallery_presets() -> list[Path]:
    """config/robots/*.yaml, the paper's DMR first (the page compares the others with it)."""
    return sorted(ROBOTS.glob("*.yaml"), key=lambda p: (p.stem != "paper_dmr", p.stem))


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _rel(path: str | Path) -> str:
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def _fail(msg: str) -> int:
    print(f"arnnedvsc robustness: {msg}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros import limits
    from arnnedvsc_ros.sweep import execute, expand, load_results, load_spec, rows_of
    from arnnedvsc_ros.sweep.robustness import gallery_runs, known_model_tasks

    if args.seeds is not None and args.seeds < 1:
        return _fail(f"--seeds {args.seeds}: needs at least 1")
    spec = load_spec(args.spec)
    if args.seeds is not None:
        spec["seeds"] = args.seeds
    if args.tuned:
        tuned = Path(args.tuned).resolve()
        if not tuned.is_file():
            return _fail(f"--tuned {args.tuned}: no such preset")
        spec["controllers"] = {**spec["controllers"], "tuned": {"preset": str(tuned)}}
    robots = {Path(p).stem: Path(p).resolve() for p in (
        args.robots if args.robots is not None else gallery_presets())}
    for name, path in robots.items():
        if not path.is_file():
            return _fail(f"--robots {name}: no such preset")
    gspec = load_spec(args.gallery_spec)
    if args.seeds is not None:
        gspec["seeds"] = args.seeds
    runs = expand(spec)
    gallery = gallery_runs(gspec, robots)
    truns = [r for rs in gallery.values() for r in rs]
    ptasks = [r.task() for r in runs] + known_model_tasks(runs)
    gtasks = {name: [r.task() for r in rs] + known_model_tasks(rs)
              for name, rs in gallery.items()}
    tasks = ptasks + [t for ts in gtasks.values() for t in ts]
    if not args.scheduler:  # once here, not again in each pool below
        args.workers = limits.cap_workers(args.workers)
    workers = args.workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    summary = execute(tasks, args.work, args.workers, args.scheduler, progress=not args.quiet)
    wall = time.perf_counter() - t0
    done = load_results(args.work)

    def rows(ts: list[dict[str, Any]]) -> list[dict[str, Any]]:
        keys = [t["key"] for t in ts]
        return rows_of([done[k] for k in keys if k in done], order=keys)

    prow = rows(ptasks)
    # the paper study's computation time (a resumed run: its runs' own wall time, shared out)
    compute = (wall * len(ptasks) / max(len(tasks), 1) if summary["skipped"] == 0
               else sum(r.get("wall_s") or 0 for r in prow) / workers)
    v0 = runs[0].values
    meta = {"out_arg": args.out, "spec": _rel(args.spec), "gallery_spec": _rel(args.gallery_spec),
            "commit": _git_commit(), "seeds": len({r.seed for r in runs}),
            "gallery_seeds": len({r.seed for r in truns}), "duration": v0["sim.duration"],
            "wall_s": compute, "workers": workers,
            "runs_per_s": len(prow) / compute if compute > 0 else math.nan,
            "wheel_separation": v0["dmr.wheel_separation"], "ramp": v0["reference.ramp_time"]}
    if args.tuned:
        from arnnedvsc_ros.sweep.robustness import tune_scores
        from arnnedvsc_ros.tune.spec import load_tune_spec

        meta["tune_scores"] = tune_scores(prow, load_tune_spec(args.tune_spec).objective)
        meta["tuned"] = args.tuned
    from arnnedvsc_ros.sweep.robustness_report import write_report

    page = write_report(Path(args.out), meta, runs, prow, gallery,
                        {n: rows(ts) for n, ts in gtasks.items()},
                        {n: {t["key"]: t["values"] for t in ts} for n, ts in gtasks.items()},
                        robots,
                        workers=args.workers, template=TEMPLATE, text=TEXT,
                        store=Path(args.work))
    print(json.dumps({**summary, "page": str(page)}, indent=2))
    print(f"wrote {page}", file=sys.stderr)
    return 0
