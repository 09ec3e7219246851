"""An offline run (a :class:`~arnnedvsc_ros.core.simulation.simulate.Trace`) written as a rosbag2
bag.

The bag holds the topics the ROS nodes publish, with the same types, names, labels and
stamps (sim time: sample k is stamped and logged at k h), so ``arnnedvsc analyze`` reads
an offline run and a ROS run the same way:

==========================  ==============================  ===================================
topic                       type                            content at sample k
==========================  ==============================  ===================================
``/wheel_states``           sensor_msgs/msg/JointState      wheel angle (integrated), rate (DMR)
``/motor_voltages``         std_msgs/msg/Float64MultiArray  [u_l, u_r], label ``answers=<ns>``
``/reference``              nav_msgs/msg/Odometry           desired pose, twist [v_d, w_d]
``/ground_truth/odom``      nav_msgs/msg/Odometry           true pose, twist = true [v, w]
``/controller/state``       sensor_msgs/msg/JointState      ``topics.STATE_LABELS``
``/reference_path``         nav_msgs/msg/Path               once, transient-local
==========================  ==============================  ===================================

NARMA runs (no wheels, no pose) get only motor_voltages, reference and controller/state.
Messages are built with the rosbags Jazzy typestore: one message per topic is serialized
by rosbags and the numeric fields of all the others are patched into copies of it with
numpy (:class:`Encoder`), which gives the same bytes as serializing each one, ~50x faster.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import params, topics
from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.cdrlayout import layout
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.writer import BagWriter

# the MCAP metadata record (and metadata.yaml custom_data prefix) of a run's provenance
RECORD = "arnnedvsc"
CUSTOM_PREFIX = "arnnedvsc."

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT_ARRAY = "std_msgs/msg/Float64MultiArray"
ODOMETRY = "nav_msgs/msg/Odometry"
PATH = "nav_msgs/msg/Path"


def package_version() -> str:
    """The installed package version (setup.py's), or ``unknown`` from a bare source tree."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("arnnedvsc_ros")
    except PackageNotFoundError:
        return "unknown"


def provenance(values: Mapping[str, Any], source: str, **extra: Any) -> dict[str, str]:
    """What every bag of a run carries: the full parameter set (a preset YAML, loadable by
    every node and by ``arnnedvsc sim --config``), the package version and where it came from."""
    out = {"parameters": params.to_preset(dict(values)), "package_version": package_version(),
           "source": source, "controller": str(values.get("controller.type", "")),
           topics.WIRE_KEY: topics.WIRE_VERSION}
    out.update({k: str(v) for k, v in extra.items()})
    return out


def store_provenance(bag: BagWriter, record: Mapping[str, str]) -> None:
    """Write ``record`` as the ``arnnedvsc`` MCAP metadata record (in every split file, so it
    survives a crash) and as ``arnnedvsc.*`` custom_data entries of metadata.yaml."""
    bag.set_metadata(RECORD, dict(record))
    for key, value in record.items():
        bag.set_custom_data(CUSTOM_PREFIX + key, value)


def _ns(stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(stamps_ns, dtype=np.int64)
    return (s // 1_000_000_000).astype(np.int32), (s % 1_000_000_000).astype(np.uint32)


class Encoder:
    """Serialize many messages of one fixed layout: a rosbags template, numeric slots patched.

    ``encode(n, {"header.stamp.sec": a, "velocity": b, ...})`` yields ``n`` CDR byte strings.
    Only numeric fields may vary (strings and sequence lengths come from the template).
    """

    def __init__(self, msgtype: str, template: object) -> None:
        self.msgtype = msgtype
        self.template = np.frombuffer(schema.typestore().serialize_cdr(template, msgtype),
                                      dtype=np.uint8)
        self.layout = layout(self.template.tobytes(), msgtype)

    def encode(self, n: int, fields: Mapping[str, np.ndarray]) -> Iterator[bytes]:
        buf = np.tile(self.template, (n, 1))
        for name, values in fields.items():
            slot = self.layout.slots[name]
            width = np.dtype(slot.dtype).itemsize * (1 if slot.count is None else slot.count)
            col = np.ascontiguousarray(np.asarray(values, dtype=slot.dtype).reshape(n, -1))
            buf[:, slot.offset:slot.offset + width] = col.view(np.uint8).reshape(n, width)
        for row in buf:
            yield row.tobytes()


def _types():
    return schema.typestore().types


def _header(frame: str = ""):
    T = _types()
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                    frame_id=frame)


def joint_state_encoder(names: tuple[str, ...] | list[str], *, position: bool = True,
                        velocity: bool = True, effort: bool = False, frame: str = "") -> Encoder:
    """JointState with ``names``; position (and velocity, effort) of the same length."""
    T = _types()
    k = len(names)
    empty = np.zeros(0)
    msg = T[JOINT_STATE](header=_header(frame), name=list(names),
                         position=np.zeros(k) if position else empty,
                         velocity=np.zeros(k) if velocity else empty,
                         effort=np.zeros(k) if effort else empty)
    return Encoder(JOINT_STATE, msg)


def odometry_encoder() -> Encoder:
    T = _types()
    vec = T["geometry_msgs/msg/Vector3"]
    pose = T["geometry_msgs/msg/PoseWithCovariance"](
        pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0,
                                                                             z=0.0),
                                         orientation=T["geometry_msgs/msg/Quaternion"](
                                             x=0.0, y=0.0, z=0.0, w=1.0)),
        covariance=np.zeros(36))
    twist = T["geometry_msgs/msg/TwistWithCovariance"](
        twist=T["geometry_msgs/msg/Twist"](linear=vec(x=0.0, y=0.0, z=0.0),
                                           angular=vec(x=0.0, y=0.0, z=0.0)),
        covariance=np.zeros(36))
    return Encoder(ODOMETRY, T[ODOMETRY](header=_header(topics.ODOM_FRAME),
                                         child_frame_id=topics.BASE_FRAME, pose=pose, twist=twist))


