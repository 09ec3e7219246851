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
from arnnedvsc_ros.bag.arrays import read_arrays
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.reader import bag_info, open_bag
from arnnedvsc_ros.bag.simbag import CUSTOM_PREFIX, RECORD
from arnnedvsc_ros.core.metrics import as_applied
from arnnedvsc_ros.progress import ProgressLine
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

BASES = (WHEEL_STATES, CONTROLLER_STATE, REFERENCE, ODOM, GROUND_TRUTH, MOTOR_VOLTAGES, EPOCH)
EXPECTED_TYPES = {
    WHEEL_STATES: "sensor_msgs/msg/JointState", CONTROLLER_STATE: "sensor_msgs/msg/JointState",
    REFERENCE: "nav_msgs/msg/Odometry", ODOM: "nav_msgs/msg/Odometry",
    GROUND_TRUTH: "nav_msgs/msg/Odometry",
    MOTOR_VOLTAGES: "std_msgs/msg/Float64MultiArray", EPOCH: "std_msgs/msg/Header",
}
ODOM_FIELDS = ["header.stamp", "pose.pose.position.x", "pose.pose.position.y",
               "pose.pose.orientation.z", "pose.pose.orientation.w",
               "twist.twist.linear.x", "twist.twist.angular.z"]


class Progress:
    """A one-line progress bar on stderr, weighted by the messages of each step."""

    def __init__(self, total: int, label: str, enabled: bool = True, width: int = 30) -> None:
        self.total, self.done, self.label = max(int(total), 1), 0, label
        self.enabled, self.width = enabled, width
        self._line = ProgressLine()  # \r on a terminal, else a plain line every few seconds

    def _text(self, what: str) -> str:
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(frac * self.width)
        return f"  {self.label} [{bar:<{self.width}}] {100 * frac:5.1f} % {what:<40.40}"

    def show(self, what: str) -> None:
        if self.enabled:
            self._line.show(self._text(what))

    def advance(self, n: int, what: str = "") -> None:
        self.done += int(n)
        self.show(what)

    def end(self) -> None:
        if self.enabled:
            self.done = self.total
            self._line.end(self._text("done"))


@dataclass
class Run:
    """One analysed run: Trace-like arrays on the sample grid plus what the bag told."""

    name: str
    path: Path
    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    u: np.ndarray
    stamps: np.ndarray
    pose: np.ndarray | None = None
    pose_d: np.ndarray | None = None
    y_true: np.ndarray | None = None  # the simulator's true [v, w] (its ground truth's twist)
    y_est: np.ndarray | None = None  # the law's estimate of [v, w] (None: the bag has none)
    s_norm: np.ndarray | None = None
    sigma: np.ndarray | None = None
    xi: np.ndarray | None = None
    learning: np.ndarray | None = None
    w_norms: np.ndarray | None = None
    saturated: np.ndarray | None = None
    answered: np.ndarray | None = None  # the controller's answer to the sample is in the bag
    held: np.ndarray | None = None  # that answer was held or zeroed (no usable input)
    values: dict[str, Any] | None = None
    record: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    wall_s: float = math.nan
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    # topic -> (first, last stamp [s on t's time base], messages); what a cut bag still has
    extents: dict[str, tuple[float, float, int]] = field(default_factory=dict)
    incomplete: list[str] = field(default_factory=list)  # how the recording falls short

    @property
    def controller(self) -> str:
        if self.values is not None:
            return str(self.values["controller.type"])
        return self.record.get("controller") or "unknown"

    @property
    def source(self) -> str:
        return self.record.get("source") or "ros2 bag (no arnnedvsc metadata)"


# --- provenance ---------------------------------------------------------------------------------

def parse_parameters(text: str) -> dict[str, Any]:
    """A ``ros__parameters`` YAML text (as stored in a bag) to one flat dict."""
    doc = params.load_yaml(text, "the recorded parameters") or {}
    merged: dict[str, Any] = {}
    for section in doc.values():
        if isinstance(section, dict):
            merged.update(params.flatten(section.get("ros__parameters") or {}))
    merged.pop("use_sim_time", None)
    return merged


