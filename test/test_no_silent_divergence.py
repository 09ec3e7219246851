"""No silent divergence: the check itself, ``sim``'s exit, the fast path, the tune.

The diverging run here is a deliberately unstable gain set, not a model defect: the PI's wheel
loop with kp = 1000 V/(rad/s) (10^4 x the baseline's) and no voltage limit (1e6 V) against a
24 V robot. The command delay puts a pole of that loop far outside the unit circle, so the
wheels run away to many times the motors' no-load speed at 24 V within a few tenths of a
second, whatever the law's nominal model is.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import yaml
from ros_helpers import REPO, needs_ros

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.core.simulation.divergence import divergence_line, first_divergence
from arnnedvsc_ros.sweep.execute import run_one

UNSTABLE = {"controller.type": "pi", "pi.kp": 1000.0, "controller.voltage_limit": 1e6,
            "sim.duration": 0.5}


# --- the check, on arrays built by hand --------------------------------------------------------

def test_the_first_bad_sample_is_found_whatever_signal_it_is_in():
    t = np.arange(20) * 0.01
    y, u = np.zeros((20, 2)), np.ones((20, 2))
    assert first_divergence(t, {"y": y, "u": u}, (1.0, 2.0), 24.0) is None
    u[12, 1] = np.nan
    y[9, 1] = 2.5  # w beyond 2 rad/s three samples before the NaN
    d = first_divergence(t, {"y": y, "u": u}, (1.0, 2.0), 24.0, {"y": ("v", "w")})
    assert (d.step, d.t) == (9, pytest.approx(0.09))
    assert "|w| = 2.5 rad/s" in d.what
    assert divergence_line(d).startswith("diverged at t = 0.09 s: ")
    y[9, 1] = 0.0
    d = first_divergence(t, {"y": y, "u": u}, (1.0, 2.0), 24.0)
    assert d.step == 12 and "u[1] = nan" in d.what
    u[4, 0] = -30.0  # a command beyond the law's own limit
    assert first_divergence(t, {"y": y, "u": u}, (1.0, 2.0), 24.0).step == 4
    # without bounds only finiteness counts
    assert first_divergence(t, {"y": y * 0 + 1e12, "u": u}).step == 12


def test_the_bound_is_five_times_the_no_load_speed_at_the_supply():
    values = params.load(REPO / "config" / "dmr_circle.yaml", {"sim.duration": 0.01})
    # no-load wheel rate 24 V / (0.03 V s/rad x 30) = 26.7 rad/s: x 5 x r = 10.67 m/s
    v_max = 5 * 24.0 / (0.03 * 30.0) * 0.08
    from arnnedvsc_ros.offline import run_set

    trace = run_set(values).trace
    assert factory.divergence_of(trace, values) is None
    assert trace.y_true is None  # no noise: Y is the truth; give it a truth that runs away
    trace.y_true = trace.y.copy()
    trace.y_true[1, 0] = 1.001 * v_max
    d = factory.divergence_of(trace, values)
    assert d.step == 1 and f"{v_max:.4g} m/s" in d.what and "true v" in d.what


# --- sim and the fast path ---------------------------------------------------------------------

def test_sim_and_the_fast_path_end_a_diverged_run_at_the_same_sample(tmp_path, capsys):
    out = tmp_path / "run"
    sets = [a for k, v in UNSTABLE.items() for a in ("--set", f"{k}={v}")]
    rc = main(["sim", "--config", str(REPO / "config" / "dmr_circle_pi.yaml"), *sets,
               "--out", str(out), "--quiet"])
    cap = capsys.readouterr()
    assert rc == 1
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("arnnedvsc sim: diverged at t = "), cap.err
    assert "metric" not in cap.out
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"] is True and 0.0 < m["diverged_at_s"] < 0.5
    assert not list(out.glob("*.png"))
    # the compiled loop of the sweep and the tune, on the same values: the same sample
    values = params.load(REPO / "config" / "dmr_circle_pi.yaml", dict(UNSTABLE))
    rec = run_one({"values": values, "key": "k"})
    assert rec["status"] == "diverged"
    assert rec["error"] == f"diverged at t = {m['diverged_at_s']:.4g} s: {m['diverged_what']}"


def test_a_stable_paper_preset_is_not_flagged(tmp_path):
    values = params.load(REPO / "config" / "dmr_circle.yaml", {"sim.duration": 3.0})
    rec = run_one({"values": values, "key": "k"})
    assert rec["status"] == "ok" and rec["error"] == ""


# --- the tune ----------------------------------------------------------------------------------

def test_a_tune_whose_every_trial_diverged_says_so_and_writes_no_best_yaml(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "base": str(REPO / "config" / "dmr_circle_pi.yaml"),
        "set": {**UNSTABLE, "sim.duration": 0.5, "reference.ramp_time": 0.1},
        "scenarios": {"nominal": {}}, "seeds": 1,
        "space": {"pi.ki": {"low": 1.0, "high": 10.0}},
        "objective": {"weights": {"rms_v_true": 1.0}}, "prune": False, "seed": 3}))
    rc = main(["tune", str(spec), "--trials", "2", "--workers", "1", "--out",
               str(tmp_path / "out"), "--quiet", "--no-plots"])
    assert rc == 3
    assert not (tmp_path / "out" / "best.yaml").exists()
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("arnnedvsc tune: every trial failed (2 complete trials, all 2 of "
                           "their runs failed; e.g. nominal/seed 0: diverged: diverged at t = ")


# --- the controller node ----------------------------------------------------------------------

@needs_ros
def test_a_law_that_keeps_diverging_after_its_reset_is_an_error_in_diagnostics(capfd):
    """The real controller node in this process: a law poisoned once is reset and WARN (the
    fault test of test_nodes_faults); poisoned again right after its reset it is not
    recovering, and /diagnostics, as a real subscriber receives it, says ERROR until the law
    has run a clean second."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from ros_helpers import CONFIG, fresh_domain
    from test_nodes_faults import _ref_msg, _state_msg

    from arnnedvsc_ros.nodes.controller import Controller
    from arnnedvsc_ros.nodes.law_guard import RECOVERY_S

    rclpy.init(args=["--ros-args", "--params-file", str(CONFIG), "-p", "timing.mode:=lockstep"],
               domain_id=fresh_domain())
    node = listener = None
    try:
        node = Controller()
        h_ns = 2_500_000
        clean = round(RECOVERY_S / node.h)
        from rclpy.serialization import serialize_message

        for k in range(clean + 200):  # the reference as it arrives: serialized Odometry
            node._add_reference(serialize_message(_ref_msg(k * h_ns, 0.5, 0.1)))
        k = 0

        def step(n: int = 1) -> None:
            nonlocal k
            for _ in range(n):
                node._on_state(serialize_message(_state_msg(k * h_ns, [1.0, 1.0])))
                k += 1

        got: list = []
        listener = rclpy.create_node("diag_listener")
        listener.create_subscription(DiagnosticArray, "/diagnostics", got.append, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(listener)

        def diag():
            got.clear()
            end = time.monotonic() + 10.0
            while not got and time.monotonic() < end:
                node._diagnostics()
                executor.spin_once(timeout_sec=0.1)
            assert got, "no /diagnostics"
            st = got[-1].status[0]
            return st, {kv.key: kv.value for kv in st.values}

        step(20)
        node.law.rnn.W2[:] = np.nan
        step()
        st, vals = diag()
        assert st.level == DiagnosticStatus.WARN and vals["law_failing"] == "0"
        step(5)
        node.law.rnn.W2[:] = np.nan  # diverged again, 5 samples after the reset
        step()
        st, vals = diag()
        assert st.level == DiagnosticStatus.ERROR, st
        assert "keeps diverging" in st.message
        assert (vals["law_resets"], vals["repeat_resets"], vals["law_failing"]) == ("2", "1", "1")
        assert "not recovering" in capfd.readouterr().err
        step(clean - 1)
        assert diag()[0].level == DiagnosticStatus.ERROR  # not yet a clean second
        step()
        st, vals = diag()
        assert st.level == DiagnosticStatus.WARN and vals["law_failing"] == "0"
        executor.shutdown()
    finally:
        if listener is not None:
            listener.destroy_node()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
