"""The compiled whole-run path (core/simulation/fast.py) against step-by-step ``simulate`` runs.

Both run the same kernels, so every controller (DVSC, ARNNEDVSC, the PI; the paper preset and
the robot preset with its loop and encoders) on every DMR scenario must agree to 1e-12: the
trace, the true output and the final states the objects are left in. The scenarios' events
are moved into the short runs so that each one happens.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.simulation.fast import simulate_fast, supports
from arnnedvsc_ros.core.simulation.scenarios import DMR_SCENARIOS
from arnnedvsc_ros.core.simulation.simulate import simulate
from arnnedvsc_ros.sweep.execute import run_one

STEPS = 240  # 0.6 s
EVENTS = {"scenario.floor_time": 0.25, "scenario.payload_time": 0.25,
          "scenario.disturbance_start": 0.1, "scenario.disturbance_length": 0.2,
          "reference.ramp_time": 0.2, "scenario.mass_scale": 1.5, "scenario.inertia_scale": 1.5,
          "scenario.friction_scale": 2.0, "scenario.resistance_scale": 1.3,
          "scenario.wheel_radius_scale": 1.02, "scenario.inductance_scale": 0.8}
FIELDS = ("y", "yd", "u", "u_eq", "u_sw", "s", "s_norm", "xi", "sigma", "w_norms", "pose",
          "pose_d", "y_true")


def _build(config: str, controller: str, scenario: str):
    values = params.load(f"config/{config}", {**EVENTS, "controller.type": controller,
                                              "plant.scenario": scenario, "seed": 3})
    return (values, factory.build_controller(values), factory.build_plant(values),
            factory.build_reference(values))


def _states(ctrl, plant) -> list[np.ndarray]:
    law = getattr(ctrl, "law", ctrl)
    out = [np.asarray(plant.pose), np.asarray(plant.state)]
    rnn = getattr(law, "rnn", None)
    if rnn is not None:
        out += [rnn.W1, rnn.W2, rnn.W3, rnn.W4, rnn.phi_prev]
    return out


@pytest.mark.parametrize("scenario", DMR_SCENARIOS)
@pytest.mark.parametrize("controller", ["arnnedvsc", "dvsc", "pi"])
@pytest.mark.parametrize("config", ["dmr_robot.yaml", "dmr_circle.yaml"])
def test_fast_run_equals_the_step_by_step_run(config, controller, scenario):
    values, c1, p1, r1 = _build(config, controller, scenario)
    _, c2, p2, r2 = _build(config, controller, scenario)
    assert supports(c2, p2)
    h = values["sample_time"]
    a = simulate(c1, p1, r1, STEPS, h)
    b = simulate_fast(c2, p2, r2, STEPS, h)
    for name in FIELDS:
        if name == "y_true" and a.y_true is None:  # Y is the truth (no noise, no encoders)
            assert b.y_true is None
            continue
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-12,
                                   err_msg=name)
    for name in ("learning", "saturated"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    if hasattr(p1, "true_y"):
        np.testing.assert_allclose(p2.true_y, p1.true_y, rtol=0, atol=1e-12)
    for x, y in zip(_states(c2, p2), _states(c1, p1), strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    # the run did something: the robot moved and the command was not constant
    assert np.ptp(a.u[:, 0]) > 0.1 and np.max(np.abs(a.y[:, 0])) > 1e-3


def test_scenario_events_happen_inside_the_short_runs():
    """The runs above cover what makes each scenario different (else they prove little)."""
    _, ctrl, plant, ref = _build("dmr_circle.yaml", "arnnedvsc", "slip")
    tr = simulate_fast(ctrl, plant, ref, STEPS, 0.0025)
    # a slipping wheel's encoder odometry is not the body's velocity
    assert np.max(np.abs(tr.y - np.asarray(plant.true_y)[:STEPS])) > 1e-3
    _, ctrl, plant, ref = _build("dmr_circle.yaml", "pi", "payload")
    simulate_fast(ctrl, plant, ref, STEPS, 0.0025)
    assert plant.params.mass == pytest.approx(30.0)  # 20 kg + the 10 kg payload
    _, ctrl, plant, ref = _build("dmr_circle.yaml", "dvsc", "floor_change")
    simulate_fast(ctrl, plant, ref, STEPS, 0.0025)
    assert plant.params.force_coulomb[0] == pytest.approx(2.0 * 4.53)


def test_sweep_records_are_the_same_on_both_paths():
    values = params.load("config/dmr_robot.yaml", {**EVENTS, "sim.duration": 0.5,
                                                   "plant.scenario": "noise"})
    task = {"key": "k", "scenario": "noise", "controller": "arnnedvsc", "set": "",
            "seed": 0, "values": values}
    fast, slow = run_one(task), run_one({**task, "fast": False})
    assert fast["status"] == slow["status"] == "ok"
    assert fast["metrics"].keys() == slow["metrics"].keys()
    for k, v in slow["metrics"].items():
        assert fast["metrics"][k] == pytest.approx(v, rel=1e-12, abs=1e-12, nan_ok=True), k


def test_a_singular_law_is_an_error_record_on_the_fast_path():
    values = params.load("config/dmr_circle.yaml", {"sim.duration": 0.1})
    task = {"key": "k", "scenario": "nominal", "controller": "dvsc", "set": "", "seed": 0,
            "values": {**values, "surface.t1": [0.0, 1.0]}}
    rec = run_one(task)
    assert rec["status"] == "error" and "singular" in rec["error"]


def test_the_same_source_runs_as_plain_python_with_numba_disabled():
    """NUMBA_DISABLE_JIT=1 runs the kernels as the Python they are written in: same numbers."""
    code = ("import json; from arnnedvsc_ros import factory, params;"
            "from arnnedvsc_ros.core.simulation.fast import simulate_fast;"
            "v = params.load('config/dmr_robot.yaml', {'reference.ramp_time': 0.1});"
            "c, p, r = factory.build_controller(v), factory.build_plant(v), "
            "factory.build_reference(v);"
            "print(json.dumps(simulate_fast(c, p, r, 60, 0.0025).u.tolist()))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, env={**os.environ, "NUMBA_DISABLE_JIT": "1"}).stdout
    u_py = np.array(json.loads(out))
    values = params.load("config/dmr_robot.yaml", {"reference.ramp_time": 0.1})
    c, p, r = (factory.build_controller(values), factory.build_plant(values),
               factory.build_reference(values))
    u = simulate_fast(c, p, r, 60, 0.0025).u
    np.testing.assert_allclose(u, u_py, rtol=0, atol=1e-12)
    assert np.ptp(u) > 0.1


def test_the_kernel_cache_fingerprint_covers_every_kernel_file():
    """numba does not invalidate a cached caller when a kernel it calls changes in another
    file; jit.py's cache directory is keyed by a hash of every kernel source, so the list
    must name every file that compiles one."""
    from arnnedvsc_ros.core import jit

    core = Path(jit.__file__).resolve().parent
    using = sorted(str(p.relative_to(core)) for p in core.rglob("*.py")
                   if "jit import njit" in p.read_text() or p.name == "jit.py")
    assert sorted(jit.KERNEL_SOURCES) == using
    assert jit.fingerprint() in str(jit.cache_dir())
