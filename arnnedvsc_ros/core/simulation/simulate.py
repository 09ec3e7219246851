"""The closed loop without ROS: plant + reference + controller, step by step.

This is the reference run the ROS lock-step mode must reproduce: at sample k the
controller sees the measured Y(k) and Y_d(k..k+p+1), its command is applied by the plant
over the next period, and the plant returns Y(k+1).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from arnnedvsc_ros.core.law import control_out as co
from arnnedvsc_ros.core.plants.base import Plant
from arnnedvsc_ros.core.references.reference import Reference


class Divergence(NamedTuple):
    """Where a run was stopped because it diverged (``Trace.divergence``).

    ``step`` is the last row of the trace that was computed (rows after it are NaN), ``t`` the
    time of the state found unsound [s] (``step h`` for the law's output, ``(step + 1) h``
    for the plant's state after that period), ``what`` says which value and why, e.g.
    ``plant state v = 3.1e+15 beyond its runaway bound 2.1e+03`` or ``controller output
    u_eq[1] is not finite (nan)``. The summary line is ``diverged at t = {t} s: {what}``.
    """

    step: int
    t: float
    what: str


def output_divergence(out: co.ControlOut | np.ndarray, row: int = 0) -> str | None:
    """What is unsound in a controller's published values (row ``row`` of its record, or
    its command ``u`` alone), or None."""
    fields = [("u", out)] if isinstance(out, np.ndarray) else \
        [(name, values[row]) for name, values in zip(out._fields, out, strict=True)]
    bad = co.first_nonfinite_name(fields)
    if bad is None:
        return None
    return f"controller output {bad[0]} is not finite ({bad[1]})"


@dataclass
class Trace:
    """Per-step arrays of one run (index k = 0..steps-1 is sample time k h)."""

    t: np.ndarray
    y: np.ndarray         # (steps, n) measured output Y(k)
    yd: np.ndarray        # (steps, n) Y_d(k)
    u: np.ndarray         # (steps, n) command computed at k
    u_eq: np.ndarray
    u_sw: np.ndarray
    s: np.ndarray         # (steps, n) S(k)
    s_norm: np.ndarray    # ||S(k'-d)||
    xi: np.ndarray
    sigma: np.ndarray
    learning: np.ndarray  # bool
    w_norms: np.ndarray   # (steps, 4)
    saturated: np.ndarray  # bool
    pose: np.ndarray      # (steps, 3) true pose at k (NaN for NARMA plants)
    pose_d: np.ndarray    # (steps, 3) desired pose at k
    wall_s: float = 0.0
    # None, or where the run was stopped as diverged (the rows after divergence.step are NaN)
    divergence: Divergence | None = None
    # the robot's true motion (no noise, no encoders: the plant's ``true_y`` or a noisy plain
    # DMR's own rates; None where Y is the truth, ``measures_truth``), and the controller's
    # own estimate of Y where it has one (the robot loop's Yf)
    y_true: np.ndarray | None = None
    y_est: np.ndarray | None = None


class Controller(Protocol):
    """What ``simulate`` needs of a controller (DVSC, ARNNEDVSC, baselines); an optional
    ``compute_delay`` attribute (samples) delays the application of each command."""

    def sample_offsets(self) -> int: ...

    def step(self, y: np.ndarray, yd: np.ndarray): ...


def reference_tables(reference: Reference, steps: int, offs: int, h: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Y_d(k h) for k = 0..steps+offs and the desired pose for k < steps (one compiled call
    for a path reference)."""
    table = getattr(reference, "table", None)
    if table is not None:
        tab = table(steps + offs + 1, h)
        return np.ascontiguousarray(tab[:, :2]), tab[:steps, 2:5].copy()
    yd = np.array([reference.output(k * h) for k in range(steps + offs + 1)], float)
    pose_d = np.array([reference.pose(k * h) for k in range(steps)], float).reshape(steps, 3)
    return yd, pose_d


