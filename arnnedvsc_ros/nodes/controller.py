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
and the path's reading follows the robot while it was held (core/loops/hold_recovery.py).

The parts without rclpy: the reference buffer (nodes/reference_buffer.py), the plausibility
filter (nodes/input_filter.py), the hold/zero policy (nodes/hold_policy.py), the stamp checks
(nodes/run_stamps.py), the law's failure guard (nodes/law_guard.py), the controller/state
values (nodes/controller_state.py); the counters and /diagnostics are
nodes/controller_diagnostics.py, the input QoS nodes/input_queue.py; live parameter changes
go through ``factory.apply_live``.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.core.loops.hold_recovery import NO_REFERENCE, HoldRecovery
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    RECORD_QOS,
    STATE_QOS,
    deserialized,
    drain,
    end_with_plant,
    guard_of,
    hot,
    main_of,
    publisher,
    realtime_priority,
    reference_qos,
    refuse_if_shared,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.cdr import (
    JointStateBytes,
    JointStateReader,
    float64_multi_array,
    odometry_rates,
)
from arnnedvsc_ros.nodes.controller_diagnostics import ControllerDiagnostics
from arnnedvsc_ros.nodes.controller_state import state_values
from arnnedvsc_ros.nodes.hold_policy import HoldPolicy
from arnnedvsc_ros.nodes.input_filter import InputFilter
from arnnedvsc_ros.nodes.input_queue import deeper, take_newest
from arnnedvsc_ros.nodes.law_guard import FAILED, LawGuard
from arnnedvsc_ros.nodes.reference_buffer import CAPACITY, ReferenceBuffer
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare, require_dmr, seconds_ns
from arnnedvsc_ros.nodes.run_stamps import RunStamps


class Controller(ControllerDiagnostics, LawGuard, RunStamps, Node):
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
        warmup.prime(self.law, self.get_logger().info, "controller")
        self.offs = self.law.sample_offsets()
        self.filter = InputFilter(values)
        self._state_reader = JointStateReader(self.filter.joints)  # the plant's layout, fast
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
        self._last_answer: bytes | None = None  # serialized motor_voltages
        self._last_state_rx: int | None = None
        self.u = np.zeros(2)
        self._caught_up_ns = -1
        self._init_counters()
        self.law_failing = False
        self._since_reset: int | None = None  # samples computed since the last reset
        self._epoch: int | None = None  # the plant's current run, from plant/epoch
        self._misfit_logged: set[str] = set()
        self._reset_logged_ns = 0
        # serialized in place (nodes/cdr.py): building message objects was a good part of a
        # step's Python time
        self._st = JointStateBytes(list(wire.STATE_LABELS), len(wire.STATE_LABELS))

        # a deep writer (the plant reads shallow): a recorder that lags loses nothing
        self.cmd_pub = publisher(self, Float64MultiArray, wire.MOTOR_VOLTAGES, RECORD_QOS)
        self.state_pub = publisher(self, JointState, wire.CONTROLLER_STATE, RECORD_QOS)
        self.diag_pub = publisher(self, DiagnosticArray, wire.DIAGNOSTICS, 10)
        # raw: stamps, names and rates read in place (nodes/cdr.py), not whole messages
        self.state_sub = hot(subscription(self, JointState, wire.WHEEL_STATES, self._on_state,
                                          deeper(STATE_QOS), message_lost=self._lost_states,
                                          raw=True))
        self.ref_sub = subscription(self, Odometry, wire.REFERENCE, self._on_reference,
                                    deeper(reference_qos(wire.REFERENCE_DEPTH)),
                                    message_lost=self._lost_refs, raw=True)
        guard_of(self).on_epoch(self._on_epoch)  # the plant's epochs only (plant_guard)
        if self.lockstep:
            hot(self.ref_sub)  # the plant may be waiting for a state that waits for these
        # real time: the reference is 40 samples ahead; its bursts are taken after the state
        # subscription (LeanExecutor serves hot entities first), not between a state and its
        # answer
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

    def _usable(self, raw: bytes) -> tuple[int, np.ndarray] | None:
        """(stamp, [v, w]) of a serialized state the law may take; None (counted) if it is
        malformed, implausible or stamped outside the current run."""
        got = self._state_reader.read(raw)
        if got is None:  # not little-endian CDR: the ordinary decoding
            msg = deserialized(raw, JointState)
            got = None if msg is None else (
                msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg.name,
                msg.velocity)
        y = None if got is None else self.filter.state(got[1], got[2])
        if y is None:
            self.dropped_states += 1
            return None
        ns = got[0]
        why = self._state_misfit(ns)
        if why is not None:
            self.misstamped_states += 1
            if why not in self._misfit_logged:  # once per reason: a flood must not flood /rosout
                self._misfit_logged.add(why)
                self.get_logger().warning(f"wheel_states {why} ({ns} ns): dropped (counted "
                                          "in misstamped_states)")
            return None
        return ns, y

    def _on_state(self, raw: bytes) -> None:
        refuse_if_shared(self, self.cmd_pub)  # before the first answer: a second controller?
        got = self._usable(raw)
        if not self.lockstep:
            # real time: answer the newest usable state; older ones still queued are stale
            # (skipped), unusable ones are dropped and counted
            skipped = []
            newer = take_newest(self.state_sub)
            while newer is not None:
                got_new = self._usable(newer)
                if got_new is not None:
                    if got is not None:
                        self.skipped_states += 1
                        skipped.append(got)
                    got = got_new
                newer = take_newest(self.state_sub)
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
        cmd = float64_multi_array(wire.answer_label(ns), (u0, u1))
        self.cmd_pub.publish(cmd)
        self.u = np.array([float(u[0]), float(u[1])])
        self._last_stamp, self._last_answer = ns, cmd
        est = getattr(self.law, "estimate", None) if out is not None else None
        self.state_pub.publish(self._st.pack(
            ns, state_values(out, u0, u1, compute_us, y, yd, held, est)))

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


main = main_of(Controller)

if __name__ == "__main__":
    main()
