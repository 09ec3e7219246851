"""The model-based velocity observer (core/loops/velocity_observer.py) and the robot loop's
robot.velocity_estimator / robot.learning_source.

Each check rests on something outside the code under test: scipy's pole placement and the
error matrix's eigenvalues, the nominal model's own recursion, a quantised position and its
exact rate, and the closed loop's true motion.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import place_poles

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.loops.velocity_observer import (
    correct,
    observe,
    observer_gains,
    observer_state,
)
from arnnedvsc_ros.core.simulation.fast import simulate_fast

ROBOT = Path(__file__).resolve().parents[1] / "config" / "dmr_robot.yaml"
H = 0.0025
A = np.array([[1.0, H], [0.0, 1.0]])
C = np.array([[1.0, 0.0]])


def _gain_vector(tau: float) -> np.ndarray:
    l1, l2 = observer_gains(H, tau)
    return np.array([[l1], [l2 / H]])


@pytest.mark.parametrize("tau", [0.005, 0.01, 0.04])
def test_gains_place_a_double_pole_at_exp_minus_h_over_tau(tau):
    """Both eigenvalues of the error matrix (I - K C) A are exp(-h / tau)."""
    err = (np.eye(2) - _gain_vector(tau) @ C) @ A
    lam = math.exp(-H / tau)
    # a double root moves by sqrt(rounding): 1e-6 is far below a wrong gain's shift
    assert np.allclose(np.linalg.eigvals(err), lam, atol=1e-6)


@pytest.mark.parametrize("tau", [0.005, 0.01, 0.04])
def test_gains_match_scipy_pole_placement(tau):
    """scipy places the observer's poles (the dual problem, A^T and (C A)^T) a hair apart
    around exp(-h / tau) (it cannot place one pole twice with one input): its gain is
    the closed form's to the placement's own spread."""
    lam = math.exp(-H / tau)
    eps = 1e-5
    res = place_poles(A.T, (C @ A).T, [lam * (1 - eps), lam * (1 + eps)])
    k = res.gain_matrix.T
    assert np.allclose(k, _gain_vector(tau), rtol=1e-3, atol=0.0)


def test_converges_to_a_constant_acceleration_the_model_predicts():
    """Noiseless counts of a constant acceleration a, the prediction v^ + a h (what a model
    that knows the acceleration gives), the observer started 0.3 m/s off: its estimate
    converges to the period's mean rate, the encoder rate's own meaning."""
    os = observer_state(3, 1)
    os.has[0] = 1.0
    a, v0, tau = 0.8, 0.2, 0.01
    l1, l2 = observer_gains(H, tau)
    os.v[:] = v0 + 0.3
    errors = []
    for k in range(1, 400):
        mean_rate = v0 + a * (k - 0.5) * H  # (x(kh) - x((k-1)h)) / h of x = v0 t + a t^2/2
        correct(os, H, l1, l2, np.full(2, mean_rate), os.v + a * H)
        errors.append(abs(os.v[0] - mean_rate))
    # a double pole at 0.78 decays as k 0.78^k: 1e-8 of the start by k = 100
    assert errors[99] <= 0.3 * 1e-8
    assert errors[-1] <= 1e-12


def test_follows_the_nominal_model_without_lag():
    """Rates the nominal model itself makes from a voltage sequence (its own recursion through
    DMRNominal.evaluate, U(k-2) acting on Y(k)): the observer, started at rest, tracks them to
    rounding, so its model step reads the voltages at the right delay."""
    values = params.load(ROBOT, {"plant.encoder_counts": 0})
    loop = factory.build_controller(values)
    nominal, model = loop.law.model, loop.law.law().model
    ny, nu = nominal.ny, nominal.nu
    rng = np.random.default_rng(3)
    u = np.repeat(rng.uniform(-6.0, 12.0, (40, 2)), 25, axis=0)  # steps of 62.5 ms
    n = u.shape[0]

    def at(seq, k):
        return seq[k] if k >= 0 else np.zeros(2)

    ys: list[np.ndarray] = []
    os = observer_state(ny, nu)
    l1, l2 = observer_gains(H, 0.01)
    worst = 0.0
    for k in range(n):
        yp = np.array([at(ys, k - 1 - j) for j in range(ny)])
        up = np.array([at(u, k - 3 - j) for j in range(nu)])
        f1, f2 = nominal.evaluate(yp, up)
        y = f1 + f2 @ at(u, k - 2)
        observe(os, model, H, l1, l2, y, at(u, k - 2))
        worst = max(worst, float(np.max(np.abs(os.v - y))))
        ys.append(y)
    speed = float(np.max(np.abs(np.array(ys))))
    assert speed > 0.1  # the voltages moved the model
    assert worst <= 1e-9 * speed


def _quantised_run(v0: float, acc: float, tau_o: float, tau_e: float, n: int = 8000
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The observer's (a constant-rate prediction, no model) and the low-pass's errors on the
    rates of a 4096-count encoder (the paper's wheel, r = 0.08 m) against the true mean rate
    of each period, second half of the run."""
    q = 2.0 * math.pi / 4096 * 0.08
    t = np.arange(n + 1) * H
    pos = v0 * t + 0.5 * acc * t * t + 0.3 * q
    y = np.diff(np.floor(pos / q) * q) / H
    truth = np.diff(pos) / H
    os = observer_state(3, 1)
    os.has[0], os.v[:] = 1.0, y[0]
    l1, l2 = observer_gains(H, tau_o)
    a_e = 1.0 - math.exp(-H / tau_e)
    lp = y[0]
    eo, el = np.zeros(n), np.zeros(n)
    for k in range(n):
        correct(os, H, l1, l2, np.full(2, y[k]), os.v.copy())
        lp += a_e * (y[k] - lp)
        eo[k], el[k] = os.v[0] - truth[k], lp - truth[k]
    return eo[n // 2:], el[n // 2:]


def test_quantised_counts_less_noise_than_the_lowpass_at_no_more_lag():
    """On 4096-count rates, the observer at 7.5 ms lags a 0.5 m/s^2 ramp no more than the
    preset's 14.9 ms low-pass does, and its error on a constant rate (the quantisation) has a
    smaller spread: the count position's error does not accumulate, the count difference's
    is a count's worth of rate every sample."""
    tau_e, tau_o = 0.0148585, 0.0075
    ro, rl = _quantised_run(0.0, 0.5, tau_o, tau_e)
    assert abs(ro.mean()) <= abs(rl.mean())
    no, nl = _quantised_run(0.1234, 0.0, tau_o, tau_e)
    assert no.std() < 0.75 * nl.std()


# --- the closed loop -------------------------------------------------------------------------

def _run(over: dict) -> tuple:
    values = params.load(ROBOT, {"sim.duration": 1.5, **over})
    ctrl, plant = factory.build_controller(values), factory.build_plant(values)
    steps = factory.steps_of(values)
    tr = simulate_fast(ctrl, plant, factory.build_reference(values), steps,
                       values["sample_time"])
    return tr, ctrl


def test_learning_source_and_estimator_are_honoured():
    """Exact rates: learning from the truth is learning from the measurement (the same run).
    With the encoders it is not, and the observer's estimate is what the loop used (its Yf)."""
    exact = {"plant.encoder_counts": 0}
    a, _ = _run(exact)
    b, _ = _run({**exact, "robot.learning_source": "truth"})
    assert np.array_equal(a.u, b.u)
    c, _ = _run({})
    d, _ = _run({"robot.learning_source": "truth"})
    assert not np.allclose(c.u, d.u)
    _, loop = _run({"robot.velocity_estimator": "observer"})
    assert np.array_equal(loop.estimate, loop.observer_state.v)
    _, lp = _run({})
    assert not np.array_equal(lp.estimate, lp.observer_state.v)  # not run: still zero


def test_a_node_refuses_learning_from_the_truth():
    from arnnedvsc_ros.nodes.ros_params import require_dmr

    values = params.load(ROBOT, {"robot.learning_source": "truth"})
    with pytest.raises(params.ParameterError, match=r"robot\.learning_source"):
        require_dmr(values, "controller")
