"""``arnnedvsc identify BAG... --out robot.yaml``: the robot's dmr.* constants from recorded
experiments (docs/identification.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

NAME = "identify"
HELP = ("Fit the DMR model's constants to recorded voltages and wheel rates (an excitation "
        "bag, config/excitation.yaml) and write them as a dmr.* preset block.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bags", nargs="+", metavar="BAG", help="bag directories to fit")
    p.add_argument("--out", required=True, help="the YAML file to write (a dmr.* block)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="a known constant: a dmr.* parameter (dmr.mass=21.5) or a quantity "
                   "(torque_gain[0]=0.9); repeatable")
    p.add_argument("--validate", metavar="BAG", help="a second experiment, not fitted: the "
                   "model's NRMSE per wheel on it")
    p.add_argument("--config", help="the starting constants (a preset); default: those the "
                   "bag recorded (needed for a bag without them)")
    p.add_argument("--merge", metavar="PRESET", help="write PRESET with the identified dmr.* "
                   "merged in, instead of the block alone")
    p.add_argument("--report", metavar="DIR", help="report.json and the plots (default: "
                   "OUT without its suffix + _report)")
    p.add_argument("--segment-time", type=float, default=1.0,
                   help="seconds of each multiple-shooting segment")
    p.add_argument("--substeps", type=int, default=5, help="plant sub-steps in the fit")
    p.add_argument("--delay", type=int, choices=(0, 1, 2), help="samples from a measurement "
                   "to the period its answer acts over (default: from the bag's timing)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros import params
    from arnnedvsc_ros.commands.guards import check_out_dir
    from arnnedvsc_ros.identify import report
    from arnnedvsc_ros.identify.data import IdentifyError, contiguous, load_experiment
    from arnnedvsc_ros.identify.fit import rate_noise, validate_on
    from arnnedvsc_ros.identify.procedure import identify
    from arnnedvsc_ros.safe_json import write_json

    out = Path(args.out)
    if out.is_dir():
        raise params.ParameterError("--out", str(out), "is a directory; give a YAML file name")
    rep = Path(args.report) if args.report else out.with_name(out.stem + "_report")
    check_out_dir(out.parent if str(out.parent) else ".")
    check_out_dir(rep, "--report")
    if not 0.01 <= args.segment_time <= 60.0:
        raise params.ParameterError("--segment-time", args.segment_time, "must lie in "
                                    "[0.01, 60] s")
    if not 1 <= args.substeps <= 1000:
        raise params.ParameterError("--substeps", args.substeps, "must lie in [1, 1000]")
    fixes = params.parse_set(args.fix)
    try:
        experiments = [piece for b in args.bags
                       for piece in contiguous(load_experiment(b, args.config))]
        # the held-out run from rest: its first contiguous piece
        held_out = contiguous(load_experiment(args.validate, args.config))[0] \
            if args.validate else None
        for e in experiments + ([held_out] if held_out is not None else []):
            e.delay_samples = args.delay
        if not experiments:
            raise IdentifyError(f"{args.bags[0]}: no stretch of a second or more without "
                                "missing samples")
        start = experiments[0].values
        ident = identify(experiments, start, fixes, args.segment_time, args.substeps)
    except IdentifyError as exc:
        print(f"arnnedvsc identify: {exc}", file=sys.stderr)
        return 1
    print("\n".join(report.table(ident)))
    print("\n".join(report.notes(ident)))
    r = ident.result
    print(f"fit: rate residual {r.residual_rms:.4g} rad/s RMS (noise {r.sigma:.3g}), "
          f"{r.nfev} evaluations, {r.wall_s:.1f} s"
          + ("" if r.converged else " (stopped at the evaluation limit)"))
    rep.mkdir(parents=True, exist_ok=True)
    checks = ([("validation", held_out)] if held_out is not None else []) + \
        [(f"fit:{e.name}", e) for e in experiments if "#" not in e.name or
         e.name.endswith("#0")]  # a piece after a gap does not start from rest
    nrmse = {}
    for label, e in checks:
        score, model = validate_on(r.params, e, args.substeps)
        nrmse[f"{label}"] = score
        if not args.no_plots:
            report.plot_fit(rep / f"{label.replace(':', '_')}.png", e.name, e.h, e.rates,
                            model, e.u, score)
    floors = {label: rate_noise(e.rates) / np.maximum(np.std(e.rates, axis=0), 1e-12)
              for label, e in checks}
    for label, score in nrmse.items():
        f = floors[label]
        print(f"NRMSE {label}: left {100 * score[0]:.2f} %, right {100 * score[1]:.2f} % "
              f"(model run from rest over the whole recording; the rate noise alone: "
              f"{100 * f[0]:.2f} %, {100 * f[1]:.2f} %)")
    header = [f"dmr.* identified by `arnnedvsc identify` from {', '.join(args.bags)}",
              "merge into a preset (or pass it after the preset as a second --params-file)"]
    report.write_preset(out, ident, args.merge, header)
    write_json(report.summary(ident, nrmse), rep / "report.json")
    print(f"wrote {out}, {rep / 'report.json'}" + ("" if args.no_plots else
                                                   f" and the plots in {rep}"))
    return 0
