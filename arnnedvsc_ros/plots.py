"""PNG figures of one or several runs (offline traces or bags), overlaid for comparison.

A run is anything with the array attributes of :class:`arnnedvsc_ros.core.simulation.simulate.Trace`
(t, y, yd, u, s_norm, sigma, w_norms, pose, pose_d); missing ones are skipped. A run may
also carry ``events`` (:class:`arnnedvsc_ros.core.simulation.events.SafetyEvent`), shaded on the
time
plots, and ``y_true`` (the robot's true motion) and ``y_est`` (the controller's estimate):
with them the output and error panels draw those two and the measured Y (quantised by the
encoders) only faint, or not at all with ``measured=False``. Legends sit beside the axes,
never on the curves.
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


LEVEL_STYLES = (":", "--", "-.")


def draw_levels(ax, t_end: float, levels: Mapping[str, float]) -> None:
    """Horizontal lines (S*, n_s1, n_s2), each its own style, named in the legend with its
    value (labels on the axes overlapped where two levels are close on the log scale)."""
    for i, (name, value) in enumerate(levels.items()):
        ax.axhline(value, ls=LEVEL_STYLES[i % len(LEVEL_STYLES)], lw=1, color="gray",
                   label=f"{name} = {value:.3g}")


MIN_SPAN = 0.002  # of the time axis: the narrowest span drawn (a lost sample stays visible)


def mark_events(ax, runs: Mapping[str, object]) -> None:
    """Shade each safety event of each run from its start to its end (at least
    ``MIN_SPAN`` of the axis wide, so a one-sample loss is seen). One legend entry per kind."""
    seen: set[str] = set()
    t_end = max((float(r.t[-1]) for r in runs.values() if len(getattr(r, "t", ()))),
                default=0.0)
    width = MIN_SPAN * t_end
    for r in runs.values():
        for e in getattr(r, "events", None) or []:
            c = EVENT_COLOURS.get(e.kind, "#999999")
            label = None if e.kind in seen else e.kind.replace("_", " ")
            seen.add(e.kind)
            ax.axvspan(e.t, e.t + max(e.duration_s, width), color=c, alpha=0.3, lw=0,
                       label=label)


def outside_legend(ax, **kw) -> None:
    """The legend to the right of the axes (it never covers a curve)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize=kw.pop("fontsize", 8), **kw)


def fit_to(ax, curves: list[np.ndarray]) -> None:
    """Y limits around ``curves`` (the true motion and the estimate), 8 % margin: the faint
    measured Y may be clipped, the motion is what the scale is for."""
    vals = np.concatenate([np.asarray(c, float).ravel() for c in curves]) if curves else []
    vals = vals[np.isfinite(vals)] if len(vals) else vals
    if len(vals):
        lo, hi = float(vals.min()), float(vals.max())
        pad = 0.08 * (hi - lo) or 0.05 * max(abs(hi), 1e-9)
        ax.set_ylim(lo - pad, hi + pad)


def signals(r, i: int, measured: bool = True) -> list[tuple[np.ndarray, str, dict]]:
    """The curves of channel ``i`` of run ``r``: (values, what, style). With the true motion:
    true solid, the controller's estimate dashed, the measured faint (if ``measured``);
    without: the measured Y solid."""
    out = []
    if _has(r, "y_true"):
        out.append((r.y_true[:, i], "true", {"lw": 1.2, "zorder": 3}))
        if _has(r, "y_est"):
            out.append((r.y_est[:, i], "estimate", {"lw": 0.8, "ls": "--", "alpha": 0.8,
                                                     "zorder": 2}))
        if measured:
            # under the others, faint: encoder steps toggle every sample and make a band
            out.append((r.y[:, i], "measured", {"lw": 0.4, "alpha": 0.1, "zorder": 1}))
    else:
        out.append((r.y[:, i], "", {"lw": 1.0}))
    return out


def path_error(r) -> np.ndarray | None:
    """Distance from the true position to the desired one at each sample [m]."""
    if not (_has(r, "pose") and _has(r, "pose_d")):
        return None
    return np.hypot(r.pose[:, 0] - r.pose_d[:, 0], r.pose[:, 1] - r.pose_d[:, 1])


