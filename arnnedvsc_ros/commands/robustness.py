"""``arnnedvsc robustness``: run the report's sweep and write docs/robustness.md.

``arnnedvsc robustness --out docs/robustness`` runs ``config/sweep_full.yaml`` (resumable, in
``--work``), then writes ``docs/robustness.md`` (the ``--out`` folder's name + ``.md``) and its
PNGs and ``results.csv`` in ``docs/robustness/``. Every number in the page is computed from
the runs of that command; the explanations are fixed text and say what they rest on.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NAME = "robustness"
HELP = "Run the robustness sweep (ARNNEDVSC vs DVSC vs PI) and write docs/robustness.md."

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "config" / "sweep_full.yaml"
CONTROLLERS = ("arnnedvsc", "dvsc", "pi")
FAIL_V, FAIL_W = 0.05, 0.05  # steady-state true RMS error above which a run "fails to track"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="docs/robustness",
                   help="folder for the PNGs and results.csv; the page is OUT.md")
    p.add_argument("--spec", default=str(SPEC), help="sweep spec (default sweep_full.yaml)")
    p.add_argument("--work", default="out/robustness",
                   help="the sweep's run store (resumable)")
    p.add_argument("--workers", type=int, default=None, help="local processes (all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--quiet", action="store_true")


def tracking_error(row: Mapping[str, Any], half_track: float) -> float:
    """RMS wheel ground-speed error sqrt(e_v^2 + (L/2)^2 e_w^2) [m/s] (true outputs)."""
    v, w = row.get("rms_v_true"), row.get("rms_omega_true")
    if not isinstance(v, float) or not isinstance(w, float):
        return math.nan
    return math.sqrt(v * v + (half_track * w) ** 2)


def failed(row: Mapping[str, Any]) -> str:
    """Why a run failed ('' if it did not)."""
    if row.get("status") != "ok":
        return str(row.get("status"))
    v, w = row.get("rms_v_true_steady"), row.get("rms_omega_true_steady")
    why = []
    if not isinstance(v, float) or v > FAIL_V:
        why.append("v")
    if not isinstance(w, float) or w > FAIL_W:
        why.append("omega")
    return "+".join(why)


def _stats(vals: Sequence[float]) -> tuple[float, float]:
    a = np.array([v for v in vals if isinstance(v, float) and math.isfinite(v)])
    return (float(np.median(a)), float(np.max(a))) if a.size else (math.nan, math.nan)


def summarise(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """scenario -> controller -> {metric: (median, worst)}, failures."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        out[sc] = {}
        for ct in dict.fromkeys(r["controller"] for r in rows):
            rs = [r for r in rows if r["scenario"] == sc and r["controller"] == ct]
            if not rs:
                continue
            d: dict[str, Any] = {"n": len(rs)}
            for m in ("err", "rms_v_true", "rms_omega_true", "rms_v_true_steady",
                      "rms_omega_true_steady", "chattering", "chattering_steady",
                      "peak_voltage", "saturation_fraction", "rms_pos"):
                d[m] = _stats([r.get(m) for r in rs])
            fails = [failed(r) for r in rs]
            d["fails"] = sum(bool(f) for f in fails)
            d["fail_kinds"] = sorted({f for f in fails if f})
            out[sc][ct] = d
    return out


def _f(x: float, nd: int = 3) -> str:
    if not math.isfinite(x):
        return "–"
    if x != 0 and (abs(x) < 10 ** -nd or abs(x) >= 1e4):
        return f"{x:.1e}"
    return f"{x:.{nd}g}"


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


SCENARIO_TEXT = {
    "nominal": "the true robot is the nominal model's robot (Table I values).",
    "mismatch": "mass x1.5, inertia x1.5, every friction constant x2, armature resistance "
                "x1.3, from the start; the controllers keep the nominal model.",
    "floor_change": "nominal, then every friction constant x2 from a time drawn in 5-10 s.",
    "noise": "Gaussian measurement noise on [v, w], std 0.005 m/s and 0.005 rad/s (about "
             "one count of a 1000-count wheel encoder per 2.5 ms sample).",
    "disturbance": "an external force of 15 N and torque of 3 N m on the body for 1 s, "
                   "starting at a time drawn in 5-9 s.",
    "slip": "each wheel transmits at most 30 N to the ground (mu ~ 0.3 of its share of "
            "20 kg); a wheel pushed harder spins, and the measured [v, w] is the wheel "
            "encoders' odometry, not the body's motion.",
}

