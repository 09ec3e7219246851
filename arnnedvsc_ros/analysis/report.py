"""Metrics of analysed runs, the side-by-side table, metrics.json / metrics.csv and plots."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.analysis.diagnostics import plant_status
from arnnedvsc_ros.core.simulation.events import SafetyEvent, parse_spans, safety_events
from arnnedvsc_ros.core.simulation.metrics import (
    controller_counts,
    plant_counts,
    pose_where_known,
    tracking_metrics,
    truth_where_known,
)

# the rows of the comparison table, in this order (then any other numeric key)
TABLE_KEYS = (
    "controller", "steps", "duration_s", "rms_v", "rms_omega", "iae_v", "iae_omega", "ise_v",
    "ise_omega", "itae_v", "itae_omega", "rms_pos", "max_pos_err", "final_pos_err",
    "rms_heading", "control_energy", "chattering", "peak_voltage", "saturation_fraction",
    "learning_fraction", "wall_s", "period_p50_ms", "period_p99_ms", "period_max_ms",
    "period_jitter_ms", "late_periods", "late_fraction", "latency_p50_ms", "latency_p99_ms",
    "latency_max_ms", "unanswered_states", "compute_p50_us", "compute_p99_us",
)


def run_metrics(run) -> dict[str, Any]:
    """The ``arnnedvsc sim`` metrics of a run (same keys, same function) plus timing and
    where the data came from."""
    values = run.values or params.defaults()
    m: dict[str, Any] = tracking_metrics(
        run.t, run.y, run.yd, run.u, run.pose, run.pose_d, run.saturated, run.sigma,
        voltage_limit=values["controller.voltage_limit"],
        steady_from=values["reference.ramp_time"])
    # the pose on the samples that have one: odometry may end before the samples do
    m.update(pose_where_known(run.t, run.y, run.yd, run.u, run.pose, run.pose_d,
                              steady_from=values["reference.ramp_time"]))
    # the true motion where the bag has the simulator's ground truth (its twist)
    m.update(truth_where_known(run.t, run.y, run.yd, run.u, run.y_true,
                               steady_from=values["reference.ramp_time"]))
    m["diverged"] = run.record.get("diverged") == "true"  # an offline run stopped as diverged
    m["wall_s"] = run.wall_s
    m["controller"] = run.controller
    timing = dict(run.timing)
    if run.source == "ros":
        # what the recorder saw (its receive times) is not the plant's timing: own names
        for key in [k for k in timing if k.startswith(("late_", "period_", "latency_"))]:
            timing["receive_" + key] = timing.pop(key)
    m.update(timing)
    diag = None
    if run.source == "ros":
        # the run's counts are the plant's own, recorded on /diagnostics (what `run` prints)
        ns = run.record.get("namespace", "/")
        diag = plant_status(run.path, ns)
        counts = plant_counts(diag)
        m.update({k: v for k, v in counts.items() if k != "steps"})
        m["plant_steps"] = counts["steps"]
        m.update(controller_counts(plant_status(run.path, ns, "controller")))
        for key in ("clock_lag_s", "clock_lag_max_s"):
            if key in diag:
                m[key] = _float(diag[key])
    events = events_of(run, values, diag)
    m["safety_events"] = [e.as_dict() for e in events]
    m["source"] = run.source
    m["package_version"] = run.record.get("package_version", "")
    m["inputs"] = dict(run.sources)
    m["missing"] = list(run.missing)
    m["incomplete"] = list(getattr(run, "incomplete", []))
    ps = m.get("plant_steps")
    if isinstance(ps, int) and ps < m.get("steps", 0):
        # a cut bag: its newest /diagnostics came before its last samples
        m["incomplete"].append(f"the plant's counts are its last status in the bag, at sample "
                               f"{ps} of the {m['steps']} recorded")
    m["topic_extents"] = {k: list(v) for k, v in getattr(run, "extents", {}).items()}
    m["notes"] = list(run.notes)
    return m


GENERIC = {"bag", "bags", "rosbag", "rosbag2"}  # names that say nothing about the run


def bag_label(path: Path) -> str:
    """A bag's name for its curves: its folder's, or its parent's when the folder is just
    called 'bag' (``out/demo/bag`` is the run "demo")."""
    p = path.resolve()
    return p.parent.name if p.name.lower() in GENERIC and p.parent.name else p.name


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def events_of(run, values: Mapping[str, Any], diag: Mapping[str, str] | None = None
              ) -> list[SafetyEvent]:
    """The run's safety events (core/simulation/events.py), from what its bag says about each
    sample;
    ``diag``: the plant's last /diagnostics status (its own 0 V stretches)."""
    if run.answered is None or not len(run.t):
        return []
    held = run.held if run.held is not None else np.zeros(len(run.t), bool)
    timeout = values["plant.command_timeout"] if run.source == "ros" else None
    spans = parse_spans((diag or {}).get("command_timeout_spans"))
    return safety_events(run.t, values["sample_time"], run.answered, held, run.u, timeout,
                         spans)