def float_array_encoder(label: str, size: int = 2) -> Encoder:
    T = _types()
    dims = [T["std_msgs/msg/MultiArrayDimension"](label=label, size=size, stride=size)] \
        if label is not None else []
    return Encoder(FLOAT_ARRAY, T[FLOAT_ARRAY](
        layout=T["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
        data=np.zeros(size)))


def encode_odometry(stamps: np.ndarray, pose: np.ndarray, twist: np.ndarray) -> Iterator[bytes]:
    """Odometry messages: pose (n, 3) [x, y, theta], twist (n, 2) [v, w]."""
    sec, nsec = _ns(stamps)
    pose = np.nan_to_num(np.asarray(pose, float), nan=0.0)
    return odometry_encoder().encode(len(stamps), {
        "header.stamp.sec": sec, "header.stamp.nanosec": nsec,
        "pose.pose.position.x": pose[:, 0], "pose.pose.position.y": pose[:, 1],
        "pose.pose.orientation.z": np.sin(0.5 * pose[:, 2]),
        "pose.pose.orientation.w": np.cos(0.5 * pose[:, 2]),
        "twist.twist.linear.x": twist[:, 0], "twist.twist.angular.z": twist[:, 1]})


def encode_answers(stamps: np.ndarray, u: np.ndarray) -> Iterator[bytes]:
    """motor_voltages [u_l, u_r] with the ``answers=<ns>`` label, as the controller sends them.

    The label's length changes with the number of digits, so one template per length."""
    stamps = np.asarray(stamps, dtype=np.int64)
    labels = [topics.answer_label(int(s)) for s in stamps]
    lengths = np.array([len(s) for s in labels])
    out: list[bytes | None] = [None] * len(stamps)
    for length in np.unique(lengths):
        rows = np.flatnonzero(lengths == length)
        enc = float_array_encoder("x" * int(length))
        start = enc.template.tobytes().index(b"x" * int(length))
        text = np.frombuffer("".join(labels[i] for i in rows).encode(), dtype=np.uint8)
        buf = np.tile(enc.template, (len(rows), 1))
        buf[:, start:start + int(length)] = text.reshape(len(rows), int(length))
        slot = enc.layout.slots["data"]
        buf[:, slot.offset:slot.offset + 16] = np.ascontiguousarray(
            u[rows], dtype="<f8").view(np.uint8).reshape(len(rows), 16)
        for i, row in zip(rows, buf, strict=True):
            out[i] = row.tobytes()
    return iter(out)  # type: ignore[arg-type]


def path_message(poses: np.ndarray, stamp_ns: int = 0) -> object:
    """nav_msgs/Path of (n, 3) poses in the odom frame, as the trajectory node publishes it."""
    T = _types()
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec,
                                                                             nanosec=nsec),
                                      frame_id=topics.ODOM_FRAME)
    items = []
    for x, y, th in np.nan_to_num(np.asarray(poses, float)):
        items.append(T["geometry_msgs/msg/PoseStamped"](
            header=header, pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(0.5 * th), w=math.cos(0.5 * th)))))
    return T[PATH](header=header, poses=items)