def plot_runs(runs: Mapping[str, object], out_dir: str | Path, *, s_lines: Mapping[str, float]
              | None = None, channel_names: tuple[str, str] = ("v [m/s]", "omega [rad/s]"),
              dpi: int = 110, supply: float | None = None, measured: bool = True
              ) -> list[Path]:
    """Write path, outputs, errors, voltages, surface and learning PNGs; return the paths.

    ``supply``: the motor driver's limit [V], drawn as +/- lines on the voltage panels;
    ``measured``: also draw the measured Y (faint) where the true motion is known."""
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
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2,
                  borderaxespad=0.0)
        ax.set_title("x-y path")
        save(fig, "path.png")

    fig, axes = plt.subplots(2, 1, figsize=(9.5, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.yd[:, i], "k:", lw=1.2, label="reference")
        fit = [first.yd[:, i]]
        for label, r in runs.items():
            for values, what, style in signals(r, i, measured):
                ax.plot(r.t, values, color=col[label], label=f"{label} {what}".strip(),
                        **style)
                if what != "measured":
                    fit.append(values)
        if any(_has(r, "y_true") for r in runs.values()):
            fit_to(ax, fit)
        mark_events(ax, runs)
        ax.set_ylabel(channel_names[i])
        outside_legend(ax)
    axes[-1].set_xlabel("t [s]")
    save(fig, "outputs.png")

    _errors(plt, runs, col, channel_names, save, measured)
    _voltages(plt, runs, col, supply, save)

    if _has(first, "s_norm"):
        fig, ax = plt.subplots(figsize=(9.5, 3.5))
        for label, r in runs.items():
            if _has(r, "s_norm"):
                ax.semilogy(r.t, np.maximum(r.s_norm, 1e-9), lw=0.8, label=label,
                            color=col[label])
        draw_levels(ax, first.t[-1], s_lines or {})
        ax.set_ylabel("||S||")
        ax.set_xlabel("t [s]")
        outside_legend(ax)
        save(fig, "surface.png")

    learners = {k: r for k, r in runs.items() if _has(r, "w_norms") and np.any(r.w_norms)}
    if learners:
        _learning(plt, learners, col, save)
    return written


def _errors(plt, runs, col, channel_names: Sequence[str], save, measured: bool = True
            ) -> None:
    """E = Y_d - Y per channel on its own scale (of the true motion and the estimate where
    known, the measured faint), and the path error: what a full-scale output plot cannot
    show (a 0.006 m/s error on a 0.5 m/s signal)."""
    perr = {k: path_error(r) for k, r in runs.items()}
    rows = 3 if any(p is not None for p in perr.values()) else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9.5, 2.2 * rows + 0.6), sharex=True)
    for i in range(2):
        ax = axes[i]
        fit = [np.zeros(1)]
        for label, r in runs.items():
            for values, what, style in signals(r, i, measured):
                e = r.yd[:, i] - values
                ax.plot(r.t, e, color=col[label], label=f"{label} {what}".strip(),
                        **{**style, "lw": style["lw"] * 0.8})
                if what != "measured":
                    fit.append(e)
        if any(_has(r, "y_true") for r in runs.values()):
            fit_to(ax, fit)
        ax.axhline(0.0, color="k", lw=0.6)
        mark_events(ax, runs)
        ax.set_ylabel(f"e {channel_names[i]}")
        outside_legend(ax)
    if rows == 3:
        ax = axes[2]
        for label, p in perr.items():
            if p is not None:
                ax.plot(runs[label].t, p, lw=0.8, label=label, color=col[label])
        mark_events(ax, runs)
        ax.set_ylabel("path error [m]")
        ax.set_ylim(bottom=0.0)
        outside_legend(ax)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("tracking errors (Y_d - Y) and distance to the desired position")
    save(fig, "errors.png")


def _voltages(plt, runs, col, supply: float | None, save) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(9.5, 5.5), sharex=True)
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
        outside_legend(ax)
    axes[-1].set_xlabel("t [s]")
    save(fig, "voltages.png")


def _learning(plt, learners, col, save) -> None:
    """sigma on [0, 1]; the weight norms on a log axis (they span decades, W3 stays ~0)."""
    fig, axes = plt.subplots(2, 1, figsize=(9.5, 6), sharex=True)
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
        outside_legend(ax, fontsize=7)
    save(fig, "learning.png")


def uncertainty_figures(results: Sequence[Mapping], out: Path) -> list[Path]:
    """One PNG per scenario of ``results`` (the robustness study's reruns with the true
    Delta2 and the network's estimate recorded): estimate against truth, v and w, seed 0."""
    plt = _plt()
    paths = []
    for res in results:
        if "trace" not in res:
            continue
        tr = res["trace"]
        t, d, e = np.array(tr["t"]), np.array(tr["delta"]), np.array(tr["delta_hat"])
        fig, axes = plt.subplots(2, 1, figsize=(7.5, 4.2), sharex=True)
        for i, (ax, name) in enumerate(zip(axes, ("v [m/s per step]", "w [rad/s per step]"),
                                           strict=True)):
            ax.plot(t, d[:, i], lw=0.8, color="tab:blue", label="true Delta2")
            ax.plot(t, e[:, i], lw=1.2, color="tab:orange", label="network's estimate")
            ax.set_ylabel(name, fontsize=8)
            ax.grid(True, alpha=0.3)
            lo, hi = np.nanpercentile(np.concatenate([d[:, i], e[:, i]]), [1, 99])
            pad = 0.2 * (hi - lo) + 1e-9
            ax.set_ylim(lo - pad, hi + pad)
        axes[0].legend(fontsize=7, loc="upper right")
        axes[0].set_title(f"{res['scenario']} (seed 0): the lumped uncertainty and its "
                          "estimate", fontsize=9)
        axes[1].set_xlabel("t [s]")
        fig.tight_layout()
        path = Path(out) / f"delta_{res['scenario']}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths
