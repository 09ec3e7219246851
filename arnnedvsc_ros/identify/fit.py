"""The grey-box output-error fit: the plant's constants that reproduce the recorded rates.

Multiple shooting. Each recording is cut into segments of ``segment_time``; segment j
starts from its own free state x_j = [v, w, i_l, i_r] and the package's plant
(shooting.py) runs it under the recorded voltages. ``scipy.optimize.least_squares``
(trust-region reflective, sparse Jacobian by grouped finite differences) minimises

    sum_k ||phi_model(k) - phi_measured(k)||^2 / sigma^2
      + sum_j w_c^2 ||(x_j(end) - x_{j+1}) / s||^2                       (continuity)

over the quantities (quantities.py, scaled by their starting values) and every x_j. Short
segments keep the cost nearly quadratic in the constants (a wrong breakaway shifts only one
segment), the continuity terms tie the segments into one trajectory. sigma is the rate
noise, estimated from the data; w_c counts a state mismatch as a whole segment of error.

A weak prior, ``sum_i ((x_i - x_i0) / (PRIOR_WIDTH x_i0))^2``, keeps a quantity the data
hardly see (the viscous force of a robot whose motors damp it 100 times more) near its
starting value instead of letting it drift along a flat valley of the cost; for a quantity
the data do see it weighs nothing. The intervals are the data's alone (prior rows left out).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.identify.data import Experiment
from arnnedvsc_ros.identify.quantities import Quantity, with_values
from arnnedvsc_ros.identify.shooting import free_run, simulate_segments

PRIOR_WIDTH = 1.0  # one standard deviation of the prior: the starting value itself
NULL_EIGEN = 1e-10  # of the largest eigenvalue: a direction the data do not see
STATE_RIDGE = 1e-6  # of the largest state curvature: the covariance's ridge on the states


@dataclass
class Layout:
    """The segments of every experiment on one concatenated time axis."""

    u: np.ndarray         # applied voltages, concatenated
    rates: np.ndarray     # measured wheel rates, concatenated
    starts: np.ndarray
    stops: np.ndarray
    linked: np.ndarray    # segment j continues into j + 1 (same experiment)
    rows: np.ndarray      # the sample indices compared (every segment's k+1 .. stop)
    seg_of_row: np.ndarray
    h: float
    mean_rate: bool


def layout(experiments: list[Experiment], segment_time: float) -> Layout:
    h = experiments[0].h
    for e in experiments:
        if abs(e.h - h) > 1e-12:
            raise ValueError(f"{e.name}: sample_time {e.h} differs from {h} of the first bag")
    n_seg = max(2, round(segment_time / h))
    us, rs, starts, stops, linked = [], [], [], [], []
    offset = 0
    for e in experiments:
        n = len(e.u)
        bounds = [*list(range(0, n - 1, n_seg)), n - 1]
        if len(bounds) > 2 and bounds[-1] - bounds[-2] < n_seg // 2:
            bounds.pop(-2)  # no stub segment at the end
        for a, b in itertools.pairwise(bounds):
            starts.append(offset + a)
            stops.append(offset + b)
            linked.append(True)
        linked[-1] = False
        us.append(e.applied())
        rs.append(e.rates)
        offset += n
    starts_a, stops_a = np.array(starts), np.array(stops)
    rows = np.concatenate([np.arange(a + 1, b + 1) for a, b in zip(starts_a, stops_a,
                                                                   strict=True)])
    seg_of_row = np.concatenate([np.full(b - a, j) for j, (a, b) in
                                 enumerate(zip(starts_a, stops_a, strict=True))])
    return Layout(np.concatenate(us), np.concatenate(rs), starts_a, stops_a,
                  np.array(linked), rows, seg_of_row, h,
                  all(e.mean_rate for e in experiments))


def rate_noise(rates: np.ndarray) -> float:
    """The white part of the rate noise: a robust scale of the second differences (a smooth
    signal has almost none; quantisation and noise have them all), floored."""
    d2 = np.diff(rates, n=2, axis=0)
    mad = float(np.median(np.abs(d2 - np.median(d2)))) / 0.6745
    return max(mad / math.sqrt(6.0), 1e-4 * float(np.max(np.abs(rates)) + 1e-9))


@dataclass
class FitResult:
    quantities: list[Quantity]
    estimate: np.ndarray
    std: np.ndarray              # standard errors of the estimates
    corr: np.ndarray             # their correlation matrix
    params: DMRParams            # the identified constants
    sigma: float                 # the rate noise the fit assumed [rad/s]
    residual_rms: float          # of the rate residuals [rad/s]
    nfev: int
    wall_s: float
    converged: bool
    x0: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 4)))


def fit(experiments: list[Experiment], base: DMRParams, quantities: list[Quantity],
        segment_time: float = 1.0, substeps: int = 5, max_nfev: int = 60,
        warm: FitResult | None = None) -> FitResult:
    """Estimate ``quantities`` (the rest of ``base`` fixed) from the experiments."""
    t0 = time.perf_counter()
    lay = layout(experiments, segment_time)
    nq, nseg = len(quantities), len(lay.starts)
    start_x = np.array([q.read(base) for q in quantities])
    if warm is not None:
        known = {q.name: v for q, v in zip(warm.quantities, warm.estimate, strict=True)}
        start_x = np.array([known.get(q.name, v) for q, v in zip(quantities, start_x,
                                                                 strict=True)])
    scale = np.where(np.abs(start_x) > 0, np.abs(start_x), 1.0)
    # the segments' starting states: a free run of the starting model (or the last fit's)
    if warm is not None and warm.x0.shape == (nseg, 4):
        x0 = warm.x0.copy()
    else:
        p0 = with_values(base, quantities, start_x)
        x0 = np.zeros((nseg, 4))
        ofs = 0
        for e in experiments:
            _, states = free_run(p0, lay.h, substeps, e.applied(), lay.mean_rate)
            sel = (lay.starts >= ofs) & (lay.starts < ofs + len(e.u))
            x0[sel] = states[lay.starts[sel] - ofs]
            ofs += len(e.u)
    sscale = np.maximum(np.abs(x0).max(axis=0), 1e-6)
    sigma = rate_noise(lay.rates)
    n_per = np.mean(lay.stops - lay.starts)
    wc = math.sqrt(n_per)
    phi_scale = np.max(np.abs(lay.rates)) + 1e-9
    link = np.flatnonzero(lay.linked)
    meas = lay.rates[lay.rows]

    def unpack(z: np.ndarray) -> tuple[DMRParams, np.ndarray]:
        x = start_x + scale * z[:nq]
        return with_values(base, quantities, x), z[nq:].reshape(nseg, 4) * sscale

    def residuals(z: np.ndarray) -> np.ndarray:
        p, xs = unpack(z)
        rates, ends = simulate_segments(p, lay.h, substeps, lay.u, lay.starts, lay.stops, xs,
                                        lay.mean_rate)
        r = ((rates[lay.rows] - meas) / sigma).ravel()
        cont = ((ends[link] - xs[link + 1]) / sscale * (phi_scale / sigma) * wc).ravel()
        return np.concatenate([r, cont, z[:nq] / PRIOR_WIDTH])

    # the Jacobian's pattern: constants everywhere, a segment's state on its rows and links
    n_rows = 2 * len(lay.rows)
    pattern = jacobian_pattern(n_rows, np.repeat(lay.seg_of_row, 2), link, nq, nseg)
    # every quantity is a magnitude: at least 5 % of its start, or 0 from a start of 0
    lower = np.concatenate([np.where(start_x > 0, -0.95, 0.0), np.full(4 * nseg, -np.inf)])
    upper = np.concatenate([np.full(nq, 20.0), np.full(4 * nseg, np.inf)])
    z0 = np.concatenate([np.where(start_x > 0, 0.0, 1e-3), (x0 / sscale).ravel()])
    res = least_squares(residuals, z0, jac_sparsity=pattern, method="trf",
                        tr_solver="lsmr", x_scale="jac", bounds=(lower, upper),
                        diff_step=1e-5, max_nfev=max_nfev, xtol=1e-8, ftol=1e-8,
                        tr_options={"atol": 1e-10, "btol": 1e-10})
    p, xs = unpack(res.x)
    est = start_x + scale * res.x[:nq]
    std, corr = _covariance(res, nq, scale, n_data=n_rows + 4 * len(link))
    rate_res = res.fun[:n_rows] * sigma
    return FitResult(quantities, est, std, corr, p, sigma,
                     float(np.sqrt(np.mean(rate_res ** 2))), int(res.nfev),
                     time.perf_counter() - t0, res.status > 0, xs)


def jacobian_pattern(n_rows: int, seg_rows: np.ndarray, link: np.ndarray, nq: int,
                     nseg: int) -> sparse.csr_matrix:
    """Which residual depends on which unknown: the constants on every row, a segment's
    state on its own rate rows, on its end's link and on the link into it."""
    rows, cols = [], []
    r = np.arange(n_rows)
    for c in range(nq):
        rows.append(r)
        cols.append(np.full(n_rows, c))
    cont = n_rows + 4 * np.arange(len(link))
    for c in range(nq):
        for a in range(4):
            rows.append(cont + a)
            cols.append(np.full(len(link), c))
    for a in range(4):
        rows.append(r)
        cols.append(nq + 4 * seg_rows + a)
        for b in range(4):  # the end state of j depends on all of x_j
            rows.append(cont + a)
            cols.append(nq + 4 * link + b)
        rows.append(cont + a)
        cols.append(nq + 4 * (link + 1) + a)
    rr, cc = np.concatenate(rows), np.concatenate(cols)
    prior = n_rows + 4 * len(link) + np.arange(nq)  # the prior's rows: one quantity each
    rr, cc = np.concatenate([rr, prior]), np.concatenate([cc, np.arange(nq)])
    shape = (n_rows + 4 * len(link) + nq, nq + 4 * nseg)
    return sparse.csr_matrix((np.ones(len(rr), dtype=np.int8), (rr, cc)), shape=shape)


def _covariance(res, nq: int, scale: np.ndarray, n_data: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors and correlations of the quantities: s^2 times the inverse of the
    Schur complement H_qq - H_qs (H_ss + eps)^-1 H_sq of H = J^T J over the data's rows
    (the segment states eliminated, the prior left out), s^2 the data residuals' mean square.
    The ridge eps (STATE_RIDGE of the largest state curvature) keeps a state the data hardly
    see (the current at a segment's start, gone within a sub-step when L/R << h) from
    passing its near-infinite variance on. A direction of the quantities the data do not see
    at all (an eigenvalue of the normalised complement below NULL_EIGEN of the largest)
    gives each quantity that leans on it an infinite error, not a pseudo-inverse's zero."""
    J = sparse.csr_matrix(res.jac)[:n_data]
    m, n = J.shape
    H = (J.T @ J).toarray()
    hss = H[nq:, nq:]
    ridge = STATE_RIDGE * max(float(np.max(np.diag(hss), initial=0.0)), 1e-300)
    schur = H[:nq, :nq] - H[:nq, nq:] @ np.linalg.solve(hss + ridge * np.eye(n - nq),
                                                       H[nq:, :nq])
    d = np.sqrt(np.maximum(np.diag(schur), 0.0))
    seen = d > 1e-12 * max(d.max(), 1e-300)
    dn = np.where(seen, d, 1.0)
    lam, vec = np.linalg.eigh(schur / np.outer(dn, dn))
    null = lam <= NULL_EIGEN * lam.max()
    inv = np.where(null, 0.0, 1.0 / np.where(null, 1.0, lam))
    s2 = float(np.sum(res.fun[:n_data] ** 2)) / max(m - n, 1)
    cov = (vec * inv) @ vec.T / np.outer(dn, dn) * s2 * np.outer(scale, scale)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    blind = ~seen | (np.abs(vec[:, null]) > 1e-3).any(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.clip(cov / np.outer(std, std), -1.0, 1.0)
    std = np.where(blind, np.inf, std)
    corr[blind, :] = 0.0
    corr[:, blind] = 0.0
    return std, np.nan_to_num(corr)


def nrmse(model: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per wheel: RMS(model - measured) / std(measured) (1 - the 'fit' of system
    identification; 0 is perfect, 1 is no better than the mean)."""
    err = np.sqrt(np.mean((model - measured) ** 2, axis=0))
    return err / np.maximum(np.std(measured, axis=0), 1e-12)


def validate_on(p: DMRParams, e: Experiment, substeps: int = 25
                ) -> tuple[np.ndarray, np.ndarray]:
    """(NRMSE per wheel, the model's rates) of ``p`` run from rest over the whole of ``e``
    (pure simulation: no state from the measurements)."""
    rates, _ = free_run(p, e.h, substeps, e.applied(), e.mean_rate)
    return nrmse(rates[1:], e.rates[1:]), rates
