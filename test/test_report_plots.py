"""What a run reports offline: safety events, the counts' definitions, the progress line, the
plots (what each panel shows), labels, and resim against a baseline."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import matplotlib.figure
import numpy as np
import pytest

from arnnedvsc_ros.analysis.report import bag_label, comparison_table, unique_names
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.core.simulation.events import safety_events
from arnnedvsc_ros.core.simulation.metrics import learning_fraction, plant_counts
from arnnedvsc_ros.plots import COLOURS, PLOT_NAMES, plot_runs
from arnnedvsc_ros.progress import ProgressLine

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "dmr_circle.yaml"
H = 0.0025


# --- safety events and counts -------------------------------------------------------------------

def test_safety_events_from_sample_flags():
    n = 100
    t = np.arange(n) * H
    answered = np.ones(n, bool)
    answered[10] = False  # one lost sample
    answered[40:70] = False  # 30 samples = 75 ms without an answer
    held = np.zeros(n, bool)
    held[80:83] = True  # held ...
    held[83:85] = True  # ... then zeroed (0 V)
    u = np.full((n, 2), 5.0)
    u[83:85] = 0.0
    ev = [e.as_dict() for e in safety_events(t, H, answered, held, u, command_timeout=0.05)]
    assert ev == [
        {"kind": "unanswered", "t": 0.025, "duration_s": 0.0025, "samples": 1},
        {"kind": "unanswered", "t": 0.1, "duration_s": 0.075, "samples": 30},
        # 0 V from 50 ms (20 samples) into the 75 ms stretch: for the last 10 samples
        {"kind": "command_timeout", "t": 0.15, "duration_s": 0.025, "samples": 10},
        {"kind": "held", "t": 0.2, "duration_s": 0.0075, "samples": 3},
        {"kind": "zeroed", "t": 0.2075, "duration_s": 0.005, "samples": 2},
    ]


def test_no_event_in_a_clean_run():
    n = 50
    assert safety_events(np.arange(n) * H, H, np.ones(n, bool), np.zeros(n, bool),
                         np.ones((n, 2)), 0.05) == []


def test_learning_fraction_counts_only_computed_samples():
    # a held or unanswered sample has no sigma: it is neither learning nor not learning
    assert learning_fraction(np.array([1.0, 0.5, math.nan, 0.0, math.nan])) == pytest.approx(
        2 / 3)
    assert learning_fraction(np.array([math.nan])) == 0.0


def test_plant_counts_are_typed_and_nan_when_absent():
    c = plant_counts({"late_periods": "27", "late_fraction": "0.0045", "steps": "6000",
                      "period_p99_ms": "3.4"})
    assert c["late_periods"] == 27 and isinstance(c["late_periods"], int)
    assert c["steps"] == 6000 and c["late_fraction"] == 0.0045 and c["period_p99_ms"] == 3.4
    assert math.isnan(c["missed_deadlines"])


# --- the progress line --------------------------------------------------------------------------

def test_progress_uses_carriage_returns_only_on_a_terminal():
    log = io.StringIO()
    line = ProgressLine(log, every_s=3600.0, tty=False)
    for k in range(100):
        line.show(f"  step {k}")
    line.end("  done")
    assert "\r" not in log.getvalue()
    assert log.getvalue().splitlines() == ["step 0", "done"]  # one line per interval

    term = io.StringIO()
    line = ProgressLine(term, every_s=0.0, tty=True)
    line.show("step 1")
    line.show("step 2")
    line.end()
    assert term.getvalue().count("\r") == 3 and "\n" not in term.getvalue()


def test_progress_off_a_terminal_prints_news_only_and_its_last_state():
    log = io.StringIO()
    line = ProgressLine(log, every_s=0.0, tty=False)
    for text in ("waiting", "waiting", "t = 1", "t = 1", "t = 2"):
        line.show(text)
    line.end()
    assert log.getvalue().splitlines() == ["waiting", "t = 1", "t = 2"]  # no copies
    short = io.StringIO()
    line = ProgressLine(short, every_s=3600.0, tty=False)
    for k in (0, 3000, 6000):  # a run shorter than the interval
        line.show(f"step {k}/6000")
    line.end()
    assert short.getvalue().splitlines() == ["step 0/6000", "step 6000/6000"]


# --- plots --------------------------------------------------------------------------------------

class _Run:
    def __init__(self, n: int, offset: float, events=None) -> None:
        self.t = np.arange(n) * H
        self.yd = np.column_stack([np.full(n, 0.5), np.full(n, 0.1)])
        self.y = self.yd - offset
        self.u = np.column_stack([np.linspace(-30, 30, n), np.zeros(n)])
        self.s_norm = np.full(n, 0.1)
        self.sigma = np.ones(n)
        self.w_norms = np.column_stack([np.exp(-self.t * 300), np.full(n, 0.3),
                                        np.full(n, 1e-3), np.full(n, 2e-5)])
        ang = self.t * 0.1
        self.pose_d = np.column_stack([3 * np.cos(ang), 3 * np.sin(ang), ang])
        self.pose = self.pose_d + np.array([offset, 0.0, 0.0])
        self.events = events or []


@pytest.fixture
def figures(monkeypatch):
    """What each figure shows: per saved file, per axes: scale, limits, labels, colours."""
    seen: dict[str, list[dict]] = {}
    original = matplotlib.figure.Figure.savefig

    def spy(fig, path, *a, **kw):
        axes = []
        fig.canvas.draw()  # the layout as saved: where each legend and axes ends up
        for ax in fig.axes:
            _, labels = ax.get_legend_handles_labels()
            leg = ax.get_legend()
            box = ax.get_window_extent()
            outside = None if leg is None else not leg.get_window_extent().overlaps(box)
            axes.append({"yscale": ax.get_yscale(), "ylim": ax.get_ylim(),
                         "ylabel": ax.get_ylabel(), "labels": labels,
                         "colours": [ln.get_color() for ln in ax.get_lines()],
                         "alphas": {ln.get_label(): ln.get_alpha() for ln in ax.get_lines()},
                         "spans": len(ax.patches), "legend_outside": outside})
        seen[Path(path).name] = axes
        return original(fig, path, *a, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    return seen


def test_plots_show_errors_supply_events_and_log_weights(tmp_path, figures):
    from arnnedvsc_ros.core.simulation.events import SafetyEvent

    ev = [SafetyEvent("command_timeout", 0.1, 0.05, 20)]
    runs = {f"run{i}": _Run(200, 0.006 * (i + 1), ev if i == 0 else None) for i in range(8)}
    written = plot_runs(runs, tmp_path, supply=24.0)
    assert [p.name for p in written] == list(PLOT_NAMES)

    err = figures["errors.png"]
    assert [a["ylabel"] for a in err] == ["e v [m/s]", "e omega [rad/s]", "path error [m]"]
    # e_v on its own scale: a 0.006 m/s error is not squeezed against a 0.5 m/s signal
    lo, hi = err[0]["ylim"]
    assert hi - lo < 0.1
    assert err[0]["labels"][:8] == list(runs)  # curves carry the runs' labels
    assert "command timeout" in err[0]["labels"] and err[0]["spans"] >= 1

    volts = figures["voltages.png"][0]
    assert any("supply" in lab for lab in volts["labels"])
    assert volts["ylim"][1] >= 24.0 and volts["ylim"][0] <= -24.0
    assert volts["spans"] >= 1  # the event is marked on the voltages too

    # 8 runs, 8 colours a reader can tell apart
    assert len(set(figures["outputs.png"][0]["colours"][1:9])) == 8
    assert len(set(COLOURS)) == 8

    sig, w = figures["learning.png"]
    assert sig["ylim"][0] <= 0.0 and 1.0 <= sig["ylim"][1] <= 1.1  # sigma's [0, 1], fixed
    assert w["yscale"] == "log"


def test_plots_show_the_true_motion_and_the_estimate_and_shade_events(tmp_path, figures):
    """With ground truth: true motion and the controller's estimate carry the scale, the
    quantised measurement is faint (or absent on request); every event is a shaded span,
    a lost sample too; no legend lies on an axes."""
    from arnnedvsc_ros.core.simulation.events import SafetyEvent

    run = _Run(400, 0.004, [SafetyEvent("unanswered", 0.5, H, 1)])
    step = 0.2  # encoder quantisation of w: the measured Y jumps between levels
    run.y_true = run.y.copy()
    run.y_est = run.y + 0.001
    run.y = run.y_true + np.where(np.arange(400) % 2, step, -step)[:, None]
    plot_runs({"robot": run}, tmp_path, supply=24.0, s_lines={"S*": 0.01, "n_s1": 1.0,
                                                               "n_s2": 0.9})
    for name in ("outputs.png", "errors.png"):
        for ax in figures[name][:2]:
            assert {"robot true", "robot estimate", "robot measured"} <= set(ax["labels"])
            assert ax["alphas"]["robot measured"] <= 0.2  # faint
            lo, hi = ax["ylim"]
            assert hi - lo < 2 * step  # the scale is the motion's, not the encoder's band
            assert ax["spans"] >= 1  # the one lost sample is a shaded span, not a tick
    for name, axes in figures.items():
        for ax in axes:
            assert ax["legend_outside"] in (None, True), (name, ax["ylabel"])
    surface = figures["surface.png"][0]["labels"]
    assert {"S* = 0.01", "n_s1 = 1", "n_s2 = 0.9"} <= set(surface)  # named in the legend
    figures.clear()
    plot_runs({"robot": run}, tmp_path, measured=False)
    assert all("robot measured" not in ax["labels"] for ax in figures["outputs.png"])


def test_sim_lists_what_it_wrote_and_removes_stale_plots(tmp_path, capsys):
    out = tmp_path / "my_run"
    args = ["sim", "--config", str(CONFIG), "--duration", "0.2", "--quiet", "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    wrote = [ln for ln in printed.splitlines() if ln.startswith("wrote ")]
    assert len(wrote) == 1
    for name in ("metrics.json", "parameters.yaml", *PLOT_NAMES):
        assert str(out / name) in wrote[0]
        assert (out / name).exists()
    assert main([*args, "--no-plots"]) == 0
    assert f"removed {len(PLOT_NAMES)} PNGs" in capsys.readouterr().out
    assert not list(out.glob("*.png"))


# --- labels -------------------------------------------------------------------------------------

def test_a_bag_called_bag_is_labelled_by_its_run_folder(tmp_path):
    assert bag_label(tmp_path / "demo" / "bag") == "demo"
    assert bag_label(tmp_path / "arnn_circle") == "arnn_circle"
    assert unique_names([tmp_path / "a" / "bag", tmp_path / "b" / "bag"]) == ["a", "b"]
    assert unique_names([tmp_path / "a" / "bag", tmp_path / "b"], ["mine"]) == ["mine", "b"]


def test_analyze_label_names_the_column_and_curves(tmp_path, capsys):
    bag = tmp_path / "r" / "bag"
    assert main(["sim", "--config", str(CONFIG), "--duration", "0.2", "--quiet", "--no-plots",
                 "--out", str(tmp_path / "r"), "--bag", str(bag)]) == 0
    assert main(["analyze", str(bag), "--out", str(tmp_path / "a"), "--quiet", "--no-plots",
                 "--label", "eta 0.15"]) == 0
    assert list(json.loads((tmp_path / "a" / "metrics.json").read_text())) == ["eta 0.15"]
    text = capsys.readouterr().out
    assert "what it shows:" in text and "read more: docs/reproduction.md" in text


# --- resim against a baseline -------------------------------------------------------------------

def test_resim_ratio_is_against_a_baseline_resim(tmp_path, capsys):
    bag = tmp_path / "r" / "bag"
    assert main(["sim", "--config", str(CONFIG), "--duration", "1", "--quiet", "--no-plots",
                 "--out", str(tmp_path / "r"), "--bag", str(bag)]) == 0
    out = tmp_path / "w"
    assert main(["resim", str(bag), "--set", "arnn.eta=[0.1,0.1,0.1,0.1]", "--out", str(out),
                 "--quiet", "--no-plots"]) == 0
    printed = capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"recorded", "baseline", "resim"}
    # an offline bag's baseline is the recorded run again (same loop, same parameters)
    assert m["baseline"]["rms_v"] == pytest.approx(m["recorded"]["rms_v"], rel=1e-9)
    assert m["resim"]["rms_v"] != pytest.approx(m["baseline"]["rms_v"], rel=1e-9)
    row = next(ln for ln in (out / "comparison.txt").read_text().splitlines()
               if ln.startswith("rms_v "))
    assert float(row.split()[-1]) == pytest.approx(m["resim"]["rms_v"] / m["baseline"]["rms_v"],
                                                   rel=1e-3)
    assert "B/A = resim / baseline" in printed


def test_comparison_ratio_of_a_chosen_pair():
    table = comparison_table({"a": {"x": 2.0}, "b": {"x": 3.0}, "c": {"x": 6.0}}, ("b", "c"))
    assert table.splitlines()[0].split() == ["metric", "a", "b", "c", "B/A"]
    assert table.splitlines()[2].split() == ["x", "2", "3", "6", "2"]


def test_sweep_box_plots_are_readable_at_100_percent(tmp_path):
    from arnnedvsc_ros.sweep.table import box_plots

    rng = np.random.default_rng(0)
    rows = [{"scenario": s, "controller": c, "status": "ok", "rms_pos": float(x)}
            for s in ("nominal", "mismatch", "noise", "slip", "floor")
            for c in ("arnnedvsc", "dvsc", "pi") for x in rng.lognormal(-1, 0.5, 5)]
    (png,) = box_plots(rows, tmp_path, metrics=[("rms_pos", "RMS position error [m]")])
    head = png.read_bytes()[:24]  # PNG signature, then the IHDR chunk: width, height
    assert head[12:16] == b"IHDR"
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    # was 590 x 187 px for four panels (9 px text); now ~330 x 330 px per panel, 4 a row
    assert w >= 1200 and h >= 600, (w, h)


def test_event_lines_show_the_worst_kinds_and_the_longest_first():
    from arnnedvsc_ros.core.simulation.events import SafetyEvent, summary_lines

    events = [SafetyEvent("unanswered", 0.01 * i, 0.0025, 1) for i in range(8)]
    events += [SafetyEvent("command_timeout", 2.0, 0.01, 4),
               SafetyEvent("command_timeout", 1.0, 0.3, 120),
               SafetyEvent("command_timeout", 3.0, 0.02, 8)]
    lines = summary_lines(sorted(events, key=lambda e: e.t), limit=2)
    assert lines[0].startswith("command_timeout at t = 1.000 s for 300.0 ms (120 samples)")
    assert lines[1].startswith("command_timeout at t = 3.000 s")
    assert lines[2] == "... and 1 more command_timeout"
    assert lines[3].startswith("unanswered at t = 0.000 s") and lines[-1] == \
        "... and 6 more unanswered"


def test_what_it_shows_names_what_went_wrong_and_counts_in_the_singular():
    from arnnedvsc_ros import params
    from arnnedvsc_ros.analysis.report import story

    values = params.load(REPO / "config" / "dmr_robot.yaml")
    event = {"kind": "command_timeout", "t": 1.0, "duration_s": 0.01, "samples": 4}
    m = {"controller": "arnnedvsc", "rms_v": 0.01, "rms_omega": 0.1, "rms_pos": 0.002,
         "pos_rms_after_ramp": float("nan"), "duration_s": 1.0, "latency_max_ms": 2480.0,
         "period_max_ms": 3.0, "clock_lag_max_s": 2.49, "unanswered_states": 12,
         "steps": 400, "incomplete": ["the samples end at t = 1.000 s of the 15 s run"],
         "safety_events": [event], "mode": "realtime"}
    shows = story(m, values)[0]
    assert "a 2.5 s stall" in shows and "2.5 s behind wall time" in shows
    assert "12 of 400 samples lost their answer" in shows
    assert "incomplete bag: the samples end at t = 1.000 s" in shows
    assert "ends before the 3 s ramp does" in shows and " nan" not in shows
    assert "1 safety event (" in shows and "1 safety events" not in shows
    clean = dict(m, latency_max_ms=1.0, clock_lag_max_s=0.0, unanswered_states=0,
                 incomplete=[], safety_events=[], pos_rms_after_ramp=0.001)
    shows = story(clean, values)[0]
    assert "stall" not in shows and "behind" not in shows and "no safety event" in shows
    waited = story(dict(m, mode="lockstep"), values)[0]
    assert "no effect on the control" in waited and "a 2.5 s stall" not in waited
