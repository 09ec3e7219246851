"""What ``arnnedvsc identify`` tells and writes: the estimates with their intervals, what the
data cannot separate, the fit on a held-out bag, the ``dmr.*`` block and the plots."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.identify.identifiability import STRUCTURAL, Z95, relative_width
from arnnedvsc_ros.identify.procedure import Identification
from arnnedvsc_ros.identify.quantities import all_quantities, dmr_values


def table(ident: Identification) -> list[str]:
    """One row per quantity: estimate, 95 % interval, starting value, status."""
    r = ident.result
    est = {q.name: (x, s) for q, x, s in zip(r.quantities, r.estimate, r.std, strict=True)}
    kept = dict(ident.kept)
    rows = [f"{'quantity':<20} {'estimate':>11} {'95 % interval':>14} {'start':>11}  unit",
            f"{'-' * 20} {'-' * 11} {'-' * 14} {'-' * 11}  ----"]
    for q in all_quantities():
        start = q.read(ident.base)
        if q.name in est:
            x, s = est[q.name]
            rows.append(f"{q.name:<20} {x:>11.5g} {'+-' + format(Z95 * s, '.2g'):>14} "
                        f"{start:>11.5g}  {q.unit}")
        else:
            why = kept.get(q.name, "fixed (--fix)")
            rows.append(f"{q.name:<20} {start:>11.5g} {'(kept)':>14} {start:>11.5g}  {q.unit}"
                        f"  {why}")
    return rows


def notes(ident: Identification) -> list[str]:
    out = ["not separable from voltages and rates (fixed before the fit):"]
    out += [f"  - {s}" for s in STRUCTURAL]
    if ident.verdict.pairs:
        out.append("hardly separable in this data (|correlation| > 0.95):")
        out += [f"  - {a} and {b} ({c:+.3f})" for a, b, c in ident.verdict.pairs]
    w = relative_width(ident.result)
    worst = int(np.argmax(w))
    out.append(f"widest interval: {ident.result.quantities[worst].name} "
               f"+-{100 * w[worst]:.2g} %")
    return out


def dmr_block(ident: Identification) -> dict[str, Any]:
    """The identified ``dmr.*`` values (validated by the schema)."""
    values = dmr_values(ident.result.params)
    return {k: v for k, v in params.validate(values).items() if k in values}


def write_preset(path: Path, ident: Identification, merge_into: str | None,
                 header: list[str]) -> None:
    """``path``: the ``dmr.*`` block alone, or the preset ``merge_into`` with it merged."""
    block = dmr_block(ident)
    values: dict[str, Any] = dict(params.read_preset(merge_into)) if merge_into else {}
    values.update(block)
    if merge_into:
        params.validate(values)  # the merged preset must load
    text = "".join(f"# {line}\n" for line in header) + params.to_preset(values)
    path.write_text(text)


def plot_fit(path: Path, name: str, h: float, measured: np.ndarray, model: np.ndarray,
             u: np.ndarray, nrmse: np.ndarray) -> Path:
    """Measured against model wheel rates (and the voltages) of one recording."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(measured)) * h
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for i, side in enumerate(("left", "right")):
        ax = axes[i]
        ax.plot(t, measured[:, i], lw=0.6, color="#999999", label="measured")
        ax.plot(t, model[:, i], lw=0.9, color="#0072B2", label="model (from rest)")
        ax.set_ylabel(f"{side} wheel [rad/s]")
        ax.set_title(f"{name}: {side} wheel, NRMSE {100 * nrmse[i]:.2f} %", fontsize=9)
        ax.legend(loc="upper right", fontsize=8)
    axes[2].plot(t, u[:, 0], lw=0.7, label="u_l")
    axes[2].plot(t, u[:, 1], lw=0.7, label="u_r")
    axes[2].set_ylabel("voltage [V]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summary(ident: Identification, validation: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """The JSON report."""
    r = ident.result
    return {
        "estimates": {q.name: {"value": float(x), "ci95": float(Z95 * s), "unit": q.unit}
                      for q, x, s in zip(r.quantities, r.estimate, r.std, strict=True)},
        "kept": dict(ident.kept),
        "fixed": {k: v for k, v in ident.fixed.items()},
        "hardly_separable": [[a, b, c] for a, b, c in ident.verdict.pairs],
        "structural": list(STRUCTURAL),
        "validation_nrmse": {k: [float(x) for x in v] for k, v in validation.items()},
        "residual_rms_rad_s": r.residual_rms, "rate_noise_rad_s": r.sigma,
        "fit_wall_s": r.wall_s, "function_evaluations": r.nfev, "converged": r.converged,
        "dmr": dmr_block(ident),
    }
