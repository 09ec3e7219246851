"""PNG figures of one or several runs (offline traces or bags), overlaid for comparison.

A run is anything with the array attributes of :class:`arnnedvsc_ros.core.simulate.Trace`
(t, y, yd, u, s_norm, sigma, w_norms, pose, pose_d); missing ones are skipped. A run may
also carry ``events`` (:class:`arnnedvsc_ros.core.events.SafetyEvent`), marked on the
time plots.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

# every figure plot_runs can write (so a rerun without plots can remove stale ones)
PLOT_NAMES = ("path.png", "outputs.png", "errors.png", "voltages.png", "surface.png",
              "learning.png")
# 8 colours a reader tells apart (Okabe-Ito, with black kept for the reference)
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#8C564B",
           "#F0E442")
EVENT_COLOURS = {"unanswered": "#999999", "held": "#E69F00", "zeroed": "#D55E00",
                 "command_timeout": "#CC0000"}
W_STYLES = ("-", "--", "-.", ":")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has(run, name: str) -> bool:
    a = getattr(run, name, None)
    return a is not None and len(a) > 0 and np.isfinite(np.asarray(a, float)).any()


def colour(i: int) -> str:
    """The colour of the i-th run (they repeat only past 8 runs)."""
    return COLOURS[i % len(COLOURS)]


def remove_plots(out_dir: str | Path) -> list[Path]:
    """Delete the figures :func:`plot_runs` writes from ``out_dir``; return what was removed."""
    removed = []
    for name in PLOT_NAMES:
        p = Path(out_dir) / name
        if p.is_file():
            p.unlink()
            removed.append(p)
    return removed


def draw_levels(ax, t_end: float, levels: Mapping[str, float]) -> None:
    """Dotted horizontal lines (S*, n_s1, n_s2) with labels staggered so close ones stay legible."""
    for i, (name, value) in enumerate(levels.items()):
        ax.axhline(value, ls=":", lw=1, color="gray")
        ax.annotate(name, (t_end * (1.0 - 0.1 * i), value), fontsize=8, ha="right", va="bottom")


SHORT_S = 0.01  # a stretch shorter than this (4 samples) is a tick on the time axis, not a span


def mark_events(ax, runs: Mapping[str, object]) -> None:
    """Mark each safety event of each run: a shaded span from its start to its end, or for a
    short one (a lost sample or two) a tick at the bottom of the axes, so hundreds of them on
    a loaded machine stay a rug instead of hiding the curves. One legend entry per kind."""
    seen: set[str] = set()
    ticks: dict[str, list[float]] = {}
    for r in runs.values():
        for e in getattr(r, "events", None) or []:
            if e.duration_s < SHORT_S:
                ticks.setdefault(e.kind, []).append(e.t)
                continue
            c = EVENT_COLOURS.get(e.kind, "#999999")
            label = None if e.kind in seen else e.kind.replace("_", " ")
            seen.add(e.kind)
            ax.axvspan(e.t, e.t + e.duration_s, color=c, alpha=0.3, lw=0, label=label)
    for kind, ts in ticks.items():
        label = None if kind in seen else kind.replace("_", " ")
        ax.plot(ts, np.zeros(len(ts)), "|", ms=8, mew=1.0, clip_on=False, label=label,
                color=EVENT_COLOURS.get(kind, "#999999"), transform=ax.get_xaxis_transform())


def path_error(r) -> np.ndarray | None:
    """Distance from the true position to the desired one at each sample [m]."""
    if not (_has(r, "pose") and _has(r, "pose_d")):
        return None
    return np.hypot(r.pose[:, 0] - r.pose_d[:, 0], r.pose[:, 1] - r.pose_d[:, 1])


def plot_runs(runs: Mapping[str, object], out_dir: str | Path, *, s_lines: Mapping[str, float]
              | None = None, channel_names: tuple[str, str] = ("v [m/s]", "omega [rad/s]"),
              dpi: int = 110, supply: float | None = None) -> list[Path]:
    """Write path, outputs, errors, voltages, surface and learning PNGs; return the paths.

    ``supply``: the motor driver's limit [V], drawn as +/- lines on the voltage panels."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    col = {label: colour(i) for i, label in enumerate(runs)}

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
            if _has(r, "pose"):
                ax.plot(r.pose[:, 0], r.pose[:, 1], lw=1.2, label=label, color=col[label])
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8)
        ax.set_title("x-y path")
        save(fig, "path.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.yd[:, i], "k--", lw=1, label="reference")
        for label, r in runs.items():
            ax.plot(r.t, r.y[:, i], lw=1, label=label, color=col[label])
        mark_events(ax, runs)
        ax.set_ylabel(channel_names[i])
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, "outputs.png")

    _errors(plt, runs, col, channel_names, save)
    _voltages(plt, runs, col, supply, save)

    if _has(first, "s_norm"):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for label, r in runs.items():
            if _has(r, "s_norm"):
                ax.semilogy(r.t, np.maximum(r.s_norm, 1e-9), lw=0.8, label=label,
                            color=col[label])
        draw_levels(ax, first.t[-1], s_lines or {})
        ax.set_ylabel("||S||")
        ax.set_xlabel("t [s]")
        ax.legend(loc="best", fontsize=8)
        save(fig, "surface.png")

    learners = {k: r for k, r in runs.items() if _has(r, "w_norms") and np.any(r.w_norms)}
    if learners:
        _learning(plt, learners, col, save)
    return written


