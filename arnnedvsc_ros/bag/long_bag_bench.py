"""The long-bag benchmark: a synthetic 1-hour, 400 Hz run analysed by ``arnnedvsc analyze``.

``bag_benchmark()`` writes the bag with :class:`~arnnedvsc_ros.bag.writer.BagWriter` (the
five 400 Hz topics of a real-time run: wheel_states, motor_voltages, reference, odom and
controller/state, ~1.44 M messages each, plus 1 Hz diagnostics, the epoch and the path),
then runs the analysis (metrics, table, plots) in a fresh Python process and reports its
wall time, peak RSS (``resource.getrusage``, so the figure is the analysis alone, not the
generator) and throughput in messages per second.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from arnnedvsc_ros import params, topics
from arnnedvsc_ros.bag import simbag
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.progress import ProgressLine

RATE_HZ = 400
EPOCH_NS = 1_700_000_000_000_000_000


def _batch(k: np.ndarray, h: float, radius: float, omega: float, r: float, sep: float,
           rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The synthetic signals of the samples ``k``: a noisy circle run with its stamps, receive
    and answer times, wheel rates and controller/state rows."""
    m = len(k)
    t = k * h
    stamps = EPOCH_NS + np.round(k * h * 1e9).astype(np.int64)
    # receive times: the stamp plus a little transport jitter
    recv = stamps + 200_000 + rng.integers(0, 100_000, m)
    answer = recv + 300_000 + rng.integers(0, 200_000, m)
    ramp = np.clip(t / 3.0, 0.0, 1.0)
    yd = np.column_stack([radius * omega * ramp, omega * ramp])
    y = yd + rng.normal(0.0, 0.01, (m, 2))
    u = np.clip(4.0 * (yd - y) + 3.0, -24, 24) + rng.normal(0.0, 0.5, (m, 2))
    th = omega * t
    pose_d = np.column_stack([radius * np.sin(th), radius * (1 - np.cos(th)), th])
    pose = pose_d + rng.normal(0.0, 0.01, (m, 3))
    rates = np.column_stack([(y[:, 0] + 0.5 * sep * y[:, 1]) / r,
                             (y[:, 0] - 0.5 * sep * y[:, 1]) / r])
    state = np.zeros((m, len(topics.STATE_LABELS)))
    ix = topics.STATE_INDEX
    state[:, ix["s_norm"]] = np.abs(rng.normal(0.0, 0.3, m))
    state[:, ix["sigma"]] = np.clip(10 * (1.0 - state[:, ix["s_norm"]]), 0, 1)
    state[:, ix["learning"]] = state[:, ix["sigma"]] > 0
    for i in range(4):
        state[:, ix[f"w{i + 1}"]] = 1.0 + 0.1 * i + 1e-5 * k
    state[:, ix["u_l"]], state[:, ix["u_r"]] = u[:, 0], u[:, 1]
    state[:, ix["saturated"]] = np.any(np.abs(u) >= 24, axis=1)
    state[:, ix["compute_us"]] = 40.0 + rng.normal(0.0, 3.0, m)
    state[:, ix["y_v"]], state[:, ix["y_omega"]] = y[:, 0], y[:, 1]
    state[:, ix["yd_v"]], state[:, ix["yd_omega"]] = yd[:, 0], yd[:, 1]
    return {"t": t, "stamps": stamps, "recv": recv, "answer": answer, "yd": yd, "y": y,
            "u": u, "pose_d": pose_d, "pose": pose, "rates": rates, "state": state}


