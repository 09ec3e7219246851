"""The PI baseline: tracks the circle, its anti-windup works, its stated gains are the
tuning's, and it is selectable wherever the other controllers are."""

from __future__ import annotations

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.loops.baseline import (
    PIController,
    PIGains,
    closed_loop_poles,
    tune,
    wheel_mapping,
)
from arnnedvsc_ros.core.plants.dmr import DMRPlant
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.simulation.simulate import simulate


def _values(**over):
    return params.load(None, {"controller.type": "pi", **over})


def test_pi_tracks_the_circle_on_the_nominal_plant():
    v = _values(**{"sim.duration": 6.0})
    tr = simulate(factory.build_controller(v), factory.build_plant(v),
                  factory.build_reference(v), factory.steps_of(v), v["sample_time"])
    e = tr.yd - tr.y
    late = tr.t >= 4.5  # ramp 3 s, then the integrator settles (slowest pole 3.8 1/s)
    assert np.max(np.abs(e[late, 0])) < 2e-3
    assert np.max(np.abs(e[late, 1])) < 5e-3
    assert np.max(np.abs(e[:, 0])) < 0.1 and np.max(np.abs(e[:, 1])) < 0.5  # bounded start
    assert np.max(np.abs(tr.u)) <= 24.0


def test_wheel_mapping_is_the_papers_convention():
    W = wheel_mapping(0.08, 0.25)
    np.testing.assert_allclose(W @ [1.0, 0.0], [12.5, 12.5])
    # left = (v + L w/2)/r is the outer wheel of a positive turn
    np.testing.assert_allclose(W @ [0.0, 1.0], [0.125 / 0.08, -0.125 / 0.08])
    plant = DMRPlant(DMRParams())
    plant.set_state([1.0, 0.5, 0.0, 0.0])
    np.testing.assert_allclose(W @ [1.0, 0.5], [plant.wheel_rate_l, plant.wheel_rate_r])


def test_feedforward_is_the_back_emf_and_u_is_pi_part():
    p = DMRParams()
    c = PIController(PIGains(kp=0.0, ki=0.0), p)
    yd = np.array([[1.0, 0.2], [1.0, 0.2]])
    out = c.step(np.array([1.0, 0.2]), yd)
    phi = wheel_mapping(p.wheel_radius, p.wheel_separation) @ [1.0, 0.2]
    np.testing.assert_allclose(out.u, 0.03 * 30.0 * phi)
    np.testing.assert_allclose(out.u_sw, 0.0)
    assert out.xi == 0.0 and out.s_norm == 0.0


def test_stated_gains_are_stable_and_come_from_the_tuning():
    p = DMRParams()
    s = closed_loop_poles(p, 0.0025, 0.1, 3.0)
    assert np.all(s.real < -3.5)
    assert np.min(-s.real / np.abs(s)) >= 0.34
    # the default grid's first kp values (the optimum lies there), the default ki grid
    kp, ki, rate = tune(p, 0.0025, kp_grid=np.linspace(0.05, 3.0, 60)[:6])
    assert kp == pytest.approx(0.1) and 2.0 < ki < 4.5 and rate > 3.5


def _windup_run(anti_windup: str, steps: int = 1600):
    """Stall the robot (huge friction) for 1 s at a 12 V limit, then release it."""
    v = _values(**{"pi.anti_windup": anti_windup, "controller.voltage_limit": 12.0,
                   "reference.ramp_time": 0.0, "reference.radius": 1.0,
                   "reference.omega": 0.5})
    ctrl = factory.build_controller(v)
    plant = factory.build_plant(v)
    ref = factory.build_reference(v)
    stuck = DMRParams(force_coulomb=(400.0, -400.0), force_stribeck=(0.0, 0.0),
                      torque_coulomb=(400.0, -400.0), torque_stribeck=(0.0, 0.0))
    plant.set_params(stuck)
    y = plant.reset()
    zs, errs = [], []
    for k in range(steps):
        if k == 400:
            plant.set_params(DMRParams())
        yd = np.array([ref.output(k * 0.0025), ref.output((k + 1) * 0.0025)])
        out = ctrl.step(y, yd)
        y = plant.step(out.u)
        zs.append(np.abs(ctrl.z.integrator).max())
        errs.append(np.abs(yd[0] - y))
    return np.array(zs), np.array(errs)


def test_anti_windup_bounds_the_integrator_and_recovers_faster():
    z_bc, e_bc = _windup_run("back_calculation")
    z_ci, e_ci = _windup_run("conditional")
    z_no, e_no = _windup_run("none")
    # stalled for 1 s: the plain integrator winds up far beyond the 12 V limit
    assert z_no[399] > 20.0
    assert z_bc[399] < 10.0 and z_ci[399] < 10.0
    # after release: the plain PI overshoots long (it must unwind), the others recover
    late = slice(800, None)  # 1 s after the release
    for e in (e_bc, e_ci):
        assert e_no[late, 0].mean() > 5.0 * e[late, 0].mean()
        assert e_no[late, 1].mean() > 2.5 * e[late, 1].mean()
        assert e[400:800].mean() < e_no[400:800].mean()


