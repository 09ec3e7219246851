"""A bag (ours, an offline run's, or ``ros2 bag record -s mcap``'s) as one Trace-like run.

Where each quantity comes from, first choice first (``Run.sources`` says which was used):

* sample grid and measured Y = [v, w]: ``wheel_states`` (header stamps; wheel rates turned
  into [v, w] with the wheel radius and separation of the recorded parameters, else the
  schema defaults, noted), else ``controller/state`` (``y_v``, ``y_omega``);
* Y_d and the desired pose: ``reference`` (Odometry stamped with the time it is for; matched
  to the grid by stamp), else ``controller/state`` (``yd_v``, ``yd_omega``; no pose);
* U: ``controller/state`` (``u_l``, ``u_r`` of the answer to each state), else
  ``motor_voltages`` (the last command received before the next state: zero-order hold);
* true pose: ``ground_truth/odom`` (a bag from before the REP-103 wire: ``odom``; else the
  wheel odometry on ``odom``, noted); S, sigma, xi, learning, weight norms, saturation,
  compute time: ``controller/state``; time origin: ``plant/epoch`` (else the first sample).

Wheel pairs (wheel_states, U) are read in REP-103 order; a bag recorded before that wire
(``analysis.wire_version``) is converted, so both analyse alike.

Topics are found by their base name in any namespace (``/robot1/wheel_states``); a bag
with several namespaces needs ``namespace=``. Without Y, Y_d or U nothing can be computed
and :class:`~arnnedvsc_ros.bag.errors.BagError` says which topics are missing; anything
else missing is listed in ``Run.missing`` and its metrics are NaN or its plot skipped.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.analysis import wire_version
from arnnedvsc_ros.analysis.completeness import bag_timing, extents, shortfalls
from arnnedvsc_ros.analysis.find_topics import BASES, EXPECTED_TYPES, resolve_topics
from arnnedvsc_ros.analysis.grid import first_per_stamp, last_per_stamp, match, on_grid, yaw
from arnnedvsc_ros.analysis.provenance import parse_parameters, provenance
from arnnedvsc_ros.analysis.run import Progress, Run
from arnnedvsc_ros.bag.arrays import read_arrays
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.reader import bag_info, open_bag
from arnnedvsc_ros.core.simulation.metrics import as_applied
from arnnedvsc_ros.topics import (
    CONTROLLER_STATE,
    EPOCH,
    GROUND_TRUTH,
    MOTOR_VOLTAGES,
    ODOM,
    REFERENCE,
    STATE_LABELS,
    WHEEL_STATES,
    body_rates,
)

__all__ = ["BASES", "EXPECTED_TYPES", "Run", "load_run", "parse_parameters", "provenance",
           "resolve_topics"]

ODOM_FIELDS = ["header.stamp", "pose.pose.position.x", "pose.pose.position.y",
               "pose.pose.orientation.z", "pose.pose.orientation.w",
               "twist.twist.linear.x", "twist.twist.angular.z"]


def _labels(path: Path, topic: str, files: list[Path]) -> list[str]:
    """The ``name`` field of the first readable message on ``topic`` (the controller/state
    labels), from checked chunks only (a damaged chunk is reported by the topic's read)."""
    from arnnedvsc_ros.bag import schema
    from arnnedvsc_ros.bag.mcapindex import channel_chunks

    store = schema.typestore()
    for file in files:
        with file.open("rb") as fh:
            chunks = channel_chunks(fh, topic)
            for chunk in chunks or ():
                for start, length in zip(chunk.start, chunk.length, strict=True):
                    try:
                        msg = store.deserialize_cdr(chunk.buffer[start:start + length].tobytes(),
                                                    "sensor_msgs/msg/JointState")
                    except Exception:  # not a JointState after all: try the next one
                        continue
                    return list(msg.name)
            if chunks is not None:
                continue
        with open_bag(path, files=[file.name]) as bag:  # an unindexed file
            for _, _, _, msg in bag.messages([topic]):
                return list(msg.name)
    return []


# --- the loader ---------------------------------------------------------------------------------

@dataclass
class _Bag:
    """What the loader read from one bag, shared by its phases."""

    path: Path
    ns: str
    topics: dict[str, str]
    found: dict[str, str]
    notes: list[str]
    sources: dict[str, str] = field(default_factory=dict)
    data: dict[str, dict[str, np.ndarray] | None] = field(default_factory=dict)  # by base
    got: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # by topic
    wheel_names: list[str] = field(default_factory=list)
    labels: list[str] | None = None
    paper: bool = False
    truth: str | None = None
    col: dict[str, int] = field(default_factory=dict)
    cs_stamps: np.ndarray | None = None
    cs_log: np.ndarray | None = None
    cs_pos: np.ndarray | None = None

    def cs_col(self, label: str) -> np.ndarray | None:
        """A controller/state field per state message, or None if the bag has none."""
        if self.cs_pos is None or label not in self.col:
            return None
        return self.cs_pos[:, self.col[label]]

    def topic_list(self) -> str:
        return ", ".join(self.topics) or "none"


def load_run(path: str | Path, *, name: str | None = None, namespace: str | None = None,
             progress: bool = False, on_progress: Callable[[str], None] | None = None) -> Run:
    """Read what the analysis needs from the bag directory ``path``; see the module docstring."""
    path = Path(path)
    info = bag_info(path)  # BagError for a missing, truncated or malformed bag
    topics = {t.name: t.type for t in info.topics}
    counts = {t.name: t.count for t in info.topics}
    ns, found = resolve_topics(topics, namespace, path)
    found = {b: n for b, n in found.items() if counts.get(n, 0) > 0}
    record, values, notes = provenance(path, info)
    notes.extend(info.warnings)
    if record.get("repaired"):  # custom_data arnnedvsc.repaired, written by bag reindex
        notes.append(f"repaired by `arnnedvsc bag reindex`, which skipped: {record['repaired']}")
    geom_values = values or params.defaults()
    bag = _Bag(path, ns, topics, found, notes)
    _read_topics(bag, info, counts, record, progress, on_progress)
    _state_columns(bag)
    grid, ws_log, y = _grid_and_output(bag, geom_values, values is None)
    yd, pose_d = _reference(bag, grid)
    u, unanswered, cs_idx = _command(bag, grid, ws_log)
    pose, y_true = _truth(bag, grid)
    # what degrades the analysis when absent (motor_voltages only matters without
    # controller/state, and then its absence is an error above; plant/epoch is optional)
    missing = [f"{ns}/{b}" for b in (WHEEL_STATES, CONTROLLER_STATE, REFERENCE)
               if b not in found] + ([] if bag.truth else [f"{ns}/{GROUND_TRUTH}"])

    # rows with a state and a reference
    valid = np.isfinite(y).all(axis=1) & np.isfinite(yd).all(axis=1)
    if not valid.all():
        notes.append(f"{int((~valid).sum())} samples without a state or a reference skipped")

    def keep(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[valid]

    grid_v = grid[valid]
    if grid_v.size == 0:
        raise BagError(f"{path}: cannot analyse: no sample has both a state and a reference "
                       "(are the reference stamps on the plant's time base?)")
    t0 = _time_origin(bag.data.get(EPOCH), grid_v)
    run = Run(name=name or path.name, path=path, t=(grid_v - t0) / 1e9, y=y[valid],
              yd=yd[valid], u=u[valid], stamps=grid_v, pose=keep(pose), pose_d=keep(pose_d),
              y_true=keep(y_true), values=values, record=record, missing=missing,
              notes=notes, sources=bag.sources)
    if bag.cs_pos is not None and cs_idx is not None:
        _controller_fields(run, bag, cs_idx[valid])
    run.timing = {"mode": geom_values["timing.mode"] if values else "unknown"}
    run.timing.update(bag_timing(grid, ws_log, bag.cs_stamps, bag.cs_log,
                                 bag.cs_col("compute_us"), geom_values["sample_time"],
                                 unanswered))
    run.wall_s = _wall_s(record, ws_log)
    # on the samples' time base: the topics with header stamps (receive times are not)
    run.extents = extents({k: d for k, d in bag.got.items() if "header.stamp" in d}, t0)
    run.incomplete = shortfalls(run, values, found.get(WHEEL_STATES) or found.get(
        CONTROLLER_STATE, ""), [t for t in bag.got if t != found.get(EPOCH)])
    return run


def _read_topics(bag: _Bag, info, counts: dict[str, int], record: dict[str, str],
                 progress: bool, on_progress: Callable[[str], None] | None) -> None:
    """Read every topic the analysis uses into ``bag.data`` (None where absent), with a
    progress bar weighted by their messages; what cannot be read goes to the notes."""
    found, path = bag.found, bag.path
    have_state = CONTROLLER_STATE in found
    wanted = [b for b in (WHEEL_STATES, CONTROLLER_STATE, REFERENCE, ODOM, GROUND_TRUTH, EPOCH)
              if b in found]
    if not have_state and MOTOR_VOLTAGES in found:
        wanted.append(MOTOR_VOLTAGES)
    bar = Progress(sum(counts[found[b]] for b in wanted), path.name, progress)
    skipped: list[str] = []  # what read_arrays could not read: said in the notes, not fatal
    bar.show("")

    def read(base: str, fields: list[str]) -> dict[str, np.ndarray]:
        bar.show(f"reading {found[base]}")
        data = bag.got[found[base]] = read_arrays(path, found[base], fields, problems=skipped)
        bar.advance(counts[found[base]], f"read {found[base]}")
        if on_progress is not None:
            on_progress(base)
        return data

    d = bag.data
    d[WHEEL_STATES] = read(WHEEL_STATES, ["header.stamp", "velocity"]) \
        if WHEEL_STATES in found else None
    if d[WHEEL_STATES] is not None:
        bag.wheel_names = _labels(path, found[WHEEL_STATES], info.files)
    bag.paper = wire_version.is_paper_wire(record, bag.wheel_names)
    d[CONTROLLER_STATE] = None
    if have_state:
        bag.labels = _labels(path, found[CONTROLLER_STATE], info.files)
        d[CONTROLLER_STATE] = read(CONTROLLER_STATE, ["header.stamp", "position"])
    d[REFERENCE] = read(REFERENCE, ODOM_FIELDS) if REFERENCE in found else None
    bag.truth = GROUND_TRUTH if GROUND_TRUTH in found else ODOM if ODOM in found else None
    d[ODOM] = read(bag.truth, ODOM_FIELDS) if bag.truth is not None else None
    if bag.truth == ODOM and not bag.paper:
        bag.notes.append(f"no {GROUND_TRUTH}: the pose is the wheel odometry of {found[ODOM]}")
    d[EPOCH] = read(EPOCH, ["stamp"]) if EPOCH in found else None
    d[MOTOR_VOLTAGES] = read(MOTOR_VOLTAGES, ["data"]) if MOTOR_VOLTAGES in wanted else None
    bar.end()
    bag.notes.extend(skipped)


def _state_columns(bag: _Bag) -> None:
    """controller/state's columns by label, one row per stamp (``bag.cs_*``)."""
    cs = bag.data[CONTROLLER_STATE]
    if cs is None:
        return
    bag.col = {n: i for i, n in enumerate(bag.labels or [])}
    if not bag.col and cs["position"].size:
        bag.col = {n: i for i, n in enumerate(STATE_LABELS)}
        bag.notes.append("controller/state has no labels: assumed the package's order")
    bag.cs_stamps, bag.cs_log, bag.cs_pos = first_per_stamp(cs["header.stamp"], cs["log_time"],
                                                            cs["position"])


def _grid_and_output(bag: _Bag, geom_values: dict[str, Any], assumed: bool
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the sample grid, its receive times, the measured Y = [v, w] on it)."""
    ws = bag.data[WHEEL_STATES]
    if ws is not None and ws["velocity"].ndim == 2 and ws["velocity"].shape[1] >= 2:
        grid, ws_log, vel = first_per_stamp(ws["header.stamp"], ws["log_time"],
                                            ws["velocity"])
        r, sep = geom_values["dmr.wheel_radius"], geom_values["dmr.wheel_separation"]
        if assumed:
            bag.notes.append(f"no recorded parameters: wheel radius {r} m and separation {sep} "
                             "m (schema defaults) assumed to turn wheel rates into [v, w]")
        il, ir = (1, 0) if bag.paper else wire_version.wheel_columns(bag.wheel_names,
                                                                     geom_values)
        bag.sources["y"] = f"{bag.found[WHEEL_STATES]} velocity"
        return grid, ws_log, body_rates(vel[:, il], vel[:, ir], r, sep).T
    if bag.cs_col("y_v") is not None:
        bag.sources["y"] = f"{bag.found[CONTROLLER_STATE]} y_v, y_omega"
        return bag.cs_stamps, bag.cs_log, np.column_stack([bag.cs_col("y_v"),
                                                           bag.cs_col("y_omega")])
    raise BagError(f"{bag.path}: cannot analyse: no measured output Y; needs {bag.ns}/"
                   f"{WHEEL_STATES} (sensor_msgs/JointState) or {bag.ns}/{CONTROLLER_STATE} "
                   f"with y_v/y_omega; topics in the bag: {bag.topic_list()}")


def _reference(bag: _Bag, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """(Y_d on the grid, the desired pose on it or None)."""
    ref = bag.data[REFERENCE]
    if ref is not None:
        rs, rlin, rang, rx, ry, rz, rw = last_per_stamp(
            ref["header.stamp"], ref["twist.twist.linear.x"], ref["twist.twist.angular.z"],
            ref["pose.pose.position.x"], ref["pose.pose.position.y"],
            ref["pose.pose.orientation.z"], ref["pose.pose.orientation.w"])
        bag.sources["yd"] = f"{bag.found[REFERENCE]} twist"
        th = np.unwrap(yaw(rz, rw))
        return (on_grid(grid, rs, np.column_stack([rlin, rang])),
                on_grid(grid, rs, np.column_stack([rx, ry, th])))
    if bag.cs_col("yd_v") is not None:
        idx = match(grid, bag.cs_stamps)
        yd = np.full((len(grid), 2), math.nan)
        ok = idx >= 0
        yd[ok] = np.column_stack([bag.cs_col("yd_v"), bag.cs_col("yd_omega")])[idx[ok]]
        bag.sources["yd"] = f"{bag.found[CONTROLLER_STATE]} yd_v, yd_omega"
        return yd, None
    raise BagError(f"{bag.path}: cannot analyse: no reference Y_d; needs {bag.ns}/{REFERENCE} "
                   f"(nav_msgs/Odometry) or {bag.ns}/{CONTROLLER_STATE}; topics in the bag: "
                   f"{', '.join(bag.topics)}")


def _command(bag: _Bag, grid: np.ndarray, ws_log: np.ndarray
             ) -> tuple[np.ndarray, int | None, np.ndarray | None]:
    """(U on the grid as the driver applied it, the unanswered states or None, each grid
    sample's controller/state row or None); ``ws_log``: the grid samples' receive times."""
    unanswered: int | None = None
    cs_idx = match(grid, bag.cs_stamps) if bag.cs_stamps is not None else None
    mv = bag.data[MOTOR_VOLTAGES]
    if bag.cs_col("u_l") is not None:
        u = np.full((len(grid), 2), math.nan)
        ok = cs_idx >= 0
        u[ok] = wire_version.to_wire(np.column_stack([bag.cs_col("u_l"), bag.cs_col("u_r")]),
                                     bag.paper)[cs_idx[ok]]
        unanswered = int(np.sum(~ok))
        bag.sources["u"] = f"{bag.found[CONTROLLER_STATE]} u_l, u_r"
    elif mv is not None and mv["data"].ndim == 2 and mv["data"].shape[1] >= 2:
        nxt = np.append(ws_log[1:], np.iinfo(np.int64).max)
        i = np.searchsorted(mv["log_time"], nxt, side="left") - 1
        u = np.full((len(grid), 2), math.nan)
        ok = i >= 0
        u[ok] = wire_version.to_wire(mv["data"][:, :2], bag.paper)[i[ok]]
        bag.sources["u"] = f"{bag.found[MOTOR_VOLTAGES]} (zero-order hold by receive time)"
    else:
        raise BagError(f"{bag.path}: cannot analyse: no command U; needs {bag.ns}/"
                       f"{MOTOR_VOLTAGES} (std_msgs/Float64MultiArray) or {bag.ns}/"
                       f"{CONTROLLER_STATE}; topics in the bag: {', '.join(bag.topics)}")
    return as_applied(u), unanswered, cs_idx  # the driver holds the last command


def _truth(bag: _Bag, grid: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(the true pose on the grid, the true rates on it): the simulator's ground truth,
    never a robot's wheel odometry for the rates."""
    odom = bag.data[ODOM]
    if odom is None:
        return None, None
    os_, ox, oy, oz, ow = first_per_stamp(
        odom["header.stamp"], odom["pose.pose.position.x"], odom["pose.pose.position.y"],
        odom["pose.pose.orientation.z"], odom["pose.pose.orientation.w"])
    pose = on_grid(grid, os_, np.column_stack([ox, oy, np.unwrap(yaw(oz, ow))]))
    y_true = None
    if bag.truth == GROUND_TRUTH or bag.paper:
        ts, tv, tw = first_per_stamp(odom["header.stamp"], odom["twist.twist.linear.x"],
                                     odom["twist.twist.angular.z"])
        y_true = on_grid(grid, ts, np.column_stack([tv, tw]))
    return pose, y_true


def _time_origin(epoch: dict[str, np.ndarray] | None, grid_v: np.ndarray) -> int:
    """t = 0: the plant's (newest) epoch if it is not after the first sample, else the
    first sample."""
    if epoch is not None and epoch["stamp"].size and int(epoch["stamp"][-1]) <= int(grid_v[0]):
        return int(epoch["stamp"][-1])
    return int(grid_v[0])


def _controller_fields(run: Run, bag: _Bag, idx: np.ndarray) -> None:
    """The law's internals of each kept sample, from the controller's answer to it."""
    ok = idx >= 0

    def pick(label: str, fill: float = math.nan) -> np.ndarray | None:
        c = bag.cs_col(label)
        if c is None:
            return None
        out = np.full(len(idx), fill)
        out[ok] = c[idx[ok]]
        return out

    def flag(label: str) -> np.ndarray | None:
        f = pick(label, 0.0)
        return None if f is None else f > 0.5

    run.s_norm, run.sigma, run.xi = pick("s_norm"), pick("sigma"), pick("xi")
    run.learning, run.saturated, run.held = flag("learning"), flag("saturated"), flag("held")
    run.answered = ok
    ws_ = [pick(f"w{i}") for i in range(1, 5)]
    if all(w is not None for w in ws_):
        run.w_norms = np.column_stack(ws_)
    est = [pick("y_est_v"), pick("y_est_omega")]
    if all(e is not None for e in est) and np.isfinite(est[0]).any():
        run.y_est = np.column_stack(est)


def _wall_s(record: dict[str, str], ws_log: np.ndarray) -> float:
    """The run's wall time: the recorded one, else the span of the samples' receive times."""
    if record.get("wall_s"):
        try:
            wall = float(record["wall_s"])
        except ValueError:
            wall = math.nan
        if not math.isnan(wall):
            return wall
    if len(ws_log) > 1:
        return float(ws_log[-1] - ws_log[0]) / 1e9
    return math.nan
