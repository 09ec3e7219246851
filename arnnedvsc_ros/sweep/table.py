"""A sweep's results table (CSV; also Parquet if pyarrow is installed) and box plots."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

LABELS = ("scenario", "controller", "set", "seed", "status", "error", "key", "wall_s")
BOX_METRICS = (
    ("rms_v_true", "RMS v error [m/s]"),
    ("rms_omega_true", "RMS omega error [rad/s]"),
    ("chattering", "chattering, mean |dU| per step [V]"),
    ("chattering_steady", "chattering after the ramp [V]"),
)


def rows_of(records: Iterable[Mapping[str, Any]], order: Sequence[str] | None = None
            ) -> list[dict[str, Any]]:
    """Flat rows (labels, metrics, ``drawn:<name>`` columns), sorted by the spec's order
    (``order`` = the run keys in expansion order) or by the labels."""
    rows = []
    for rec in records:
        row = {k: rec.get(k) for k in LABELS}
        row.update(rec.get("metrics") or {})
        for name, val in (rec.get("drawn") or {}).items():
            row[f"drawn:{name}"] = val
        rows.append(row)
    if order is not None:
        pos = {k: i for i, k in enumerate(order)}
        rows.sort(key=lambda r: pos.get(r["key"], len(pos)))
    else:
        rows.sort(key=lambda r: (str(r["scenario"]), str(r["controller"]), str(r["set"]),
                                 r["seed"]))
    return rows


def columns_of(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    extra = sorted({k for r in rows for k in r} - set(LABELS))
    return list(LABELS) + extra


def write_table(rows: Sequence[Mapping[str, Any]], out: str | Path) -> list[Path]:
    """``out/results.csv`` (and ``results.parquet`` when pyarrow is importable)."""
    out = Path(out)
    cols = columns_of(rows)
    written = [out / "results.csv"]
    with written[0].open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: _cell(r.get(c)) for c in cols})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    table = pa.Table.from_pylist([{c: _cell(r.get(c)) for c in cols} for r in rows])
    pq.write_table(table, out / "results.parquet")
    written.append(out / "results.parquet")
    return written


def _cell(v: Any) -> Any:
    if isinstance(v, list | tuple):
        return " ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v)
    return v


def box_plots(rows: Sequence[Mapping[str, Any]], out: str | Path,
              metrics: Sequence[tuple[str, str]] = BOX_METRICS, dpi: int = 110,
              prefix: str = "box_", per_row: int = 4) -> list[Path]:
    """One PNG per metric: a panel per scenario (``per_row`` to a row), a box per controller
    (log scale). Sized to be read at 100 %: about 3.2 x 3 inches per panel at 110 dpi."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    paths = []
    for metric, label in metrics:
        if not any(isinstance(r.get(metric), float) for r in rows):
            continue
        cols = min(per_row, len(scenarios))
        nrows = -(-len(scenarios) // cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols + 0.8, 3.0 * nrows + 0.4),
                                 squeeze=False, sharey=True)
        flat = axes.ravel()
        for ax in flat[len(scenarios):]:
            ax.set_visible(False)
        for ax, sc in zip(flat, scenarios, strict=False):
            data = []
            for ct in controllers:
                vals = [r.get(metric) for r in rows if r["scenario"] == sc
                        and r["controller"] == ct and r.get("status") == "ok"]
                data.append([v for v in vals if isinstance(v, float) and math.isfinite(v)
                             and v > 0] or [math.nan])
            ax.boxplot(data, widths=0.6, showfliers=True, flierprops={"markersize": 2})
            ax.set_xticks(range(1, len(controllers) + 1), controllers, rotation=30,
                          fontsize=9)
            ax.set_yscale("log")
            ax.set_title(sc, fontsize=10)
            ax.tick_params(axis="y", labelsize=9)
            ax.grid(True, axis="y", alpha=0.3)
        fig.suptitle(label, fontsize=11)  # once, above: a long label fits no panel's side
        fig.tight_layout()
        path = out / f"{prefix}{metric}.png"
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        paths.append(path)
    return paths