WHY = """\
## Why, scenario by scenario

The numbers above are computed; this section is fixed text. It names the mechanism behind
each result and what it rests on; where it quotes a number not in the tables, it says
how that number was obtained.

* **Chattering is the same for ARNNEDVSC and DVSC (the >= 2x expectation fails
  everywhere).** On the DMR both sliding controllers chatter only at start-up, while the
  robot sits inside the friction stick band (0.25 m/s, 0.25 rad/s): both are near-deadbeat,
  U_eq = (T1 F2bar)^-1 Q(k) with F2bar of order h^2 K_t N / (L_l M r) ~ 4e-5 (m/s)/V, a gain
  of order 10^4 V per m/s of predicted error, and inside the stick band the model's
  slip-friction prediction is wrong, so both bang between +-24 V until the robot breaks
  away. The RNN only learns while ||S|| < n_s1 (sigma > 0), which it is not during that
  phase, so ARNNEDVSC's start-up is DVSC's. In the nominal steady state both are smooth
  (after-ramp chattering ~1e-5 V per step; ARNNEDVSC's weight updates make it a little less
  smooth than DVSC there, hence the ratio < 1). In the scenarios where both stay saturated
  (mismatch, floor change, noise, slip) they chatter identically because they do the same
  thing: bang-bang at the limits.
* **Noise.** The same 10^4 V/(m/s) gain acts on the measurement: 0.005 m/s of noise is
  ~100 V of command, so both sliding controllers sit at the limits most of the time and
  about half the runs do not track. The RNN cannot learn noise (it is not a function of its
  regressor). A real robot needs a filter or an observer in front of either controller (and
  then the paper's deadbeat guarantees no longer hold). The PI is barely affected.
* **Mismatch and floor change.** With twice the friction, or +30 % resistance, the
  causal one-step prediction Yhat(k+1) (equations.md §7) is wrong by far more than the bound
  beta = beta~ = 0.005 the switching law is designed for, and both sliding controllers fall
  into a saturated limit cycle (saturation column) that the RNN, with the paper's learning
  rates, does not learn them out of. Which factor does it (a separate check: `arnnedvsc sim
  --config config/dmr_circle.yaml --set plant.scenario=mismatch` with three of the four
  `scenario.*_scale` set to 1, 15 s nominal circle): friction x2 alone gives 68 %
  saturated steps, resistance x1.3 alone 41 %, mass x1.5 alone 4 % (and there ARNNEDVSC's v
  error is 0.028 m/s against DVSC's 0.071: the learning helps when the loop stays out of
  saturation), inertia x1.5 alone 7 %. ARNNEDVSC's "win" here is within 1 % of DVSC: a tie.
  The PI does not chatter but fails the after-ramp criterion on omega: with twice the
  torque stiction its integrator needs seconds to build the differential current that
  breaks it away, so the start-up lag spills past the 3 s ramp.
* **Disturbance.** A pulse in a smooth run is what the paper's design is for: here
  ARNNEDVSC has a clearly lower error than DVSC (and no failures against DVSC's 20); the
  learned compensation is active (sigma > 0) while ||S|| stays small. The PI's integrator
  (slowest pole 3.8 1/s) leaves an omega error for seconds after the pulse.
* **Slip.** The sliding controllers ask for +-24 V at start-up, the wheels exceed the
  30 N traction limit and spin, the encoders report a velocity the body does not have, the
  model's prediction fails, and the loop never leaves saturation. The PI never asks for more
  than the traction limit on this circle, so its runs are its nominal runs.
* **Where the PI loses.** It is slow: its start-up lag costs it the nominal, mismatch,
  floor-change and disturbance medians (overall error), while its steady state on the
  nominal robot is as good as ARNNEDVSC's. Its gains were tuned on the linear model for
  damping >= 0.35 (baseline.py); a faster PI would close part of that gap.

## The distributed engine

`arnnedvsc sweep --scheduler tcp://HOST:8786` sends the same runs to a Dask distributed
cluster. Dask over Ray: it is pure Python from PyPI (`pip install 'dask[distributed]'`,
pinned in `requirements/dev.txt`), small, needs no daemon beyond `dask scheduler` /
`dask worker` processes a user can start on any machines with the package installed, and
`LocalCluster` gives the test a real multi-process cluster on loopback in a few seconds.
Ray would bring a large binary wheel and its own object store for what is an embarrassingly
parallel map of ~1 s tasks. Each run is a pure function of its parameter set, so a Dask
run and a local run give identical results (tested).
"""