def write_synthetic(path: str | Path, duration_s: float = 3600.0, *, batch: int = 20_000,
                    seed: int = 0, progress: bool = False) -> int:
    """A real-time-like run of ``duration_s`` at 400 Hz; returns the message count."""
    values = params.defaults()
    h = values["sample_time"]
    n = round(duration_s * RATE_HZ)
    r, sep = values["dmr.wheel_radius"], values["dmr.wheel_separation"]
    radius, omega = values["reference.radius"], values["reference.omega"]
    rng = np.random.default_rng(seed)
    line = ProgressLine() if progress else None
    enc_ws = simbag.joint_state_encoder(topics.JOINTS, effort=True)
    enc_cs = simbag.joint_state_encoder(topics.STATE_LABELS, velocity=False)
    enc_mv = simbag.float_array_encoder(topics.answer_label(EPOCH_NS))  # constant label length
    label_at = enc_mv.template.tobytes().index(topics.answer_label(EPOCH_NS).encode())
    with BagWriter(path) as bag:
        simbag.store_provenance(bag, simbag.provenance(values, "synthetic benchmark"))
        bag.add_topic(topics.REFERENCE_PATH, simbag.PATH, transient_local=True, qos="latched")
        bag.write_msg(topics.REFERENCE_PATH, EPOCH_NS, simbag.path_message(
            simbag.reference_path(values), EPOCH_NS))
        bag.add_topic(topics.EPOCH, "std_msgs/msg/Header", qos="latched")
        T = simbag.schema.typestore().types
        bag.write_msg(topics.EPOCH, EPOCH_NS, T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=EPOCH_NS // 10**9, nanosec=0),
            frame_id=topics.ODOM_FRAME))
        for topic, kind in (("wheel_states", simbag.JOINT_STATE),
                            ("motor_voltages", simbag.FLOAT_ARRAY),
                            ("reference", simbag.ODOMETRY), ("odom", simbag.ODOMETRY),
                            ("controller/state", simbag.JOINT_STATE),
                            (topics.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray")):
            bag.add_topic(topic, kind)
        diag = T["diagnostic_msgs/msg/DiagnosticArray"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=0, nanosec=0), frame_id=""),
            status=[T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=b"\x00"[0], name="/plant_simulator", message="running",
                hardware_id="arnnedvsc_sim", values=[])])
        write = bag.write
        for start in range(0, n, batch):
            k = np.arange(start, min(start + batch, n))
            m = len(k)
            b = _batch(k, h, radius, omega, r, sep, rng)
            stamps, recv, answer, y, yd, u, state = (b[x] for x in (
                "stamps", "recv", "answer", "y", "yd", "u", "state"))
            sec, nsec = simbag._ns(stamps)
            ws = enc_ws.encode(m, {"header.stamp.sec": sec, "header.stamp.nanosec": nsec,
                                   "position": b["rates"] * b["t"][:, None],
                                   "velocity": b["rates"], "effort": u * 0.9})
            cs = enc_cs.encode(m, {"header.stamp.sec": sec, "header.stamp.nanosec": nsec,
                                   "position": state})
            rf = simbag.encode_odometry(stamps, b["pose_d"], yd)
            od = simbag.encode_odometry(stamps, b["pose"], y)
            mvb = np.tile(enc_mv.template, (m, 1))
            digits = np.frombuffer("".join(topics.answer_label(int(s)) for s in stamps).encode(),
                                   dtype=np.uint8).reshape(m, -1)
            mvb[:, label_at:label_at + digits.shape[1]] = digits
            slot = enc_mv.layout.slots["data"]
            mvb[:, slot.offset:slot.offset + 16] = np.ascontiguousarray(
                u, dtype="<f8").view(np.uint8).reshape(m, 16)
            for i in range(m):
                ts = int(recv[i])
                write("wheel_states", ts, next(ws))
                write("odom", ts, next(od))
                a = int(answer[i])
                write("motor_voltages", a, mvb[i].tobytes())
                write("controller/state", a, next(cs))
                write("reference", ts - 50_000_000, next(rf))  # sent ahead (20 samples)
                if int(k[i]) % RATE_HZ == 0:
                    write(topics.DIAGNOSTICS, ts, simbag.schema.typestore().serialize_cdr(
                        diag, "diagnostic_msgs/msg/DiagnosticArray"))
            if line is not None:
                line.show(f"  writing the synthetic bag: {100 * (start + m) / n:5.1f} %")
        if line is not None:
            line.end("  wrote the synthetic bag")
        return bag.message_count


_ANALYZE = """
import json, resource, sys, time
t0 = time.perf_counter()
from arnnedvsc_ros.analysis.batch import analyze
metrics, errors = analyze([sys.argv[1]], sys.argv[2], progress=True, echo=lambda *a: None)
wall = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({"wall": wall, "rss_mb": rss, "errors": errors,
                  "steps": next(iter(metrics.values()))["steps"] if metrics else 0}))
"""


def analyze_in_subprocess(bag: Path, out: Path) -> dict:
    """Wall time (imports included) and peak RSS of ``analyze`` on ``bag``, in a new process."""
    proc = subprocess.run([sys.executable, "-c", _ANALYZE, str(bag), str(out)],
                          stdout=subprocess.PIPE, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"analyze failed (exit {proc.returncode})")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def bag_benchmark(duration_s: float = 3600.0, keep: str | Path | None = None) -> dict[str, float]:
    """``analyze_1h_wall_s``, ``analyze_1h_peak_rss_mb``, ``analyze_1h_msgs_per_s`` (and the
    generator's time) for a synthetic ``duration_s`` bag (1 hour by default)."""
    tmp = Path(tempfile.mkdtemp(prefix="arnnedvsc_bagbench_"))
    try:
        bag = Path(keep) if keep is not None else tmp / "run_1h"
        print(f"  writing a synthetic {duration_s:g} s, 400 Hz bag ...", file=sys.stderr,
              flush=True)
        t0 = time.perf_counter()
        if not bag.exists():
            count = write_synthetic(bag, duration_s, progress=True)
        else:
            from arnnedvsc_ros.bag.reader import bag_info

            count = bag_info(bag).message_count
        gen = time.perf_counter() - t0
        print("  analysing it in a fresh process ...", file=sys.stderr, flush=True)
        res = analyze_in_subprocess(bag, tmp / "analysis")
        if res["errors"]:
            raise RuntimeError("; ".join(res["errors"]))
        return {"bag_1h_messages": float(count), "bag_1h_write_s": gen,
                "analyze_1h_wall_s": res["wall"], "analyze_1h_peak_rss_mb": res["rss_mb"],
                "analyze_1h_msgs_per_s": count / res["wall"] if res["wall"] > 0 else math.nan}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