def simulate(controller: Controller, plant: Plant, reference: Reference, steps: int,
             h: float, progress=None) -> Trace:
    """Run ``steps`` samples of the closed loop; deterministic given the objects' seeds.

    ``progress(k, steps)`` is called every 1 % if given. A run whose controller publishes a
    non-finite value, or whose plant's state becomes non-finite or runs away (a plant with
    ``divergence()``), stops there: ``Trace.divergence`` says when and what, the rows after
    it are NaN (so no metric of the run looks sound).
    """
    n = plant.n
    offs = controller.sample_offsets()
    cols = {name: np.zeros((steps, n)) for name in ("y", "yd", "u", "u_eq", "u_sw", "s")}
    s_norm, xi, sigma = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    learning, saturated = np.zeros(steps, bool), np.zeros(steps, bool)
    w_norms = np.zeros((steps, 4))
    pose = np.full((steps, 3), math.nan)
    has_pose = hasattr(plant, "pose")
    yd_table, ref_pose = reference_tables(reference, steps, offs, h)
    pose_d = ref_pose if has_pose else np.full((steps, 3), math.nan)
    tick = max(1, steps // 100)
    # A command computed at k acts from k + compute_delay (the real-time loop's timing).
    pending = deque([np.zeros(n)] * getattr(controller, "compute_delay", 0))
    start = time.perf_counter()
    y = plant.reset()
    # a plain DMR measures its true rates plus noise: record the truth beside it
    true_rates = not hasattr(plant, "true_y") and hasattr(plant, "v") and hasattr(plant, "w")
    y_true = np.full((steps, n), math.nan)
    y_est = np.full((steps, n), math.nan) if hasattr(controller, "estimate") else None
    out_record = getattr(controller, "out_record", None)
    plant_check = getattr(plant, "divergence", None)
    set_truth = getattr(controller, "set_truth", None)
    divergence = None
    for k in range(steps):
        if has_pose:
            pose[k] = plant.pose
        if true_rates:
            y_true[k] = plant.v, plant.w
        if set_truth is not None:  # the robot's true Y(k), as the fast driver hands it
            set_truth(plant.true_y[k] if hasattr(plant, "true_y") else
                      (y_true[k] if true_rates else y))
        out = controller.step(y, yd_table[k:k + offs + 1])
        cols["y"][k], cols["yd"][k] = y, yd_table[k]
        cols["u"][k], cols["u_eq"][k], cols["u_sw"][k], cols["s"][k] = (
            out.u, out.u_eq, out.u_sw, out.s)
        s_norm[k], xi[k], sigma[k] = out.s_norm, out.xi, out.sigma
        if y_est is not None:
            y_est[k] = controller.estimate
        learning[k], saturated[k], w_norms[k] = out.learning, out.saturated, out.w_norms
        what = (output_divergence(out_record()) if out_record is not None
                else output_divergence(np.asarray(out.u, float)))
        if what is not None:
            divergence = Divergence(k, k * h, what)
            break
        if pending:
            pending.append(out.u)
            y = plant.step(pending.popleft())
        else:
            y = plant.step(out.u)
        what = plant_check() if plant_check is not None else None
        if what is not None:
            divergence = Divergence(k, (k + 1) * h, what)
            break
        if progress is not None and k % tick == 0:
            progress(k, steps)
    wall = time.perf_counter() - start
    if hasattr(plant, "true_y"):
        rows = np.array(plant.true_y[:steps], float).reshape(-1, n)
        y_true[:len(rows)] = rows
    elif measures_truth(plant):
        y_true = None  # Y is the true output itself
    if divergence is not None:
        nan_after(divergence.step + 1, *(a for name, a in cols.items() if name != "yd"), s_norm,
                  xi, sigma, w_norms, pose, *(a for a in (y_true, y_est) if a is not None))
    return Trace(t=np.arange(steps) * h, s_norm=s_norm, xi=xi, sigma=sigma, learning=learning,
                 w_norms=w_norms, saturated=saturated, pose=pose, pose_d=pose_d, wall_s=wall,
                 divergence=divergence, y_true=y_true, y_est=y_est, **cols)


def measures_truth(plant: Plant) -> bool:
    """Whether ``plant``'s measured Y is its true output (no recorded ``true_y``, no noise:
    a plain DMR without noise, the NARMA examples); then ``Trace.y_true`` is None."""
    return not hasattr(plant, "true_y") and not any(getattr(plant, "noise_std", (0.0,)))


def nan_after(k: int, *arrays: np.ndarray) -> None:
    """Rows k.. of every array to NaN (a run stopped at a divergence)."""
    for a in arrays:
        a[k:] = math.nan
