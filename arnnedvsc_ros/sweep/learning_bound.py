"""Issue 17's bound on learning with the encoders: what learning off / learning on of the
whole-run true error is with the preset, with the velocity observer, with the oracle (the
learning fed the simulated robot's true rates, the control on the encoders: the most any
velocity estimate could give it) and with the known model (learning off, the true constants).

    python -m arnnedvsc_ros.sweep.learning_bound --out /tmp/learning_bound --workers 2

runs config/sweep_learning_bound.yaml on every robot of config/robots/ (resumable in OUT) and
prints, per robot and scenario, those ratios and the observer's own costs (path after the
ramp, chattering, median du_max, saturation, all relative to the robot).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arnnedvsc_ros.sweep.gallery_page import GALLERY_METRICS, add_relative
from arnnedvsc_ros.sweep.robustness import (
    KNOWN,
    NO_LEARNING,
    gallery_runs,
    known_model_tasks,
)
from arnnedvsc_ros.sweep.robustness_page import ratio, table
from arnnedvsc_ros.sweep.robustness_report import add_errors
from arnnedvsc_ros.sweep.summary import summarise

CONFIG = Path(__file__).resolve().parents[2] / "config"
# (column, learning off, learning on): each ratio is off / on of the whole-run true error
RATIOS = (("off/on", NO_LEARNING, "robot"), ("off/oracle", NO_LEARNING, "oracle"),
          ("off/obs-learn", NO_LEARNING, "observer_learning"),
          ("off/obs-learn 0.04 s", NO_LEARNING, "observer_learning_slow"),
          ("obs off/on", "observer_no_learning", "observer"), ("off/known", NO_LEARNING, KNOWN))
COSTS = ("path_rel", "chat_rel", "du_rel", "saturation_fraction")


def robot_rows(rows: Sequence[dict[str, Any]], values: Mapping[str, Mapping[str, Any]]
               ) -> list[dict[str, Any]]:
    """The rows with the page's errors and relative sizes (``values``: key -> parameters)."""
    for r in rows:
        vals = values[r["key"]]
        add_errors(r, 0.5 * vals["dmr.wheel_separation"], vals["sim.duration"],
                vals["reference.ramp_time"])
        add_relative(r, vals)
    return list(rows)


def ratio_table(summ: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> str:
    """scenario x :data:`RATIOS`, and the observer's and the preset's costs."""
    out = []
    for s, by in summ.items():
        cells = [f"{ratio(by[a]['err'], by[b]['err']):.2f}" if a in by and b in by else "–"
                 for _, a, b in RATIOS]
        for c in ("robot", "observer"):
            d = by.get(c)
            cells.append("–" if d is None else " / ".join(
                f"{100 * d[m]:.3g}" for m in COSTS))
        out.append((s, *cells))
    return table(("scenario", *(n for n, _, _ in RATIOS),
                  "preset: path % / chat % / du % / sat", "observer: same"), out)


def main(argv: Sequence[str] | None = None) -> int:
    from arnnedvsc_ros.sweep import execute, load_results, load_spec, rows_of

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--spec", default=str(CONFIG / "sweep_learning_bound.yaml"))
    ap.add_argument("--robots", nargs="*", default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    robots = {Path(p).stem: Path(p).resolve() for p in (
        args.robots or sorted((CONFIG / "robots").glob("*.yaml")))}
    gallery = gallery_runs(load_spec(args.spec), robots)
    tasks = {n: [r.task() for r in rs] + known_model_tasks(rs) for n, rs in gallery.items()}
    execute([t for ts in tasks.values() for t in ts], args.out, args.workers, None,
            progress=False)
    done = load_results(args.out)
    for name, ts in tasks.items():
        keys = [t["key"] for t in ts]
        rows = robot_rows(rows_of([done[k] for k in keys if k in done], order=keys),
                          {t["key"]: t["values"] for t in ts})
        print(f"\n### {name}\n\n{ratio_table(summarise(rows, GALLERY_METRICS))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