def provenance(path: str | Path, info=None
               ) -> tuple[dict[str, str], dict[str, Any] | None, list[str]]:
    """(the ``arnnedvsc`` record, the validated parameter set or None, notes) of a bag."""
    info = info if info is not None else bag_info(path)
    # custom_data holds the newest values (a recorder updates it as the nodes answer); the
    # MCAP record is the fallback for a bag whose metadata.yaml lacks them
    record = dict(info.records.get(RECORD, {}))
    for key, value in info.custom_data.items():
        if key.startswith(CUSTOM_PREFIX):
            record[key[len(CUSTOM_PREFIX):]] = value
    notes: list[str] = []
    values = None
    raw = None
    if record.get("parameters"):
        try:
            raw = parse_parameters(record["parameters"])
        except Exception as exc:  # a damaged record: analyse without, and say so
            notes.append(f"recorded parameters unreadable ({type(exc).__name__}); schema "
                         "defaults used")
    if raw is not None:
        known = {k: v for k, v in raw.items() if k in params.BY_NAME}
        unknown = sorted(set(raw) - set(known))
        if unknown:
            notes.append(f"recorded parameters unknown to this version ignored: "
                         f"{', '.join(unknown)}")
        try:
            values = params.validate(known)
        except params.ParameterError as exc:
            notes.append(f"recorded parameters do not validate ({exc}); defaults used where "
                         "needed")
    return record, values, notes


# --- topics -------------------------------------------------------------------------------------

def _ns_of(name: str, base: str) -> str | None:
    suffix = "/" + base
    if name == suffix:
        return ""
    if name.endswith(suffix):
        return name[:-len(suffix)]
    return None


def resolve_topics(topics: dict[str, str], namespace: str | None, where: Path
                   ) -> tuple[str, dict[str, str]]:
    """(namespace, base name -> full topic name) for the topics the analysis reads."""
    if namespace is not None:
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    else:
        found = sorted({ns for name in topics for base in (WHEEL_STATES, CONTROLLER_STATE,
                                                            MOTOR_VOLTAGES)
                        if (ns := _ns_of(name, base)) is not None})
        if len(found) > 1:
            raise BagError(f"{where}: topics of several namespaces ({', '.join(found)}); "
                           "choose one with --namespace")
        ns = found[0] if found else ""
    out: dict[str, str] = {}
    for base in BASES:
        name = f"{ns}/{base}"
        if name in topics:
            if topics[name] != EXPECTED_TYPES[base]:
                raise BagError(f"{where}: {name} is {topics[name]}, expected "
                               f"{EXPECTED_TYPES[base]}")
            out[base] = name
    return ns, out


# --- helpers ------------------------------------------------------------------------------------