def unique_names(paths: Sequence[Path], labels: Sequence[str] | None = None) -> list[str]:
    """Each bag's label (``labels`` first, in order, then :func:`bag_label`); parent/name
    where two bags share a name."""
    labels = list(labels or [])
    names = [labels[i] if i < len(labels) else bag_label(p) for i, p in enumerate(paths)]
    out = []
    for p, n in zip(paths, names, strict=True):
        out.append(f"{p.resolve().parent.name}/{n}" if names.count(n) > 1 else n)
    if len(set(out)) < len(out):
        out = [f"{n}#{i}" for i, n in enumerate(out)]
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        # no figure (a run too short for it, a topic not recorded): say so, not "nan"
        return "n/a" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def comparison_table(metrics: Mapping[str, Mapping[str, Any]],
                     ratio: tuple[str, str] | None = None) -> str:
    """Rows = metrics, columns = runs; a last column B/A (the ratio of run ``ratio[1]`` to run
    ``ratio[0]``; by default the second to the first when there are two runs)."""
    names = list(metrics)
    if ratio is None and len(names) == 2:
        ratio = (names[0], names[1])
    keys = [k for k in TABLE_KEYS if any(k in m for m in metrics.values())]
    keys += sorted({k for m in metrics.values() for k, v in m.items()
                    if k not in keys and isinstance(v, int | float)})
    cols = [names[0]] if len(names) == 1 else names
    header = ["metric", *cols] + (["B/A"] if ratio else [])
    rows = [header]
    for k in keys:
        vals = [metrics[n].get(k, "") for n in names]
        row = [k, *(_fmt(v) for v in vals)]
        if ratio:
            a, b = (metrics[n].get(k, "") for n in ratio)
            ok = all(isinstance(x, int | float) and not isinstance(x, bool) for x in (a, b))
            row.append(f"{b / a:.4g}" if ok and a not in (0, 0.0) and not math.isnan(a)
                       and not math.isnan(b) else "")
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                       for i, (c, w) in enumerate(zip(r, widths, strict=True))) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def write_csv(metrics: Mapping[str, Mapping[str, Any]], path: Path) -> None:
    """metrics.csv: one row per bag; lists joined with '; '."""
    keys = [k for k in TABLE_KEYS if any(k in m for m in metrics.values())]
    keys += sorted({k for m in metrics.values() for k in m if k not in keys})
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["bag", *keys])
        for name, m in metrics.items():
            row = [name]
            for k in keys:
                v = m.get(k, "")
                if isinstance(v, list):
                    v = "; ".join(map(str, v))
                elif isinstance(v, dict):
                    v = "; ".join(f"{a}={b}" for a, b in v.items())
                elif isinstance(v, float):
                    v = "" if math.isnan(v) else repr(v)
                row.append(v)
            w.writerow(row)


@dataclass
class _Decimated:
    """A run thinned to at most ``points`` samples for plotting (every k-th sample)."""

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    u: np.ndarray
    s_norm: np.ndarray | None
    sigma: np.ndarray | None
    w_norms: np.ndarray | None
    pose: np.ndarray | None
    pose_d: np.ndarray | None
    events: list | None = None
    y_true: np.ndarray | None = None  # the robot's true motion, where the run has it
    y_est: np.ndarray | None = None  # the controller's estimate of Y, where it has one


