"""controller: ARNNEDVSC (or DVSC) on the wheel states and the reference, once per sample.

Each ``wheel_states`` message is one sample k: [v, w] is recovered from the wheel rates
(``wire.body_rates``; REP-103, the joints named by ``left_wheel_names`` and
``right_wheel_names``), Y_d(k..k+p+1) is looked up among the buffered ``reference`` samples
(exactly by stamp when they lie on the plant's grid, else interpolated), the law steps, and
``motor_voltages`` answers with the state's stamp in its layout label. Internals go to
``controller/state`` (JointState, name = ``wire.STATE_LABELS``).

Safety: malformed, non-finite or physically implausible messages (a speed beyond
``params.plausible_body_rates``) are dropped and counted; so is a message whose stamp does not
fit the current run (see ``_state_misfit`` / ``_reference_fits``), which never resets
anything: a new run is told by the plant's epoch (``plant/epoch``) alone. If the law's state
goes non-finite anyway, the law is reset, logged and counted (``law_resets``), and the next
sample is computed from rest. A law that goes non-finite again within RECOVERY_S of computed
samples after its reset is not recovering: /diagnostics says ERROR (``law_failing`` 1) until it
has run RECOVERY_S clean. Messages the middleware reports lost are counted
(``lost_states``, ``lost_references``). Without a usable
reference the last voltage is held for ``controller.input_timeout``, then 0 V; without
states for that long (real time) 0 V is published; an exception of the law (e.g. a singular
input gain) is logged and answered with 0 V. No callback raises.

Lock-step: a state whose reference samples have not arrived yet waits for them; nothing is
published unasked, since the plant takes any command as the answer to its current sample.

Real time: only the newest state matters. If states queued up behind a slow callback, the
older ones are skipped (``skipped_states``) and the newest one is answered, so one hiccup
does not turn into a backlog of late answers. The law still steps through the skipped ones
first, unanswered (``caught_up``): its histories and internal model stay on the plant's
sample grid. Stepped once for three samples, the robot loop's model fell two samples behind
the plant and the next command jumped by 2.0-2.8 V (a 13 ms stall in the ramp); caught up,
0.37 V. ``motor_voltages`` goes out first; the
``controller/state`` message (reused, only stamp and values set) after it.

With ``timing.compute_delay`` 1 the law predicts one more step (the command computed from
Y(k) acts from k+1): it needs Y_d(k..k+p+1) with p one larger.

Overload (``controller.hold_recovery``, real time): a state more than
``plant.command_timeout`` after the last answered one means the driver held the robot at
0 V; those samples are not replayed through the law, which restarts from the measured state,
and the path's reading follows the robot while it was held (core/hold_recovery.py).

The parts without rclpy: the reference buffer (nodes/reference_buffer.py), the plausibility
filter (nodes/input_filter.py), the hold/zero policy (nodes/hold_policy.py); live parameter
changes go through ``factory.apply_live``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.hold_recovery import NO_REFERENCE, HoldRecovery
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    RECORD_QOS,
    STATE_QOS,
    drain,
    end_with_plant,
    guard_of,
    hot,
    main_of,
    publisher,
    realtime_priority,
    reference_qos,
    refuse_if_shared,
    status,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.cdr import odometry_rates
from arnnedvsc_ros.nodes.hold_policy import HoldPolicy
from arnnedvsc_ros.nodes.input_filter import InputFilter
from arnnedvsc_ros.nodes.reference_buffer import CAPACITY, ReferenceBuffer
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare, require_dmr, seconds_ns

# Real time: a state stamped later than now + this is a forgery (the plant stamps a sample
# when it is due, and delivery only makes it older).
STATE_AHEAD_NS = 25_000_000
# A reference this far ahead of the newest known time is not one the trajectory sends
# (it runs wire.REFERENCE_LEAD samples ahead, at most trajectory.MAX_BURST in one go).
REFERENCE_AHEAD_NS = 2_000_000_000
# The inputs are read KEEP_ALL (a reliable reader then never overwrites a message unseen:
# Fast DDS reports a writer's drops as lost messages, but not a KEEP_LAST reader's own
# overwrites), so a flood is either taken and counted here or counted as lost. Real time
# still answers only the newest state (the rest are skipped or dropped, each counted);
# lock-step has one state in flight. Measured with 10,000 forged states: counted + lost =
# 10,070 (the surplus: the plant's own states the flood pushed out).
INPUT_DEPTH = 1000
# a law reset again within this much of computed samples after its last one is not recovering
RECOVERY_S = 1.0


class Controller(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        validate_run_set(self)
        values = declare(self, params.CTRL)
        require_dmr(values, "controller")
        # auto (-1) resolved for the law; the parameter itself keeps its declared value (a
        # `ros2 param load` of a dump must find it unchanged)
        delay = params.compute_delay_of(values, ros=True)
        self.h = values["sample_time"]
        self.lockstep = values["timing.mode"] == "lockstep"
        self.kind = values["controller.type"]
        self.law = factory.build_controller({**values, "timing.compute_delay": delay})
        # compile/load the kernels before the loop starts (a compile says so)
        factory.prime(self.law, self.get_logger().info, "controller")
        self.offs = self.law.sample_offsets()
        self.filter = InputFilter(values)
        self.hold = HoldPolicy(seconds_ns(values["controller.input_timeout"]))
        self.live = LiveParameters(self, values, self._apply_params)
        self.refs = ReferenceBuffer(self.h)
        # a paused path is read at most this far back: well inside what the buffer keeps
        self.rec = HoldRecovery(self.law, self.h, values["plant.command_timeout"],
                                values["controller.resume_time"],
                                values["controller.hold_recovery"] and not self.lockstep,
                                max_lag=0.8 * CAPACITY * self.h)
        self._pending: tuple[int, np.ndarray] | None = None  # lock-step: state awaiting refs
        self._last_stamp = -1
        self._last_answer: Float64MultiArray | None = None
        self._last_state_rx: int | None = None
        self.u = np.zeros(2)
        # counters for /diagnostics
        self.computed = self.zeroed = self.errors = 0
        self.dropped_states = self.dropped_refs = self.old_states = self.resent = 0
        self.skipped_states = 0
        self.caught_up = 0
        self._caught_up_ns = -1
        self.misstamped_states = self.misstamped_refs = 0
        self.lost_states = self.lost_refs = 0
        self.law_resets = self.runs = 0
        self.repeat_resets = 0  # resets within RECOVERY_S of computed samples of the last one
        self.law_failing = False
        self._since_reset: int | None = None  # samples computed since the last reset
        self._epoch: int | None = None  # the plant's current run, from plant/epoch
        self._misfit_logged: set[str] = set()
        self._reset_logged_ns = 0
        self.compute_us: list[float] = []
        # reused messages: building them is a good part of a step's Python time
        self._cmd = Float64MultiArray()
        self._cmd_dim = MultiArrayDimension(label="", size=2, stride=2)
        self._cmd.layout.dim = [self._cmd_dim]
        self._st = JointState()
        self._st.name = list(wire.STATE_LABELS)

        # a deep writer (the plant reads shallow): a recorder that lags loses nothing
        self.cmd_pub = publisher(self, Float64MultiArray, wire.MOTOR_VOLTAGES, RECORD_QOS)
        self.state_pub = publisher(self, JointState, wire.CONTROLLER_STATE, RECORD_QOS)
        self.diag_pub = publisher(self, DiagnosticArray, wire.DIAGNOSTICS, 10)
        self.state_sub = hot(subscription(self, JointState, wire.WHEEL_STATES, self._on_state,
                                          _deeper(STATE_QOS), message_lost=self._lost_states))
        # raw: the stamp and two rates read in place (nodes/cdr.py), not a whole Odometry
        self.ref_sub = subscription(self, Odometry, wire.REFERENCE, self._on_reference,
                                    _deeper(reference_qos(wire.REFERENCE_DEPTH)),
                                    message_lost=self._lost_refs, raw=True)
        guard_of(self).on_epoch(self._on_epoch)  # the plant's epochs only (plant_guard)
        if self.lockstep:
            hot(self.ref_sub)  # the plant may be waiting for a state that waits for these
        # real time: the reference is 40 samples ahead; its bursts are taken right after an
        # answer (LeanExecutor's cold path), not between a state and its answer
        steady = steady_clock()
        if not self.lockstep:
            self.create_timer(min(0.01, values["controller.input_timeout"] / 2.0),
                              self._watchdog, clock=steady)
        self.create_timer(1.0, self._diagnostics, clock=steady)
        end_with_plant(self)
        realtime_priority(self, values["timing.realtime_priority"], values["timing.mode"])
        self.get_logger().info(f"{self.kind} ({values['controller.mode']}), "
                               f"{values['timing.mode']}, h = {self.h * 1e3:g} ms")

    # --- parameters -----------------------------------------------------------------------------
    def _apply_params(self, values: dict, changed: set[str]) -> None:
        """Applied between two callbacks, i.e. from the next step on."""
        factory.apply_live(self.law, values, changed)
        self.hold.timeout_ns = seconds_ns(values["controller.input_timeout"])
        self.filter.update(values)

    # --- inputs ---------------------------------------------------------------------------------
    def _on_reference(self, msg: bytes) -> None:
        self._add_reference(msg)
        # samples come in bursts: take the rest of the burst now, not one wake-up each
        drain(self.ref_sub, self._add_reference)
        if self._pending is not None:
            self._try_compute()

    def _lost_states(self, n: int) -> None:
        self.lost_states += n

    def _lost_refs(self, n: int) -> None:
        self.lost_refs += n

    def _on_epoch(self, msg: Header) -> None:
        """plant/epoch: published once per run of the plant. Any after the first is a new run:
        the law starts from rest, and the samples of the old run go."""
        ns = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        if self._epoch is not None:
            self.runs += 1
            self.law.reset()
            self.rec.reset()
            self._since_reset, self.law_failing = None, False  # a new run starts clean
            self._last_stamp, self._last_answer, self._pending = -1, None, None
            self._caught_up_ns = -1
            keep = ns > self._epoch  # real time: a later epoch; lock-step: 0 again
            self.refs.keep_from(ns if keep else None)
            self.get_logger().info(f"a new run of the plant (epoch {ns * 1e-9:.3f} s): "
                                   "the law starts from rest")
        self._epoch = ns

    def _reference_fits(self, ns: int) -> bool:
        """A reference sample of the current run: on its sample grid from its epoch on (the
        trajectory stamps every sample so), and not far ahead."""
        if self._epoch is not None and (ns < self._epoch or not self._on_grid(ns)):
            return False
        if self.lockstep:  # sim time: /clock (0 before the first) or the newest state
            base = max(self.get_clock().now().nanoseconds, self._last_stamp)
        else:
            base = time.time_ns()  # real time: the ROS clock is system time
        return base <= 0 or ns <= base + REFERENCE_AHEAD_NS

    def _add_reference(self, raw: bytes) -> None:
        got = odometry_rates(raw)
        if got is None:  # not little-endian CDR: the ordinary decoding
            msg = deserialize_message(raw, Odometry)
            got = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                   msg.twist.twist.linear.x, msg.twist.twist.angular.z)
        ns, v, w = got
        if not self.filter.reference_ok(v, w):
            self.dropped_refs += 1
            return
        if not self._reference_fits(ns) or not self.refs.add(ns, v, w):
            self.misstamped_refs += 1  # not this run's, or older than the whole buffer

    def _on_grid(self, ns: int) -> bool:
        """ns is epoch + k h for some k, by the formula every node stamps with."""
        k = round((ns - self._epoch) / (self.h * 1e9))
        return wire.sample_stamp_ns(self._epoch, k, self.h) == ns

    def _state_misfit(self, ns: int) -> str | None:
        """Why a state's stamp does not fit the current run (None: it fits). Such a state is
        dropped and counted; it never resets anything."""
        if self._epoch is not None:
            if ns < self._epoch:
                return "stamped before the run's epoch"
            if not self._on_grid(ns):
                return "stamped off the run's sample grid"
        if self.lockstep:
            # the plant sends sample k+1 only after the answer to k: the next one, or the
            # same again (a re-send), or the first this controller sees
            last = self._last_stamp
            if last >= 0 and ns > last and abs(ns - last - round(self.h * 1e9)) > 1:
                return "not the sample after the last one answered"
        elif ns > time.time_ns() + STATE_AHEAD_NS:  # real time: the ROS clock is system time
            return "stamped in the future"
        return None

    def _usable(self, msg: JointState) -> tuple[int, np.ndarray] | None:
        """(stamp, [v, w]) of a state the law may take; None (counted) if it is malformed,
        implausible or stamped outside the current run."""
        y = self.filter.state(msg.name, msg.velocity)
        if y is None:
            self.dropped_states += 1
            return None
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        why = self._state_misfit(ns)
        if why is not None:
            self.misstamped_states += 1
            if why not in self._misfit_logged:  # once per reason: a flood must not flood /rosout
                self._misfit_logged.add(why)
                self.get_logger().warning(f"wheel_states {why} ({ns} ns): dropped (counted "
                                          "in misstamped_states)")
            return None
        return ns, y

    def _on_state(self, msg: JointState) -> None:
        refuse_if_shared(self, self.cmd_pub)  # before the first answer: a second controller?
        got = self._usable(msg)
        if not self.lockstep:
            # real time: answer the newest usable state; older ones still queued are stale
            # (skipped), unusable ones are dropped and counted
            skipped = []
            newer = _take_newest(self.state_sub)
            while newer is not None:
                got_new = self._usable(newer)
                if got_new is not None:
                    if got is not None:
                        self.skipped_states += 1
                        skipped.append(got)
                    got = got_new
                newer = _take_newest(self.state_sub)
            for old_ns, old_y in skipped:
                self._catch_up(old_ns, old_y)
        if got is None:
            return
        ns, y = got
        if ns <= self._last_stamp:
            if ns == self._last_stamp and self._last_answer is not None and self.lockstep:
                # the plant re-sent a sample whose answer it missed: answer the same again
                self.resent += 1
                self.cmd_pub.publish(self._last_answer)
                return
            self.old_states += 1
            return
        self._last_state_rx = time.monotonic_ns()
        self._pending = (ns, y)
        self._try_compute()

    # --- the step -------------------------------------------------------------------------------
    def _k_of(self, ns: int) -> int:
        """The sample index of a stamp (since the run's epoch)."""
        return round((ns - (self._epoch or 0)) / (self.h * 1e9))

    def _rows_at(self, ns: int, k: int):
        """For HoldRecovery: Y_d at reference times [s], relative to the state's stamp ns =
        sample k (exactly the stored samples on the path's own time)."""
        t_k = k * self.h

        def rows(times: np.ndarray) -> np.ndarray | None:
            if abs(times[0] - t_k) < 1e-12 and self.rec.pace.sigma == 1.0:
                return self.refs.rows(ns, len(times))
            return self.refs.at([ns + round((t - t_k) * 1e9) for t in times])
        return rows

    def _try_compute(self) -> None:
        ns, y = self._pending
        now = time.monotonic_ns()
        t0 = time.perf_counter()
        out = self._step_law(ns, y, answer=True)
        if out is NO_REFERENCE:
            if self.lockstep:
                return  # wait for the reference samples; the plant waits for us
            self._pending = None
            self._hold(ns, now, "no reference for the state's time")
            return
        self._pending = None
        yd = self.rec.last_yd
        if out is FAILED:
            self.zeroed += 1
            self._answer(ns, np.zeros(2), None, y, None if yd is None else yd[0],
                         (time.perf_counter() - t0) * 1e6)
            return
        u = out.u
        dt_us = (time.perf_counter() - t0) * 1e6
        self.compute_us.append(dt_us)
        if len(self.compute_us) > 100_000:
            del self.compute_us[:50_000]
        self.computed += 1
        self.hold.good(now)
        self._answer(ns, u, out, y, yd[0], dt_us)

    def _catch_up(self, ns: int, y: np.ndarray) -> None:
        """Real time: step the law on a skipped state (oldest first), unanswered."""
        if ns <= self._last_stamp or ns <= self._caught_up_ns:
            return
        out = self._step_law(ns, y, answer=False)
        self._caught_up_ns = ns
        if out is not NO_REFERENCE and out is not FAILED and out is not None:
            self.caught_up += 1

    def _step_law(self, ns: int, y: np.ndarray, answer: bool):
        """Sample ns through HoldRecovery: the law's output; None if it coasted (the robot
        held); NO_REFERENCE; FAILED (the law reset, said and counted) if it raised or its
        output is not finite."""
        k = self._k_of(ns)
        try:
            out = self.rec.sample(k, y, self._rows_at(ns, k), answer)
            if out is None or out is NO_REFERENCE:
                return out
            bad = _non_finite(out)
        except Exception as exc:
            bad = f"{type(exc).__name__}: {exc}"
        if bad is not None:
            self._reset_law(bad)
            return FAILED
        if self._since_reset is not None:
            self._since_reset += 1
            if self._since_reset >= RECOVERY_S / self.h:
                self.law_failing = False
        return out

    def _reset_law(self, why: str) -> None:
        """The law failed or its state is no longer finite: it must not stay poisoned. Reset it
        (the next sample starts from rest), say so (at most once a second) and count it."""
        self.errors += 1
        self.law_resets += 1
        self.law.reset()
        after = self._since_reset
        again = after is not None and after < RECOVERY_S / self.h
        news = again and not self.law_failing  # said at once, whatever the throttle
        if again:
            self.repeat_resets += 1
            self.law_failing = True
        self._since_reset = 0
        now = time.monotonic_ns()
        if news or now - self._reset_logged_ns > 1_000_000_000:
            self._reset_logged_ns = now
            self.get_logger().error(
                f"control law failed ({why}): law reset, 0 V for this sample, resuming "
                f"(law_resets {self.law_resets})" + (
                    f"; non-finite again {after} samples after its last reset: not "
                    "recovering" if again else ""))

    def _hold(self, ns: int, now: int, why: str) -> None:
        """Real time, no usable input: the last voltage for input_timeout, then 0 V."""
        u, news = self.hold.command(now, self.u)
        if news:
            self.get_logger().warning(f"{why} for {self.hold.timeout_ns * 1e-6:.0f} ms: 0 V")
        self._answer(ns, u, None, None, None, 0.0, held=True)

    def _answer(self, ns: int, u, out, y, yd, compute_us: float,
                held: bool = False) -> None:
        # the command first: the plant waits for it; the rest is for recorders. On the wire
        # (command and controller/state) in REP-103 order; the law's u is in core's
        u0, u1 = wire.wire_order((float(u[0]), float(u[1])))  # the robot's left, right
        cmd = self._cmd
        self._cmd_dim.label = wire.answer_label(ns)
        cmd.data = [u0, u1]
        self.cmd_pub.publish(cmd)
        self.u = np.array([float(u[0]), float(u[1])])
        self._last_stamp, self._last_answer = ns, cmd
        st = self._st
        st.header.stamp.sec, st.header.stamp.nanosec = wire.split_ns(ns)
        nan = math.nan
        if out is not None:
            s = out.s
            w = out.w_norms
            vals = [s[0], s[1], out.s_norm, out.sigma, out.xi, float(out.learning),
                    w[0], w[1], w[2], w[3], u0, u1, *wire.wire_order(list(out.u_eq)),
                    *wire.wire_order(list(out.u_sw)), float(out.saturated)]
        else:
            vals = [nan] * 10 + [u0, u1] + [nan] * 4 + [0.0]
        vals += [compute_us,
                 y[0] if y is not None else nan, y[1] if y is not None else nan,
                 yd[0] if yd is not None else nan, yd[1] if yd is not None else nan,
                 float(held)]
        est = getattr(self.law, "estimate", None) if out is not None else None
        vals += [nan, nan] if est is None else [est[0], est[1]]
        st.position = list(map(float, vals))
        self.state_pub.publish(st)

    def _watchdog(self) -> None:
        """Real time: no state for input_timeout -> 0 V (the plant may be fine, the link not)."""
        now = time.monotonic_ns()
        if not self.hold.stale(self._last_state_rx, now):
            return
        if self.run_over:
            return  # the plant has finished: no states are due
        if not np.any(self.u):
            return  # already at 0 V: the plant's own timeout keeps it there
        self.zeroed += 1
        if not self.hold.stale_said:
            self.hold.stale_said = True
            self.get_logger().warning(f"no wheel_states for {self.hold.timeout_ns * 1e-6:.0f} ms: "
                                      "0 V")
        self.u = np.zeros(2)
        cmd = Float64MultiArray()
        cmd.data = [0.0, 0.0]
        self.cmd_pub.publish(cmd)

    def _diagnostics(self) -> None:
        cu = np.asarray(self.compute_us[-4000:])
        vals = {
            "computed": self.computed, "held": self.hold.held,
            "zeroed": self.zeroed + self.hold.zeroed,
            "errors": self.errors, "dropped_states": self.dropped_states,
            "dropped_references": self.dropped_refs, "old_states": self.old_states,
            "resent": self.resent, "interpolated": self.refs.interpolated,
            "holds": self.rec.holds, "held_samples": self.rec.held_samples,
            "hold_restarts": self.rec.restarts, "reference_lag_s": self.rec.pace.lag,
            "skipped_states": self.skipped_states, "caught_up": self.caught_up,
            "misstamped_states": self.misstamped_states,
            "misstamped_references": self.misstamped_refs,
            "lost_states": self.lost_states, "lost_references": self.lost_refs,
            "law_resets": self.law_resets, "repeat_resets": self.repeat_resets,
            "law_failing": int(self.law_failing), "runs": self.runs,
            "waiting_for_reference": int(self._pending is not None),
            "compute_p50_us": float(np.percentile(cu, 50)) if cu.size else math.nan,
            "compute_p99_us": float(np.percentile(cu, 99)) if cu.size else math.nan,
            "u_l": float(self.u[1]), "u_r": float(self.u[0]),  # REP-103 order
            "rejected_parameter_changes": self.live.rejected,
            "accepted_parameter_changes": self.live.accepted,
            **guard_of(self).counts(),
        }
        level = DiagnosticStatus.WARN if (self.errors or vals["zeroed"] or self.law_resets) \
            else DiagnosticStatus.OK
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        msg = self.kind if not self.law_resets else \
            f"{self.kind}: law reset {self.law_resets}x after a non-finite state"
        if self.law_failing:
            level = DiagnosticStatus.ERROR
            msg = (f"{self.kind}: the law keeps diverging: non-finite again within "
                   f"{RECOVERY_S:g} s of its reset ({self.repeat_resets}x; law reset "
                   f"{self.law_resets}x)")
        arr.status = [status(self, msg, vals, level)]
        self.diag_pub.publish(arr)


FAILED = object()  # _step_law: the law failed and was reset


def _deeper(qos: QoSProfile) -> QoSProfile:
    """``qos`` read KEEP_ALL (see INPUT_DEPTH); it matches the same writers."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=INPUT_DEPTH,
                      reliability=qos.reliability, durability=qos.durability)


def _non_finite(out) -> str | None:
    """What in a step's output is not finite (the law's state shows in S, U_eq and the
    weight norms; U alone may look fine after saturation)."""
    for name in ("u", "u_eq", "s", "w_norms"):
        a = np.asarray(getattr(out, name), dtype=float)
        if not np.all(np.isfinite(a)):
            return f"non-finite {name} {a.tolist()}"
    if len(out.u) != 2:
        return f"command of length {len(out.u)}"
    return None


def _take_newest(sub):
    """One more message already queued on ``sub`` (None if there is none)."""
    try:
        with sub.handle:
            got = sub.handle.take_message(sub.msg_type, sub.raw)
    except Exception:
        return None
    return None if got is None else got[0]


main = main_of(Controller)

if __name__ == "__main__":
    main()
