"""PNG figures of one or several runs (offline traces or bags), overlaid for comparison.

A run is anything with the array attributes of :class:`arnnedvsc_ros.core.simulate.Trace`
(t, y, yd, u, s_norm, sigma, w_norms, pose, pose_d); missing ones are skipped.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has(run, name: str) -> bool:
    a = getattr(run, name, None)
    return a is not None and len(a) > 0 and np.isfinite(np.asarray(a, float)).any()


def draw_levels(ax, t_end: float, levels: Mapping[str, float]) -> None:
    """Dotted horizontal lines (S*, n_s1, n_s2) with labels staggered so close ones stay legible."""
    for i, (name, value) in enumerate(levels.items()):
        ax.axhline(value, ls=":", lw=1, color="gray")
        ax.annotate(name, (t_end * (1.0 - 0.1 * i), value), fontsize=8, ha="right", va="bottom")


def plot_runs(runs: Mapping[str, object], out_dir: str | Path, *, s_lines: Mapping[str, float]
              | None = None, channel_names: tuple[str, str] = ("v [m/s]", "omega [rad/s]"),
              dpi: int = 110) -> list[Path]:
    """Write path.png, outputs.png, voltages.png, surface.png, learning.png; return the paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        written.append(path)

    first = next(iter(runs.values()))
    if _has(first, "pose"):
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        if _has(first, "pose_d"):
            ax.plot(first.pose_d[:, 0], first.pose_d[:, 1], "k--", lw=1, label="desired")
        for label, r in runs.items():
            ax.plot(r.pose[:, 0], r.pose[:, 1], lw=1.2, label=label)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend()
        ax.set_title("x-y path")
        save(fig, "path.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.yd[:, i], "k--", lw=1, label="reference")
        for label, r in runs.items():
            ax.plot(r.t, r.y[:, i], lw=1, label=label)
        ax.set_ylabel(channel_names[i])
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, "outputs.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        for label, r in runs.items():
            ax.plot(r.t, r.u[:, i], lw=0.8, label=label)
        ax.set_ylabel(f"u_{'lr'[i]} [V]")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, "voltages.png")

    if _has(first, "s_norm"):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for label, r in runs.items():
            ax.semilogy(r.t, np.maximum(r.s_norm, 1e-9), lw=0.8, label=label)
        draw_levels(ax, first.t[-1], s_lines or {})
        ax.set_ylabel("||S||")
        ax.set_xlabel("t [s]")
        ax.legend(loc="best", fontsize=8)
        save(fig, "surface.png")

    learners = {k: r for k, r in runs.items() if _has(r, "w_norms") and np.any(r.w_norms)}
    if learners:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for label, r in learners.items():
            axes[0].plot(r.t, r.sigma, lw=0.8, label=f"sigma {label}")
            for i in range(r.w_norms.shape[1]):
                axes[1].plot(r.t, r.w_norms[:, i], lw=0.8, label=f"||W{i + 1}|| {label}")
        axes[0].set_ylabel("sigma")
        axes[1].set_ylabel("weight norms")
        axes[1].set_xlabel("t [s]")
        for ax in axes:
            ax.legend(loc="best", fontsize=7)
        save(fig, "learning.png")
    return written
