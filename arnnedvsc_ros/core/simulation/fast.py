"""The closed loop of :func:`~arnnedvsc_ros.core.simulation.simulate.simulate`, compiled: a whole
run of
plant + controller in one kernel call, for the sweep and the tuner.

It calls the very step kernels the objects' ``step`` methods call (the law, the robot loop
or the PI; the DMR under its scenario), on the objects' own arrays, so a run here and a run
of ``simulate`` step by step are the same computation (test/test_fast.py checks them against
each other to 1e-12). What stays in Python is what runs once per run: the reference tables
and the noise and loss streams, drawn ahead from the plants' own generators in the order the
step-by-step run would draw them.

Supported (:func:`supports`): the DMR plants (plain or under a scenario) with DVSC/ARNNEDVSC
on a compiled model, the robot loop around one, or the PI.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law import control_out as co
from arnnedvsc_ros.core.law import law_kernel as lk
from arnnedvsc_ros.core.law.dvsc import DVSC, SingularInputGainError
from arnnedvsc_ros.core.loops.baseline import PIController, PIGains
from arnnedvsc_ros.core.loops.pi_kernel import PiParams, PiState, pi_state, pi_step
from arnnedvsc_ros.core.loops.robot_loop import RobotLoop
from arnnedvsc_ros.core.loops.robot_loop_kernel import robot_step
from arnnedvsc_ros.core.plants import dmr_kernel as dk
from arnnedvsc_ros.core.plants import scenario_kernel as sk
from arnnedvsc_ros.core.plants.dmr import DMRPlant
from arnnedvsc_ros.core.references.reference import Reference
from arnnedvsc_ros.core.simulation.scenario_plants import ScenarioDMRPlant
from arnnedvsc_ros.core.simulation.simulate import (
    Divergence,
    Trace,
    measures_truth,
    nan_after,
    output_divergence,
    reference_tables,
)

LAW, ROBOT, PI = 0, 1, 2
# closed_loop's status beside the law's (0, lk.SINGULAR): the run stopped as diverged
LAW_DIVERGED, PLANT_DIVERGED = 2, 3


@njit
def closed_loop(kind: int, law: lk.Law, robot: tuple, pp: PiParams, z: PiState, plant: tuple,
                noise: np.ndarray, loss: np.ndarray, delay: int, yd_table: np.ndarray,
                offs: int, y0: np.ndarray, ys: np.ndarray, outs: co.ControlOut,
                true_y: np.ndarray, pose: np.ndarray, bounds: np.ndarray) -> tuple[int, int]:
    """``simulate``'s loop over ``ys.shape[0]`` steps; returns (status, step): (0, steps);
    the law's status (SINGULAR) and the step it stopped at; or LAW_DIVERGED / PLANT_DIVERGED
    and the step whose output / whose period's plant state was unsound (``simulate``'s
    checks: ``co.out_finite`` of the output, ``dk.runaway_of`` with ``bounds``)."""
    cp, rs, lq, rscr, ob = robot
    sp, ss, st, c0, c1, fifo = plant
    steps = ys.shape[0]
    out = co.control_out_like(outs)
    pending = np.zeros((delay, 2))  # a command computed at k acts from k + delay
    y = y0.copy()
    y_new = np.empty(2)
    true_y[0, 0], true_y[0, 1] = st[dk.V], st[dk.W]
    for k in range(steps):
        pose[k, 0], pose[k, 1], pose[k, 2] = st[dk.X], st[dk.Y], st[dk.TH]
        yd = yd_table[k:k + offs + 1]
        status = 0
        if kind == LAW:
            status = lk.law_step(law, y, yd, out)
        elif kind == ROBOT:
            rscr.y_true[0], rscr.y_true[1] = true_y[k, 0], true_y[k, 1]
            status = robot_step(cp, rs, lq, rscr, ob, y, yd, out, law)
        else:
            pi_step(pp, z, y, yd, out)
        if status != 0:
            return status, k
        ys[k] = y
        co.store_out(out, outs, k)
        if not co.out_finite(out):
            return LAW_DIVERGED, k
        u0, u1 = out.u[0, 0], out.u[0, 1]
        if delay > 0:
            a0, a1 = pending[0, 0], pending[0, 1]
            for j in range(delay - 1):
                pending[j] = pending[j + 1]
            pending[delay - 1, 0], pending[delay - 1, 1] = u0, u1
            u0, u1 = a0, a1
        sk.scenario_step(sp, ss, st, c0, c1, fifo, u0, u1, loss[k], noise[k, 0], noise[k, 1],
                         y_new, true_y[k + 1])
        if dk.runaway_of(st, bounds) != 0:
            return PLANT_DIVERGED, k
        y[0], y[1] = y_new[0], y_new[1]
    return 0, steps


def _law_of(ctrl) -> DVSC | None:
    law = ctrl.law if isinstance(ctrl, RobotLoop) else ctrl
    return law if isinstance(law, DVSC) and law.n == 2 and law.model_compiled else None


def supports(controller, plant) -> bool:
    """Whether :func:`simulate_fast` runs this pair (else use ``simulate``)."""
    if not isinstance(plant, DMRPlant | ScenarioDMRPlant):
        return False
    return isinstance(controller, PIController) or _law_of(controller) is not None


def _plain_plant_args(plant: DMRPlant) -> tuple:
    """A plain DMRPlant as the kernel's ``nominal`` scenario: the same period, no switch."""
    p = plant.params
    sp = sk.ScenarioParams(
        kind=sk.NOMINAL, k_floor=0.0, k_payload=0.0, k_dist=0.0, n_dist=0.0, dist_f=0.0,
        dist_t=0.0, traction=0.0, split=1, inner_sub=int(plant.substeps), counts_n=0.0,
        noise_std=np.array(plant.noise_std, float), loss=0.0, h=float(plant.h),
        r=float(p.wheel_radius), sep=float(p.wheel_separation), kl=0.0, kr=0.0,
        res=np.zeros(2), emf=np.zeros(2), r_m=float(p.wheel_radius),
        sep_m=float(p.wheel_separation))
    ss = sk.scenario_state()
    ss.extra[:] = plant.disturbance
    return (sp, ss, plant._st, plant._c, plant._c, np.zeros((0, 3)))