def write_report(rows: list[dict[str, Any]], out: Path, meta: dict[str, Any]) -> Path:
    """The markdown page (``out``.md) and its PNGs (in ``out``)."""
    from arnnedvsc_ros.sweep.table import box_plots, write_table

    out.mkdir(parents=True, exist_ok=True)
    half = 0.5 * meta["wheel_separation"]
    for r in rows:
        r["err"] = tracking_error(r, half)
        r["fail"] = failed(r)
    write_table(rows, out)
    pngs = box_plots(rows, out, metrics=(
        ("err", "tracking error: RMS wheel ground-speed error [m/s]"),
        ("chattering", "chattering, mean |dU| per step [V]"),
        ("chattering_steady", "chattering after the ramp [V]"),
        ("peak_voltage", "peak |U| [V]"),
    ), dpi=60)
    summ = summarise(rows)
    scen = list(summ)
    rel = out.name
    lines = [
        "# Robustness: ARNNEDVSC vs DVSC vs a wheel PI",
        "",
        f"Generated by `arnnedvsc robustness --out {meta['out_arg']}` from "
        f"`{meta['spec']}` (page written at commit `{meta['commit']}`; the runs are kept in "
        "the `--work` store and reused while their parameters do not change: delete it to "
        f"recompute): {len(rows)} runs "
        f"({len(scen)} scenarios x {len(CONTROLLERS)} controllers x {meta['seeds']} seeds, "
        f"{meta['duration']:g} s each, h = 2.5 ms), computed in {meta['wall_s']:.0f} s on "
        f"{meta['workers']} worker processes ({meta['runs_per_s']:.2f} runs/s). Every number "
        "below comes from those runs; `results.csv` beside the plots has each run.",
        "",
        "## Setup",
        "",
        "* **Controllers.** `arnnedvsc` and `dvsc`: the paper's Fig. 7-8 gains "
        "(`config/dmr_circle.yaml`), causal mode, exact nominal model, +-24 V. `pi`: "
        "one PI per wheel behind the [v, w] -> wheel-rate mapping with a back-EMF "
        "feed-forward and back-calculation anti-windup, kp = 0.1 V/(rad/s), ki = 3 V/rad, "
        "kaw = 30 1/s, tuned on the nominal linear model "
        "(`arnnedvsc_ros/core/baseline.py` says how).",
        "* **Reference.** A circle from rest with a 3 s ramp; per seed radius U(2.5, 3.25) m "
        "and rate U(0.42, 0.50) rad/s, the same draw for every controller and scenario.",
        "* **Scenarios** (`plant.scenario`; they change the true robot only):",
    ]
    lines += [f"  * `{s}`: {SCENARIO_TEXT.get(s, '')}" for s in scen]
    lines += [
        "* **Metrics** (on the *true* body velocity, not the measurement): tracking error = "
        "RMS wheel ground-speed error sqrt(e_v^2 + (L/2)^2 e_w^2) over the whole run "
        "(m/s); chattering = mean |U(k) - U(k-1)| per step and wheel over the run (V), and "
        "the same after the 3 s ramp (`chattering_steady` in `core/metrics.py`); peak |U|. "
        f"A run **fails** when its true RMS error after the ramp exceeds {FAIL_V} m/s (v) or "
        f"{FAIL_W} rad/s (omega), or it diverges.",
        "",
        "## Verdict",
        "",
    ]
    wins, chat_ok, chat_ok_steady = [], [], []
    for s in scen:
        d = summ[s]
        best = min(d, key=lambda c: d[c]["err"][0])
        ties = [c for c in d if c != best and d[c]["err"][0] <= 1.01 * d[best]["err"][0]]
        wins.append((s, best + (f" (tie with {', '.join(ties)} within 1 %)" if ties else "")))
        if "arnnedvsc" in d and "dvsc" in d:
            r_all = d["dvsc"]["chattering"][0] / d["arnnedvsc"]["chattering"][0]
            r_st = d["dvsc"]["chattering_steady"][0] / d["arnnedvsc"]["chattering_steady"][0]
            chat_ok.append((s, r_all))
            chat_ok_steady.append((s, r_st))
    n_arnn = sum(b.startswith("arnnedvsc") for _, b in wins)
    lines.append(f"* **Lowest median tracking error:** ARNNEDVSC in {n_arnn} of {len(scen)} "
                 "scenarios (" + ", ".join(f"{s}: {b}" for s, b in wins) + "). The "
                 "expectation was ARNNEDVSC in most scenarios: "
                 + ("**met**." if n_arnn > len(scen) / 2 else "**not met**."))
    n2 = sum(r >= 2.0 for _, r in chat_ok)
    lines.append("* **Chattering, DVSC / ARNNEDVSC (medians, whole run):** "
                 + ", ".join(f"{s} {_f(r, 2)}x" for s, r in chat_ok)
                 + f". The expectation was >= 2x less for ARNNEDVSC: met in {n2} of "
                 f"{len(chat_ok)} scenarios"
                 + (" — **not met**." if n2 <= len(chat_ok) / 2 else "."))
    lines.append("* **The same after the ramp:** "
                 + ", ".join(f"{s} {_f(r, 2)}x" for s, r in chat_ok_steady) + ".")
    lines.append(f"* **Failures** (runs out of {meta['seeds']} that do not track after the "
                 "ramp): "
                 + "; ".join(s + ": " + ", ".join(f"{c} {summ[s][c]['fails']}"
                                                  for c in summ[s]) for s in scen) + ".")
    lines += ["", "## Per scenario", "",
              "Median / worst over the seeds. err = tracking error (m/s), e_v, e_w = true RMS "
              "errors after the ramp, chat = chattering (V/step), sat = fraction of steps "
              "at the voltage limit, fails = runs that do not track after the ramp.", ""]
    for s in scen:
        lines += [f"### {s}", "", SCENARIO_TEXT.get(s, ""), "",
                  "| controller | err median | err worst | e_v after ramp (med) | "
                  "e_w after ramp (med) | chat median | chat worst | chat after ramp (med) | "
                  "peak V (max) | sat (med) | fails |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for c, d in summ[s].items():
            kinds = f" ({', '.join(d['fail_kinds'])})" if d["fail_kinds"] else ""
            lines.append(
                f"| {c} | {_f(d['err'][0])} | {_f(d['err'][1])} | "
                f"{_f(d['rms_v_true_steady'][0])} | {_f(d['rms_omega_true_steady'][0])} | "
                f"{_f(d['chattering'][0])} | {_f(d['chattering'][1])} | "
                f"{_f(d['chattering_steady'][0])} | {_f(d['peak_voltage'][1])} | "
                f"{_f(d['saturation_fraction'][0], 2)} | {d['fails']}/{d['n']}{kinds} |")
        lines.append("")
    lines += ["## Plots", ""]
    lines += [f"![{p.stem}]({rel}/{p.name})" for p in pngs]
    lines += ["", WHY, "## Reproducing", "",
              "`arnnedvsc robustness --out docs/robustness` (resumes from `out/robustness`; "
              "delete it to recompute). The same sweep alone: "
              "`arnnedvsc sweep config/sweep_full.yaml --out out/sweep_full [--workers N] "
              "[--scheduler tcp://HOST:8786]`.", ""]
    page = out.parent / f"{out.name}.md"
    page.write_text("\n".join(lines))
    return page


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.sweep import execute, expand, load_results, load_spec, rows_of

    runs = expand(load_spec(args.spec))
    t0 = time.perf_counter()
    summary = execute([r.task() for r in runs], args.work, args.workers, args.scheduler,
                      progress=not args.quiet)
    wall = time.perf_counter() - t0
    done = load_results(args.work)
    keys = [r.key for r in runs]
    rows = rows_of([done[k] for k in keys if k in done], order=keys)
    # the wall time of the computation (a resumed run reports the runs' own wall time sum)
    compute = wall if summary["skipped"] == 0 else sum(r.get("wall_s") or 0 for r in rows) / (
        args.workers or __import__("os").cpu_count() or 1)
    v0 = runs[0].values
    spec_rel = Path(args.spec).resolve()
    try:
        spec_rel = spec_rel.relative_to(ROOT)
    except ValueError:
        pass
    meta = {"out_arg": args.out, "spec": str(spec_rel), "commit": _git_commit(),
            "seeds": len({r.seed for r in runs}), "duration": v0["sim.duration"],
            "wall_s": compute, "workers": args.workers or __import__("os").cpu_count(),
            "runs_per_s": len(rows) / compute if compute > 0 else math.nan,
            "wheel_separation": v0["dmr.wheel_separation"]}
    page = write_report(rows, Path(args.out), meta)
    print(json.dumps({**summary, "page": str(page)}, indent=2))
    print(f"wrote {page}", file=sys.stderr)
    return 0