def reference_path(values: Mapping[str, Any]) -> np.ndarray | None:
    """The desired path the trajectory node publishes (one lap of a circle / figure eight)."""
    from arnnedvsc_ros import factory

    if factory.is_narma(values):
        return None
    ramp = values["reference.ramp_time"]
    if values["reference.shape"] in ("circle", "figure_eight"):
        duration = ramp + 2.0 * math.pi / values["reference.omega"]
    else:
        duration = ramp + 10.0
    return factory.build_reference(values).path(duration, 400)


def state_rows(trace) -> np.ndarray:
    """(steps, len(STATE_LABELS)) controller/state values of an offline trace."""
    n = len(trace.t)
    nan = np.full(n, math.nan)
    est = getattr(trace, "y_est", None)
    cols = {
        "s1": trace.s[:, 0], "s2": trace.s[:, 1], "s_norm": trace.s_norm,
        "sigma": trace.sigma, "xi": trace.xi, "learning": trace.learning.astype(float),
        "w1": trace.w_norms[:, 0], "w2": trace.w_norms[:, 1], "w3": trace.w_norms[:, 2],
        # the wheels in REP-103 order, as the controller publishes them
        "w4": trace.w_norms[:, 3], "u_l": trace.u[:, 1], "u_r": trace.u[:, 0],
        "u_eq_l": trace.u_eq[:, 1], "u_eq_r": trace.u_eq[:, 0],
        "u_sw_l": trace.u_sw[:, 1], "u_sw_r": trace.u_sw[:, 0],
        "saturated": trace.saturated.astype(float), "compute_us": nan,
        "y_v": trace.y[:, 0], "y_omega": trace.y[:, 1],
        "yd_v": trace.yd[:, 0], "yd_omega": trace.yd[:, 1], "held": np.zeros(n),
        "y_est_v": nan if est is None else est[:, 0],
        "y_est_omega": nan if est is None else est[:, 1],
    }
    return np.column_stack([cols[name] for name in topics.STATE_LABELS])