def simulate_fast(controller, plant, reference: Reference, steps: int, h: float,
                  progress: Callable | None = None) -> Trace:
    """:func:`~arnnedvsc_ros.core.simulation.simulate.simulate` as one compiled call (same
    arguments,
    same Trace, same final object states); raises SingularInputGainError as the step would."""
    if not supports(controller, plant):
        raise ValueError("simulate_fast: unsupported controller/plant (use simulate)")
    offs = controller.sample_offsets()
    yd_table, pose_d = reference_tables(reference, steps, offs, h)
    delay = int(getattr(controller, "compute_delay", 0))
    start = time.perf_counter()
    y0 = np.asarray(plant.reset(), float)
    sv, sw = plant.noise_std
    noise = plant.noise_ahead(steps) if (sv != 0.0 or sw != 0.0) else np.zeros((steps, 2))
    if isinstance(plant, ScenarioDMRPlant):
        pargs, loss = plant.kernel_args(), plant.loss_ahead(steps)
    else:
        pargs, loss = _plain_plant_args(plant), np.zeros(steps)
    law = _law_of(controller)
    dummy_robot = RobotLoop.dummy_records()
    if isinstance(controller, PIController):
        kind, largs, rargs = PI, DVSC.dummy_law(), dummy_robot
        pp, z = controller.pi_params, controller.z
    else:
        kind = ROBOT if isinstance(controller, RobotLoop) else LAW
        largs = law.law()
        rargs = controller.records() if kind == ROBOT else dummy_robot
        pp, z = PIController(PIGains(0.0, 0.0)).pi_params, pi_state()
    ys, outs = np.zeros((steps, 2)), co.control_out(steps, 2)
    true_y, pose = np.zeros((steps + 1, 2)), np.full((steps, 3), math.nan)
    status, k_end = closed_loop(kind, largs, rargs, pp, z, pargs, noise, loss, delay,
                                yd_table, offs, y0, ys, outs, true_y, pose, plant.bounds)
    wall = time.perf_counter() - start
    divergence, true_rows = None, k_end + 1
    if status in (LAW_DIVERGED, PLANT_DIVERGED):
        stepped = 1 if status == PLANT_DIVERGED else 0  # the plant stepped the period k_end
        what = output_divergence(outs, k_end) if not stepped else plant.divergence()
        divergence = Divergence(k_end, (k_end + stepped) * h, what)
        true_rows = k_end + 1 + stepped
        k_end += 1  # that step was computed
    y_true = None if measures_truth(plant) else true_y[:steps].copy()
    if divergence is not None:
        nan_after(k_end, ys, *outs, *(a for a in (y_true,) if a is not None))
    if isinstance(plant, ScenarioDMRPlant):
        plant.true_y = [tuple(r) for r in true_y[:true_rows].tolist()]
    counter = law if law is not None else controller
    counter.k += k_end
    if status == lk.SINGULAR:
        raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular "
                                     "for every X")
    arnn = law is not None and law.law_params.arnn
    return Trace(t=np.arange(steps) * h, y=ys, yd=yd_table[:steps].copy(), u=outs.u,
                 u_eq=outs.u_eq, u_sw=outs.u_sw, s=outs.s, s_norm=outs.s_norm, xi=outs.xi,
                 sigma=outs.sigma, learning=outs.learning == 1.0,
                 w_norms=outs.w_norms if arnn else np.zeros((steps, 4)),
                 saturated=outs.saturated == 1.0, pose=pose, pose_d=pose_d,
                 wall_s=wall, divergence=divergence, y_true=y_true)
