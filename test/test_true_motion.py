"""The error on the true motion beside the measured one (``*_true``): offline in sim and the
sweep, and what the summary line says it uses."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ros_helpers import REPO

from arnnedvsc_ros import params
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.sweep.execute import run_one


def test_measurement_noise_adds_its_variance_to_the_measured_error_only(tmp_path, capsys):
    """White noise n(k) of std s on the measured v is independent of the true v(k) (the loop
    reacts to earlier noise only), so rms_v^2 = rms_v_true^2 + s^2 up to sampling error: a
    property of the two metrics, not a number copied from the code."""
    s = 0.02
    rc = main(["sim", "--config", str(REPO / "config" / "dmr_circle.yaml"), "--set",
               f"plant.noise_std=[{s},0.0]", "--duration", "6", "--out", str(tmp_path),
               "--no-plots", "--quiet"])
    assert rc == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["rms_v"] ** 2 - m["rms_v_true"] ** 2 == pytest.approx(s * s, rel=0.08)
    # the w channel has no noise: measured and true are the same samples
    assert m["rms_omega_true"] == pytest.approx(m["rms_omega"], rel=1e-12)
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("what it shows")]
    assert f"tracks v to {m['rms_v_true']:.2g} m/s" in line[0] and "true motion" in line[0]


def test_sim_and_the_fast_path_give_the_same_true_error_with_encoders(tmp_path):
    """The robot preset's 4096-count encoders: the measured rates step by whole counts, the
    true ones do not (so the two differ), and the step-by-step sim and the compiled loop of
    the sweep keep the truth alike."""
    rc = main(["sim", "--config", str(REPO / "config" / "dmr_robot.yaml"), "--duration", "4",
               "--out", str(tmp_path), "--no-plots", "--quiet"])
    assert rc == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    rec = run_one({"values": params.load(REPO / "config" / "dmr_robot.yaml",
                                         {"sim.duration": 4.0}), "key": "k"})
    assert rec["status"] == "ok"
    for key in ("rms_v_true", "rms_omega_true", "rms_v_true_steady", "max_abs_v_err_true"):
        assert rec["metrics"][key] == pytest.approx(m[key], rel=1e-9), key
    # one count per period at r = 0.08 m is 2 pi r / (4096 h) = 0.049 m/s of wheel speed:
    # after the ramp the measured error is mostly that ripple, the true one is not
    assert m["rms_omega_steady"] > 3 * m["rms_omega_true_steady"]
    assert m["rms_v_steady"] > 3 * m["rms_v_true_steady"]
    assert np.isfinite(m["rms_v_true"]) and m["rms_v_true"] < m["rms_v"]