def write_trace(trace, values: Mapping[str, Any], path: str | Path, *,
                compression: str | None = None, split_size: int | None = None,
                progress: Callable[[int, int], None] | None = None) -> Path:
    """Write an offline run to the bag directory ``path`` (which must not exist)."""
    from arnnedvsc_ros import factory

    h = values["sample_time"]
    n = len(trace.t)
    stamps = np.array([topics.sample_stamp_ns(0, k, h) for k in range(n)], dtype=np.int64)
    sec, nsec = _ns(stamps)
    dmr = not factory.is_narma(values)
    streams: list[tuple[str, Iterator[bytes]]] = []
    if dmr:
        r, sep = values["dmr.wheel_radius"], values["dmr.wheel_separation"]
        rates = np.array([topics.wheel_rates(y, r, sep) for y in trace.y])
        angles = np.vstack([np.zeros((1, 2)), np.cumsum(rates[:-1] * h, axis=0)])
        names = (values["left_wheel_names"][0], values["right_wheel_names"][0])
        streams.append(("wheel_states", joint_state_encoder(names).encode(n, {
            "header.stamp.sec": sec, "header.stamp.nanosec": nsec,
            "position": angles, "velocity": rates})))
    streams.append(("motor_voltages", encode_answers(stamps, topics.wire_order(trace.u))))
    streams.append(("reference", encode_odometry(stamps, trace.pose_d, trace.yd)))
    if dmr:
        true_y = getattr(trace, "y_true", None)  # the true rates, where the run kept them
        twist = trace.y if true_y is None else np.where(np.isfinite(true_y), true_y, trace.y)
        streams.append((topics.GROUND_TRUTH, encode_odometry(stamps, trace.pose, twist)))
    streams.append(("controller/state", joint_state_encoder(
        topics.STATE_LABELS, velocity=False).encode(n, {
            "header.stamp.sec": sec, "header.stamp.nanosec": nsec,
            "position": state_rows(trace)})))
    types = {"wheel_states": JOINT_STATE, "motor_voltages": FLOAT_ARRAY, "reference": ODOMETRY,
             topics.GROUND_TRUTH: ODOMETRY, "controller/state": JOINT_STATE}
    div = getattr(trace, "divergence", None)
    record = provenance(values, "sim", wall_s=f"{trace.wall_s!r}", steps=n,
                        diverged="true" if div is not None else "false")
    # the recorder's disk reserve: a full disk ends the bag, complete, with what fit
    bag = BagWriter(path, compression=compression, split_size=split_size, reserve=True)
    k = 0
    try:
        store_provenance(bag, record)
        poses = reference_path(values)
        if poses is not None:
            bag.add_topic(topics.REFERENCE_PATH, PATH, transient_local=True, qos="latched")
            bag.write_msg(topics.REFERENCE_PATH, 0, path_message(poses))
        for topic, _ in streams:
            bag.add_topic(topic, types[topic])
        tick = max(1, n // 100)
        for k in range(n):
            if bag.disk_full:
                break
            ts = int(stamps[k])
            for topic, it in streams:
                bag.write(topic, ts, next(it))
            if progress is not None and k % tick == 0:
                progress(k, n)
        else:
            k = n
        full = bag.disk_full
        bag.close()
    except OSError as exc:  # the reserve did not cover it (or EIO, EFBIG): leave it to reindex
        bag.abandon()
        raise BagError(f"{path}: {(exc.strerror or str(exc)).lower()} after {k} of {n} "
                       f"samples; run `arnnedvsc bag reindex {path}` once there is space"
                       ) from None
    except BaseException:
        bag.close()  # what was written is still valid data
        raise
    if full:
        raise BagError(f"{path}: {full.lower()} after {k} of {n} samples; the bag is "
                       "complete with what fit")
    return Path(path)


__all__ = [
    "CUSTOM_PREFIX",
    "RECORD",
    "Encoder",
    "encode_answers",
    "encode_odometry",
    "joint_state_encoder",
    "package_version",
    "path_message",
    "provenance",
    "reference_path",
    "state_rows",
    "store_provenance",
    "write_trace",
]


def sim_bag(path: str | Path, trace, values: Mapping[str, Any],
            duration: float | None = None) -> int:
    """``arnnedvsc sim --bag DIR``: write the run; 0, or 1 with the reason on stderr."""
    import sys

    from arnnedvsc_ros.bag.errors import BagError

    v = dict(values)
    if duration is not None:
        v["sim.duration"] = float(duration)  # the recorded set must reproduce this run
    try:
        write_trace(trace, v, path)
    except BagError as exc:
        print(f"arnnedvsc sim: {exc}", file=sys.stderr)
        return 1
    print(f"wrote bag {path}")
    return 0