def decimate(run, points: int = 20_000, events: list | None = None) -> _Decimated:
    step = max(1, len(run.t) // points)

    def d(a):
        return None if a is None else a[::step]

    return _Decimated(t=d(run.t), y=d(run.y), yd=d(run.yd), u=d(run.u), s_norm=d(run.s_norm),
                      sigma=d(run.sigma), w_norms=d(run.w_norms), pose=d(run.pose),
                      pose_d=d(run.pose_d), events=events,
                      y_true=d(getattr(run, "y_true", None)), y_est=d(getattr(run, "y_est", None)))


def surface_lines_of(run) -> dict[str, float]:
    """S* (and n_s1, n_s2 for ARNNEDVSC) from the recorded parameters (defaults if none)."""
    values = dict(run.values or params.defaults())
    if run.controller in ("arnnedvsc", "dvsc"):
        values["controller.type"] = run.controller
    return params.surface_lines(values)


def plot(runs: Mapping[str, Any], out: Path, points: int = 20_000,
         metrics: Mapping[str, Mapping[str, Any]] | None = None) -> list[Path]:
    """Overlaid PNGs (path, outputs, voltages, surface, learning) of ``runs``; the safety
    events are those of ``metrics`` (by run name) where given."""
    from arnnedvsc_ros import factory
    from arnnedvsc_ros.plots import plot_runs

    first = next(iter(runs.values()))
    narma = first.values is not None and factory.is_narma(first.values)
    channels = ("y1", "y2") if narma else ("v [m/s]", "omega [rad/s]")
    def events(name: str, r) -> list[SafetyEvent]:
        if metrics is not None and name in metrics:
            return [SafetyEvent(**e) for e in metrics[name].get("safety_events") or []]
        return events_of(r, r.values or params.defaults())

    thin = {k: decimate(r, points, events(k, r)) for k, r in runs.items()}
    supply = (first.values or params.defaults())["plant.supply_voltage"]
    return plot_runs(thin, out, s_lines=surface_lines_of(first), channel_names=channels,
                     supply=supply)


def _g(v: Any) -> str:
    return f"{v:.2g}" if isinstance(v, float) and math.isfinite(v) else str(v)


def _num(m: Mapping[str, Any], key: str) -> float:
    """A metric as a float, NaN when absent, null or not a number."""
    v = m.get(key)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def plural(n: int, word: str) -> str:
    """'1 safety event', '2 safety events'."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


STALL_MS = 50.0  # a period or a state -> command wait this long is a stall (the driver's
# default command timeout: the robot coasts at 0 V past it)
LAG_S = 0.05  # the sample clock this far behind wall time (real time) is worth saying


def troubles(m: Mapping[str, Any]) -> list[str]:
    """What went wrong in a run beside the tracking, from its metrics: stalls, clock lag,
    lost samples and an incomplete recording. Empty for a clean run."""
    out = []
    stall = max(_num(m, "latency_max_ms"), _num(m, "period_max_ms"))
    if stall > STALL_MS and m.get("mode") == "lockstep":
        out.append(f"the simulated clock waited up to {stall / 1e3:.2g} s for an answer (a "
                   "stall of the machine or a node; lock-step: no effect on the control)")
    elif stall > STALL_MS:
        out.append(f"a {stall / 1e3:.2g} s stall (the longest tick period or state -> command "
                   "wait: the machine or a node paused)")
    lag = _num(m, "clock_lag_max_s")
    if lag > LAG_S:
        out.append(f"the sample clock fell {lag:.2g} s behind wall time (clock_lag_max_s)")
    lost = _num(m, "unanswered_states")
    if lost > 0:
        steps = _num(m, "steps")
        of = f" of {int(steps)}" if math.isfinite(steps) else ""
        out.append(f"{int(lost)}{of} samples lost their answer (unanswered_states)")
    for what in m.get("incomplete") or []:
        out.append(f"incomplete bag: {what}")
    return out


def story(m: Mapping[str, Any], values: Mapping[str, Any] | None = None) -> list[str]:
    """Two lines: what a run shows (from its metrics and parameters) and where to read why."""
    v = values or {}
    ctrl = m.get("controller", "?")
    pos = m.get("rms_pos")
    robot = v.get("pose_loop.enabled", False) or v.get("robot.feedback", "measured") != "measured"
    n_events = len(m.get("safety_events") or [])
    dmr = not factory.is_narma(v) if "plant.model" in v else pos is not None
    parts = []
    if math.isfinite(_num(m, "rms_v")) and dmr and isinstance(pos, float) \
            and math.isfinite(pos):  # the DMR with a pose
        if math.isfinite(_num(m, "rms_v_true")):
            parts.append(f"{ctrl} tracks v to {_g(m.get('rms_v_true'))} m/s and w to "
                         f"{_g(m.get('rms_omega_true'))} rad/s RMS on the true motion "
                         f"(measured: {_g(m.get('rms_v'))} m/s, {_g(m.get('rms_omega'))} rad/s)")
        else:
            parts.append(f"{ctrl} tracks v to {_g(m.get('rms_v'))} m/s and w to "
                         f"{_g(m.get('rms_omega'))} rad/s RMS as measured (no ground truth)")
        ramp = float(v.get("reference.ramp_time", 0.0) or 0.0)
        if v.get("pose_loop.enabled", False):
            after = _num(m, "pos_rms_after_ramp")
            if math.isfinite(after):
                parts.append(f"the pose loop keeps the path to {_g(after)} m RMS after the ramp")
            else:
                parts.append(f"the run ({_g(_num(m, 'duration_s'))} s) ends before the "
                             f"{_g(ramp)} s ramp does: no after-ramp path figure (the path "
                             f"is {_g(pos)} m RMS off over the run)")
        else:
            parts.append(f"the path stays {_g(pos)} m RMS off the desired one since the law "
                         "tracks [v, w], not the pose (the start-up lag is never corrected)")
        if ctrl == "arnnedvsc" and v.get("robot.learning_law", "paper") == "paper":
            parts.append("||W1..3|| decay and W4 does the learning")
    elif dmr and math.isfinite(_num(m, "rms_v")):
        parts.append(f"{ctrl} tracks v to {_g(m.get('rms_v'))} m/s and w to "
                     f"{_g(m.get('rms_omega'))} rad/s RMS (no pose recorded: no path figure)")
    else:
        parts.append(f"{ctrl} tracks y1 to {_g(m.get('rms_v'))} and y2 to "
                     f"{_g(m.get('rms_omega'))} RMS")
    parts.extend(troubles(m))
    parts.append(f"{plural(n_events, 'safety event')} (listed above)" if n_events
                 else "no safety event")
    why = ("docs/design-notes.md (the robot-ready law, with measurements)" if robot else
           "docs/reproduction.md (why the offset, the overshoot and the flat weights)")
    return ["what it shows: " + "; ".join(parts) + ".",
            f"read more: {why}, docs/ros.md (timing and counts), docs/bags.md (analysis)."]


# the plant's and the controller's counts printed beside the events (not events themselves)
COUNT_KEYS = ("missed_deadlines", "late_periods", "dropped_commands",
              "controller_dropped_states", "controller_dropped_references")


def events_lines(name: str, m: Mapping[str, Any], limit: int = 5) -> list[str]:
    """The safety events of a run (its metrics' ``safety_events``): a head with the count of
    each kind listed, one line per event, then the plant's other counts (not events) and a
    word where the plant counted more 0 V timeouts than it listed."""
    from arnnedvsc_ros.core.simulation.events import KINDS, SafetyEvent, summary_lines

    events = [SafetyEvent(**e) for e in m.get("safety_events") or []]
    kinds = {k: sum(e.kind == k for e in events) for k in KINDS}
    head = f"{name}: safety events: " + (str(len(events)) if events else "none")
    if events:
        head += " (" + ", ".join(f"{k} {n}" for k, n in kinds.items() if n) + ")"
    lines = [head] + ["  " + line for line in summary_lines(events, limit)]
    counted = _num(m, "command_timeouts")
    if math.isfinite(counted) and int(counted) != kinds["command_timeout"]:
        lines.append(f"  the plant counted {plural(int(counted), '0 V timeout')}; "
                     f"{kinds['command_timeout']} listed (its diagnostics list the first 100 "
                     "and a bag or run from before this version lists none)")
    extra = [f"{key} {_fmt(v)}" for key in COUNT_KEYS
             if isinstance(v := m.get(key), int | float) and math.isfinite(v) and v]
    if extra:
        lines.append(f"{name}: counts (not safety events): " + ", ".join(extra))
    return lines