def test_gains_replace_live_and_factory_selects_pi():
    v = _values()
    c = factory.build_controller(v)
    assert isinstance(c, PIController) and c.sample_offsets() == 1
    g = factory.gains(v)
    assert isinstance(g, PIGains) and g.u_max == 24.0
    c.gains = PIGains(kp=0.0, ki=0.0, feedforward="none")
    out = c.step(np.zeros(2), np.ones((2, 2)))
    np.testing.assert_allclose(out.u, 0.0)
    # the controller node assigns law.model on a dmr.* change: the PI takes the constants
    v2 = params.load(None, {"controller.type": "pi", "dmr.wheel_radius": 0.1})
    c.model = factory.build_nominal(v2)
    assert c.params.wheel_radius == 0.1
    # arnnedvsc/dvsc still get the surface gains
    assert not isinstance(factory.gains(params.load(None, {})), PIGains)


def test_sim_command_accepts_pi(tmp_path):
    from arnnedvsc_ros.cli import main

    rc = main(["sim", "--config", str(factory.__file__).replace("arnnedvsc_ros/factory.py",
                                                               "config/dmr_circle_pi.yaml"),
               "--controller", "pi", "--duration", "1.0", "--out", str(tmp_path),
               "--no-plots", "--quiet"])
    assert rc == 0 and (tmp_path / "metrics.json").exists()


def test_the_pi_with_the_robot_loops_is_the_bare_pi_on_their_signals():
    """The fair baseline: a PI with the pose loop and the estimator gives, sample by sample,
    what the bare PI gives on the estimate (a first-order low-pass written out here) and on
    the reference rates plus Kanayama's correction (odometry and the law written out here),
    so it is those loops and nothing else."""
    import math

    from arnnedvsc_ros.core.loops.pose_loop import KanayamaGains

    h, tau, (kx, ky, kth) = 0.0025, 0.015, (7.0, 1.5, 1.1)
    p = DMRParams()
    looped = PIController(PIGains(u_max=24.0), p, h, pose=KanayamaGains(kx, ky, kth),
                          estimator_time_constant=tau)
    bare = PIController(PIGains(u_max=24.0), p, h)
    rng = np.random.default_rng(4)
    a = 1.0 - math.exp(-h / tau)
    yf = None
    x = y_ = th = xd = yd_ = thd = 0.0
    prev = None
    for k in range(300):
        y = np.array([0.8, 0.3]) * min(1.0, k / 100) + 0.02 * rng.standard_normal(2)
        yd = np.array([[1.0, 0.25], [1.0, 0.25]]) * min(1.0, k / 80)
        # odometry of the period [k-1, k] that just ended: its measured rate is y(k) (an
        # encoder's rate is the period's mean), the reference's the trapezoid
        if prev is not None:
            for (v, w), which in ((y, "x"), (0.5 * (prev + yd[0]), "d")):
                if which == "x":
                    mid = th + 0.5 * w * h
                    x, y_, th = x + v * h * math.cos(mid), y_ + v * h * math.sin(mid), th + w * h
                else:
                    mid = thd + 0.5 * w * h
                    xd, yd_, thd = (xd + v * h * math.cos(mid), yd_ + v * h * math.sin(mid),
                                    thd + w * h)
        prev = yd[0].copy()
        ex = math.cos(th) * (xd - x) + math.sin(th) * (yd_ - y_)
        ey = -math.sin(th) * (xd - x) + math.cos(th) * (yd_ - y_)
        eth = math.remainder(thd - th, 2 * math.pi)
        corr = np.array([yd[0, 0] * math.cos(eth) + kx * ex - yd[0, 0],
                         yd[0, 1] + yd[0, 0] * (ky * ey + kth * math.sin(eth)) - yd[0, 1]])
        yf = y.copy() if yf is None else yf + a * (y - yf)
        got = looped.step(y, yd).u
        want = bare.step(yf, yd + corr).u
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9, err_msg=f"k = {k}")
    assert abs(ex) + abs(ey) > 1e-3  # the pose loop had an error to correct


def test_dmr_circle_pi_runs_the_pi_and_the_robot_preset_gives_it_its_loops(tmp_path):
    import json

    from arnnedvsc_ros.cli import main

    cfg = factory.__file__.replace("arnnedvsc_ros/factory.py", "config/")
    assert params.load(cfg + "dmr_circle_pi.yaml")["controller.type"] == "pi"
    rc = main(["sim", "--config", cfg + "dmr_circle_pi.yaml", "--duration", "0.5", "--out",
               str(tmp_path), "--no-plots", "--quiet"])
    assert rc == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["controller"] == "pi"
    c = factory.build_controller(params.load(cfg + "dmr_robot.yaml", {"controller.type": "pi"}))
    assert isinstance(c, PIController) and c.pi_params.pose and c.pi_params.a_e < 1.0
    bare = factory.build_controller(params.load(cfg + "dmr_circle.yaml",
                                                {"controller.type": "pi"}))
    assert not bare.pi_params.pose and bare.pi_params.a_e == 1.0  # the paper presets: the bare PI
