"""``arnnedvsc reproduce``: the paper's Figs. 2, 3, 5, 7 and 8 with its parameters, and a table.

Each example runs with both controllers so the table compares ARNNEDVSC against DVSC on the
same plant, reference and seed. Figures follow the paper's layout: (a) and (b) the two
outputs against the reference, (c) the inputs, (d) ||S|| (Examples 1-2) or the x-y path
(Example 3).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.core.simulation.metrics import rms
from arnnedvsc_ros.offline import run_set
from arnnedvsc_ros.params import surface_lines
from arnnedvsc_ros.plots import draw_levels
from arnnedvsc_ros.safe_json import write_json

NAME = "reproduce"
HELP = "Reproduce the paper's Figs. 2, 3, 5, 7, 8 and write a metrics table."

CONFIG = Path(__file__).resolve().parents[2] / "config"

# (figure, preset, controller whose run the figure shows, caption)
CASES = (
    ("fig2", "example1.yaml", "arnnedvsc", "Example 1 (28)-(31), ARNNEDVSC"),
    ("fig3", "example1_far.yaml", "arnnedvsc", "Example 1 from y(k0) = (2.5, -2.5), ARNNEDVSC"),
    ("fig5", "example2.yaml", "arnnedvsc", "Example 2 (32), ARNNEDVSC"),
    ("fig7", "dmr_circle.yaml", "dvsc", "Example 3, DMR on the 6 m circle, DVSC"),
    ("fig8", "dmr_circle.yaml", "arnnedvsc", "Example 3, DMR on the 6 m circle, ARNNEDVSC"),
)
TABLE_KEYS = ("rms_v", "rms_omega", "rms_e_last", "rms_pos", "max_pos_err", "chattering",
              "peak_voltage", "saturation_fraction", "learning_fraction")
LAST = 0.0625  # the final 1/16 of a run (1000 steps -> 62; 15 s -> the last 0.94 s)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output directory (figures, metrics)")
    p.add_argument("--config-dir", default=str(CONFIG), help="where the presets are")


def figure(trace, values: dict, caption: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    narma = values["plant.model"] != "dmr"
    names = ("y1", "y2") if narma else ("v [m/s]", "omega [rad/s]")
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    for i in range(2):
        a = ax[0, i]
        a.plot(trace.t, trace.yd[:, i], "k--", lw=1, label="reference")
        a.plot(trace.t, trace.y[:, i], lw=1, label="output")
        a.set_ylabel(names[i])
        a.set_title(f"({'ab'[i]})")
        a.legend(fontsize=8)
    a = ax[1, 0]
    for i in range(2):
        a.plot(trace.t, trace.u[:, i], lw=0.7, label=("u1", "u2")[i] if narma else
               ("u_l", "u_r")[i])
    a.set_ylabel("input" if narma else "voltage [V]")
    a.set_title("(c)")
    a.legend(fontsize=8)
    a = ax[1, 1]
    if narma:
        a.semilogy(trace.t, np.maximum(trace.s_norm, 1e-9), lw=0.8, label="||S(k-d)||")
        draw_levels(a, trace.t[-1], surface_lines(values))
        a.set_ylabel("||S||")
        a.set_title("(d)")
        a.legend(fontsize=8)
    else:
        a.plot(trace.pose_d[:, 0], trace.pose_d[:, 1], "k--", lw=1, label="(x_d, y_d)")
        a.plot(trace.pose[:, 0], trace.pose[:, 1], lw=1.2, label="(x, y)")
        a.set_aspect("equal", adjustable="datalim")
        a.set_xlabel("x [m]")
        a.set_ylabel("y [m]")
        a.set_title("(d)")
        a.legend(fontsize=8)
    for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
        a.set_xlabel("k" if narma else "t [s]")
    fig.suptitle(caption)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.commands.guards import check_out_dir

    check_out_dir(args.out)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, dict]] = {}
    for fig_name, preset, shown, caption in CASES:
        case = Path(preset).stem
        for ctrl in ("dvsc", "arnnedvsc"):
            values = params.load(Path(args.config_dir) / preset, {"controller.type": ctrl})
            if ctrl in results.get(case, {}) and ctrl != shown:
                continue
            print(f"  {fig_name}: {preset} with {ctrl} ...", file=sys.stderr, flush=True)
            done = run_set(values)
            trace, m = done.trace, done.metrics
            tail = slice(-max(1, int(LAST * len(trace.t))), None)
            m["rms_e_last"] = rms(trace.yd[tail] - trace.y[tail])  # both channels
            results.setdefault(case, {})[ctrl] = m
            if ctrl == shown:
                figure(trace, values, caption, out / f"{fig_name}.png")
    write_json(results, out / "metrics.json")  # NaN as null, like every metrics.json
    table = markdown_table(results)
    (out / "metrics.md").write_text(table)
    print(table)
    return 0


def markdown_table(results: dict[str, dict[str, dict]]) -> str:
    rows = ["| preset | controller | " + " | ".join(TABLE_KEYS) + " |",
            "|---|---|" + "---|" * len(TABLE_KEYS)]
    for fig_name, by_ctrl in results.items():
        for ctrl, m in by_ctrl.items():
            cells = " | ".join(f"{m[k]:.4g}" for k in TABLE_KEYS)
            rows.append(f"| {fig_name} | {ctrl} | {cells} |")
    return "\n".join(rows) + "\n"