def _errors(plt, runs, col, channel_names: Sequence[str], save) -> None:
    """E = Y_d - Y per channel on its own scale, and the path error: what a full-scale output
    plot cannot show (a 0.006 m/s error on a 0.5 m/s signal)."""
    perr = {k: path_error(r) for k, r in runs.items()}
    rows = 3 if any(p is not None for p in perr.values()) else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.2 * rows + 0.6), sharex=True)
    for i in range(2):
        ax = axes[i]
        for label, r in runs.items():
            ax.plot(r.t, r.yd[:, i] - r.y[:, i], lw=0.8, label=label, color=col[label])
        ax.axhline(0.0, color="k", lw=0.6)
        mark_events(ax, runs)
        ax.set_ylabel(f"e {channel_names[i]}")
        ax.legend(loc="best", fontsize=8)
    if rows == 3:
        ax = axes[2]
        for label, p in perr.items():
            if p is not None:
                ax.plot(runs[label].t, p, lw=0.8, label=label, color=col[label])
        mark_events(ax, runs)
        ax.set_ylabel("path error [m]")
        ax.set_ylim(bottom=0.0)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("tracking errors (Y_d - Y) and distance to the desired position")
    save(fig, "errors.png")


def _voltages(plt, runs, col, supply: float | None, save) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        for label, r in runs.items():
            ax.plot(r.t, r.u[:, i], lw=0.8, label=label, color=col[label])
        if supply:
            for sign in (1.0, -1.0):
                ax.axhline(sign * supply, color="k", ls="--", lw=0.8,
                           label=f"±supply {supply:g} V" if sign > 0 else None)
            ax.set_ylim(-1.15 * supply, 1.15 * supply)
        mark_events(ax, runs)
        ax.set_ylabel(f"u_{'lr'[i]} [V]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, "voltages.png")


def _learning(plt, learners, col, save) -> None:
    """sigma on [0, 1]; the weight norms on a log axis (they span decades, W3 stays ~0)."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top = max(float(np.nanmax(r.w_norms)) for r in learners.values())
    for label, r in learners.items():
        axes[0].plot(r.t, r.sigma, lw=0.8, label=label, color=col[label])
        for i in range(r.w_norms.shape[1]):
            w = np.asarray(r.w_norms[:, i], float)
            if np.any(w > 0):
                axes[1].semilogy(r.t, np.where(w > 0, w, np.nan), lw=0.9, color=col[label],
                                 ls=W_STYLES[i % len(W_STYLES)],
                                 label=f"||W{i + 1}|| {label}")
    # [0, 1] with a margin: sigma sits at 1 while learning, and must not hide in the frame
    axes[0].set_ylim(-0.04, 1.04)
    axes[0].set_yticks([0.0, 0.5, 1.0])
    axes[0].set_ylabel("sigma")
    if top > 0:  # twelve decades below the largest norm: a decay to 1e-160 stays readable
        axes[1].set_ylim(bottom=top * 1e-12, top=top * 3.0)
    axes[1].set_ylabel("weight norms (log)")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.legend(loc="best", fontsize=7, ncol=2)
    save(fig, "learning.png")