def _first_per_stamp(stamps: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sort by stamp and keep each stamp's first occurrence (a re-sent sample counts once)."""
    if stamps.size < 2 or bool(np.all(stamps[1:] > stamps[:-1])):
        return (stamps, *cols)  # the usual case: already in order, nothing to copy
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.ones(len(s), bool)
    keep[1:] = s[1:] != s[:-1]
    return (s[keep], *(c[order][keep] for c in cols))


def _last_per_stamp(stamps: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sort by stamp and keep each stamp's last value (a repeated reference sample wins)."""
    if stamps.size < 2 or bool(np.all(stamps[1:] > stamps[:-1])):
        return (stamps, *cols)
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.ones(len(s), bool)
    keep[:-1] = s[:-1] != s[1:]
    return (s[keep], *(c[order][keep] for c in cols))


def _match(grid: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """Index into sorted unique ``stamps`` of each grid stamp, -1 where absent."""
    if stamps.size == 0:
        return np.full(len(grid), -1)
    i = np.clip(np.searchsorted(stamps, grid), 0, len(stamps) - 1)
    return np.where(stamps[i] == grid, i, -1)


def _on_grid(grid: np.ndarray, stamps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values at the grid stamps: exact where the stamp matches, else linear between
    neighbours, NaN outside the recorded range (no extrapolation)."""
    values = values.reshape(len(values), -1)
    out = np.full((len(grid), values.shape[1]), math.nan)
    if stamps.size == 0:
        return out
    idx = _match(grid, stamps)
    exact = idx >= 0
    out[exact] = values[idx[exact]]
    inside = ~exact & (grid >= stamps[0]) & (grid <= stamps[-1])
    if inside.any():
        x = (grid[inside] - stamps[0]).astype(float)
        xp = (stamps - stamps[0]).astype(float)
        for j in range(values.shape[1]):
            out[inside, j] = np.interp(x, xp, values[:, j])
    return out


def _yaw(z: np.ndarray, w: np.ndarray) -> np.ndarray:
    return 2.0 * np.arctan2(z, w)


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


def _pct(x: np.ndarray, q: float, scale: float = 1e3) -> float:
    return float(np.percentile(x, q) * scale) if x.size else math.nan


# --- the loader ---------------------------------------------------------------------------------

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
    defaults = params.defaults()
    geom_values = values or defaults

    have_state = CONTROLLER_STATE in found
    wanted = [b for b in (WHEEL_STATES, CONTROLLER_STATE, REFERENCE, ODOM, GROUND_TRUTH, EPOCH)
              if b in found]
    if not have_state and MOTOR_VOLTAGES in found:
        wanted.append(MOTOR_VOLTAGES)
    bar = Progress(sum(counts[found[b]] for b in wanted), path.name, progress)
    skipped: list[str] = []  # what read_arrays could not read: said in the notes, not fatal
    bar.show("")

    got: dict[str, dict[str, np.ndarray]] = {}  # topic -> what was read (for its extent)

    def read(base: str, fields: list[str]) -> dict[str, np.ndarray]:
        bar.show(f"reading {found[base]}")
        data = got[found[base]] = read_arrays(path, found[base], fields, problems=skipped)
        bar.advance(counts[found[base]], f"read {found[base]}")
        if on_progress is not None:
            on_progress(base)
        return data

    ws = read(WHEEL_STATES, ["header.stamp", "velocity"]) if WHEEL_STATES in found else None
    wheel_names = _labels(path, found[WHEEL_STATES], info.files) if ws is not None else []
    paper = wire_version.is_paper_wire(record, wheel_names)
    cs = labels = None
    if have_state:
        labels = _labels(path, found[CONTROLLER_STATE], info.files)
        cs = read(CONTROLLER_STATE, ["header.stamp", "position"])
    ref = read(REFERENCE, ODOM_FIELDS) if REFERENCE in found else None
    truth = GROUND_TRUTH if GROUND_TRUTH in found else ODOM if ODOM in found else None
    odom = read(truth, ODOM_FIELDS) if truth is not None else None
    if truth == ODOM and not paper:
        notes.append(f"no {GROUND_TRUTH}: the pose is the wheel odometry of {found[ODOM]}")
    epoch = read(EPOCH, ["stamp"]) if EPOCH in found else None
    mv = read(MOTOR_VOLTAGES, ["data"]) if MOTOR_VOLTAGES in wanted else None
    bar.end()
    notes.extend(skipped)

    # what degrades the analysis when absent (motor_voltages only matters without
    # controller/state, and then its absence is an error below; plant/epoch is optional)
    missing = [f"{ns}/{b}" for b in (WHEEL_STATES, CONTROLLER_STATE, REFERENCE)
               if b not in found] + ([] if truth else [f"{ns}/{GROUND_TRUTH}"])
    sources: dict[str, str] = {}

    col: dict[str, int] = {}
    cs_stamps = cs_pos = cs_log = None
    if cs is not None:
        col = {n: i for i, n in enumerate(labels or [])}
        if not col and cs["position"].size:
            col = {n: i for i, n in enumerate(STATE_LABELS)}
            notes.append("controller/state has no labels: assumed the package's order")
        cs_stamps, cs_log, cs_pos = _first_per_stamp(cs["header.stamp"], cs["log_time"],
                                                     cs["position"])

    def cs_col(label: str) -> np.ndarray | None:
        if cs_pos is None or label not in col:
            return None
        return cs_pos[:, col[label]]

    # grid and Y
    if ws is not None and ws["velocity"].ndim == 2 and ws["velocity"].shape[1] >= 2:
        grid, ws_log, vel = _first_per_stamp(ws["header.stamp"], ws["log_time"],
                                             ws["velocity"])
        r, sep = geom_values["dmr.wheel_radius"], geom_values["dmr.wheel_separation"]
        if values is None:
            notes.append(f"no recorded parameters: wheel radius {r} m and separation {sep} m "
                         "(schema defaults) assumed to turn wheel rates into [v, w]")
        il, ir = (1, 0) if paper else wire_version.wheel_columns(wheel_names, geom_values)
        y = body_rates(vel[:, il], vel[:, ir], r, sep).T
        sources["y"] = f"{found[WHEEL_STATES]} velocity"
    elif cs_col("y_v") is not None:
        grid, ws_log = cs_stamps, cs_log
        y = np.column_stack([cs_col("y_v"), cs_col("y_omega")])
        sources["y"] = f"{found[CONTROLLER_STATE]} y_v, y_omega"
    else:
        raise BagError(f"{path}: cannot analyse: no measured output Y; needs {ns}/"
                       f"{WHEEL_STATES} (sensor_msgs/JointState) or {ns}/{CONTROLLER_STATE} "
                       f"with y_v/y_omega; topics in the bag: {', '.join(topics) or 'none'}")

    # Y_d and the desired pose
    pose_d = None
    if ref is not None:
        rs, rlin, rang, rx, ry, rz, rw = _last_per_stamp(
            ref["header.stamp"], ref["twist.twist.linear.x"], ref["twist.twist.angular.z"],
            ref["pose.pose.position.x"], ref["pose.pose.position.y"],
            ref["pose.pose.orientation.z"], ref["pose.pose.orientation.w"])
        yd = _on_grid(grid, rs, np.column_stack([rlin, rang]))
        th = np.unwrap(_yaw(rz, rw))
        pose_d = _on_grid(grid, rs, np.column_stack([rx, ry, th]))
        sources["yd"] = f"{found[REFERENCE]} twist"
    elif cs_col("yd_v") is not None:
        idx = _match(grid, cs_stamps)
        yd = np.full((len(grid), 2), math.nan)
        ok = idx >= 0
        yd[ok] = np.column_stack([cs_col("yd_v"), cs_col("yd_omega")])[idx[ok]]
        sources["yd"] = f"{found[CONTROLLER_STATE]} yd_v, yd_omega"
    else:
        raise BagError(f"{path}: cannot analyse: no reference Y_d; needs {ns}/{REFERENCE} "
                       f"(nav_msgs/Odometry) or {ns}/{CONTROLLER_STATE}; topics in the bag: "
                       f"{', '.join(topics)}")

    # U
    unanswered: int | None = None
    cs_idx = _match(grid, cs_stamps) if cs_stamps is not None else None
    if cs_col("u_l") is not None:
        u = np.full((len(grid), 2), math.nan)
        ok = cs_idx >= 0
        u[ok] = wire_version.to_wire(np.column_stack([cs_col("u_l"), cs_col("u_r")]),
                                     paper)[cs_idx[ok]]
        unanswered = int(np.sum(~ok))
        sources["u"] = f"{found[CONTROLLER_STATE]} u_l, u_r"
    elif mv is not None and mv["data"].ndim == 2 and mv["data"].shape[1] >= 2:
        nxt = np.append(ws_log[1:], np.iinfo(np.int64).max)
        i = np.searchsorted(mv["log_time"], nxt, side="left") - 1
        u = np.full((len(grid), 2), math.nan)
        ok = i >= 0
        u[ok] = wire_version.to_wire(mv["data"][:, :2], paper)[i[ok]]
        sources["u"] = f"{found[MOTOR_VOLTAGES]} (zero-order hold by receive time)"
    else:
        raise BagError(f"{path}: cannot analyse: no command U; needs {ns}/{MOTOR_VOLTAGES} "
                       f"(std_msgs/Float64MultiArray) or {ns}/{CONTROLLER_STATE}; topics in the "
                       f"bag: {', '.join(topics)}")
    u = as_applied(u)  # the motor driver holds the last command (0 V before the first)

    # true pose
    pose = None
    if odom is not None:
        os_, ox, oy, oz, ow = _first_per_stamp(
            odom["header.stamp"], odom["pose.pose.position.x"], odom["pose.pose.position.y"],
            odom["pose.pose.orientation.z"], odom["pose.pose.orientation.w"])
        pose = _on_grid(grid, os_, np.column_stack([ox, oy, np.unwrap(_yaw(oz, ow))]))
    # the true rates: the simulator's ground truth, never a robot's wheel odometry
    y_true = None
    if odom is not None and (truth == GROUND_TRUTH or paper):
        ts, tv, tw = _first_per_stamp(odom["header.stamp"], odom["twist.twist.linear.x"],
                                      odom["twist.twist.angular.z"])
        y_true = _on_grid(grid, ts, np.column_stack([tv, tw]))

    # rows with a state and a reference
    valid = np.isfinite(y).all(axis=1) & np.isfinite(yd).all(axis=1)
    if not valid.all():
        notes.append(f"{int((~valid).sum())} samples without a state or a reference skipped")

    def keep(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[valid]

    grid_v = grid[valid]
    if epoch is not None and epoch["stamp"].size:
        t0 = int(epoch["stamp"][-1]) if int(epoch["stamp"][-1]) <= int(grid_v[0]) \
            else int(grid_v[0])
    else:
        t0 = int(grid_v[0]) if grid_v.size else 0
    if grid_v.size == 0:
        raise BagError(f"{path}: cannot analyse: no sample has both a state and a reference "
                       "(are the reference stamps on the plant's time base?)")
    run = Run(name=name or path.name, path=path, t=(grid_v - t0) / 1e9, y=y[valid],
              yd=yd[valid], u=u[valid], stamps=grid_v, pose=keep(pose), pose_d=keep(pose_d),
              y_true=keep(y_true),
              values=values, record=record, missing=missing, notes=notes, sources=sources)

    if cs_pos is not None and cs_idx is not None:
        idx = cs_idx[valid]
        ok = idx >= 0

        def pick(label: str, fill: float = math.nan) -> np.ndarray | None:
            c = cs_col(label)
            if c is None:
                return None
            out = np.full(len(idx), fill)
            out[ok] = c[idx[ok]]
            return out

        run.s_norm, run.sigma, run.xi = pick("s_norm"), pick("sigma"), pick("xi")
        lrn = pick("learning", 0.0)
        run.learning = None if lrn is None else lrn > 0.5
        sat = pick("saturated", 0.0)
        run.saturated = None if sat is None else sat > 0.5
        run.answered = ok
        held = pick("held", 0.0)
        run.held = None if held is None else held > 0.5
        ws_ = [pick(f"w{i}") for i in range(1, 5)]
        if all(w is not None for w in ws_):
            run.w_norms = np.column_stack(ws_)
        est = [pick("y_est_v"), pick("y_est_omega")]
        if all(e is not None for e in est) and np.isfinite(est[0]).any():
            run.y_est = np.column_stack(est)
    run.timing = {"mode": (values or defaults)["timing.mode"] if values else "unknown"}
    run.timing.update(_timing(grid, ws_log, cs_stamps, cs_log, cs_col("compute_us"),
                         (values or defaults)["sample_time"], unanswered))
    if record.get("wall_s"):
        try:
            run.wall_s = float(record["wall_s"])
        except ValueError:
            pass
    if math.isnan(run.wall_s) and len(ws_log) > 1:
        run.wall_s = float(ws_log[-1] - ws_log[0]) / 1e9
    # on the samples' time base: the topics with header stamps (receive times are not)
    run.extents = extents({k: d for k, d in got.items() if "header.stamp" in d}, t0)
    run.incomplete = shortfalls(run, values, found.get(WHEEL_STATES) or found.get(
        CONTROLLER_STATE, ""), [t for t in got if t != found.get(EPOCH)])
    return run


def extents(data: dict[str, dict[str, np.ndarray]], t0: int) -> dict[str, tuple[float, float,
                                                                             int]]:
    """Topic -> (first, last header stamp [s from ``t0``], count) of what was read."""
    out = {}
    for topic, d in data.items():
        st = d.get("header.stamp")
        if st is None or not st.size:
            continue
        out[topic] = ((int(st.min()) - t0) / 1e9, (int(st.max()) - t0) / 1e9, int(st.size))
    return out


def shortfalls(run: Run, values: dict[str, Any] | None, samples: str,
               others: list[str]) -> list[str]:
    """How the recording falls short of the run: the samples end before the planned
    duration, or a topic the metrics need ends well before the samples do."""
    out = []
    if not len(run.t):
        return out
    h = (values or params.defaults())["sample_time"]
    end = float(run.t[-1])
    planned = values.get("sim.duration", 0.0) if values is not None else 0.0
    if planned and end < planned - 1.5 * h:
        out.append(f"the samples end at t = {end:.3f} s of the {planned:g} s run (the "
                   "recording was cut short: the metrics cover what is there)")
    for topic in others:
        if topic not in run.extents:
            continue
        first, last, n = run.extents[topic]
        period = (last - first) / max(n - 1, 1)
        if end - last > max(3 * period, 10 * h):
            out.append(f"{topic} ends at t = {last:.3f} s, {end - last:.3f} s before the "
                       f"samples ({samples}); figures from it cover t <= {last:.3f} s")
    return out


def _timing(grid: np.ndarray, log: np.ndarray, cs_stamps: np.ndarray | None,
            cs_log: np.ndarray | None, compute_us: np.ndarray | None, h: float,
            unanswered: int | None) -> dict[str, float]:
    """Period jitter and late periods from the receive times of the states; state -> answer
    latency from the receive times of a state and of the controller's answer to it (both as
    seen by the recorder)."""
    per = np.diff(log.astype(np.int64)) / 1e9 if len(log) > 1 else np.zeros(0)
    out: dict[str, float] = {
        "period_mean_ms": float(np.mean(per) * 1e3) if per.size else math.nan,
        "period_p50_ms": _pct(per, 50), "period_p99_ms": _pct(per, 99),
        "period_max_ms": float(per.max() * 1e3) if per.size else math.nan,
        "period_jitter_ms": float(np.std(per) * 1e3) if per.size else math.nan,
        "late_periods": int(np.sum(per > 1.5 * h)),
        "late_fraction": float(np.mean(per > 1.5 * h)) if per.size else 0.0,
    }
    if cs_stamps is not None and cs_log is not None:
        idx = _match(cs_stamps, grid)
        ok = idx >= 0
        lat = (cs_log[ok].astype(np.int64) - log[idx[ok]].astype(np.int64)) / 1e9
        out.update({"latency_mean_ms": float(np.mean(lat) * 1e3) if lat.size else math.nan,
                    "latency_p50_ms": _pct(lat, 50), "latency_p99_ms": _pct(lat, 99),
                    "latency_max_ms": float(lat.max() * 1e3) if lat.size else math.nan})
    else:
        out.update(dict.fromkeys(("latency_mean_ms", "latency_p50_ms", "latency_p99_ms",
                                  "latency_max_ms"), math.nan))
    if unanswered is not None:
        out["unanswered_states"] = unanswered
    if compute_us is not None:
        c = compute_us[np.isfinite(compute_us)]
        out["compute_p50_us"] = _pct(c, 50, 1.0)
        out["compute_p99_us"] = _pct(c, 99, 1.0)
    return out
