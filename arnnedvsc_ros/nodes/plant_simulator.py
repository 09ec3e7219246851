"""plant_simulator: the simulated DMR and its motor driver.

Publishes ``wheel_states`` (JointState: wheel angle, measured rate, torque; REP-103 order,
named by ``left_wheel_names``/``right_wheel_names``) and ``ground_truth/odom``; applies the
newest ``motor_voltages`` (REP-103 order, converted to core's by ``wire.paper_order``) with
zero-order hold, clipped to the supply; after
``plant.command_timeout`` without a valid command it applies 0 V (and says so once; a stop
of this process past the timeout gives the next sample 0 V: nodes/driver_timeout.py).

Timing (``timing.mode``):

* realtime: a 2.5 ms steady timer drives the loop; late periods and the state->voltage
  latency are measured and published in /diagnostics. ``timing.compute_delay``:

  - 1 (what a motor driver does; ``arnnedvsc run --mode realtime`` sets it): at tick k the
    driver latches the newest command (the answer to state k-1, which arrived during the
    last period) and holds it over [k, k+1); the plant publishes Y(k) first, then integrates
    [k, k+1) with the latched command, ready for tick k+1. The answer to Y(k) is latched at
    tick k+1; one that arrives later is a missed deadline (the previous command is held).
  - 0 (the idealised paper timing): at tick k the plant integrates the past period [k-1, k)
    with the newest command, i.e. the answer to Y(k-1) acts over all of [k-1, k)
    retroactively, then publishes Y(k).
* lockstep: the plant is the clock. It publishes the state of sample k, waits for the
  voltage that answers it, then steps [k, k+1) with the answer to state k - compute_delay
  (a FIFO of compute_delay commands, zeros at the start): the numbers of
  ``core/simulation/simulate.py``. /clock is published every ``CLOCK_EVERY`` samples (what the
  trajectory needs to stay ahead), and at the end.

``ground_truth/odom`` (the true pose) is published every
``round(1 / (plant.odom_rate h))``-th sample; the state always goes out first in a
period, the true pose and /clock after it.

Before the first step it waits (``plant.wait_for_peers``) until a controller and a
trajectory are connected, so no sample is published into the void.
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    COMMAND_QOS,
    LATCHED_QOS,
    RECORD_QOS,
    deserialized,
    drain,
    hot,
    main_of,
    publisher,
    realtime_priority,
    refuse_if_shared,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.cdr import JointStateBytes, OdometryBytes, multi_array
from arnnedvsc_ros.nodes.driver_timeout import DriverTimeout
from arnnedvsc_ros.nodes.plant_diagnostics import PlantDiagnostics
from arnnedvsc_ros.nodes.plant_guard import new_token, plant_mark
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare, require_dmr, seconds_ns
from arnnedvsc_ros.params import ParameterError

RESEND_S = 0.25  # lock-step: re-send the state if no answer came for this long (lost sample)
START_DELAY_S = 0.25  # real time: the epoch lies this far ahead, so the trajectory has
# received it and the references for the first samples are there
CLOCK_EVERY = wire.REFERENCE_BURST  # lock-step: /clock every this many samples
FINISH_LINGER_S = 1.0  # after the last sample: time for the last messages, then exit 0


def _time(ns: int) -> Time:
    sec, nsec = wire.split_ns(ns)
    return Time(sec=sec, nanosec=nsec)


class PlantSimulator(PlantDiagnostics, Node):
    def __init__(self) -> None:
        super().__init__("plant_simulator")
        validate_run_set(self)
        values = declare(self, params.PLANT)
        require_dmr(values, "plant simulator")
        self.live = LiveParameters(self, values, self._apply_params)
        self.h = values["sample_time"]
        self.lockstep = values["timing.mode"] == "lockstep"
        # sim.duration 0: run until stopped
        self.steps = factory.steps_of(values) if values["sim.duration"] > 0 else None
        self.plant = factory.build_plant(values)
        # compile/load the kernels before the loop starts (a compile says so)
        warmup.prime(self.plant, self.get_logger().info, "plant")
        self.y = self.plant.reset()
        self.k = 0
        self.u = np.zeros(2)
        self.u_applied = np.zeros(2)  # what the driver applied over the last period
        # auto (-1) resolved here; the parameter keeps its declared value
        self.compute_delay = params.compute_delay_of(values, ros=True)
        # lock-step: commands not yet applied (the answer to state k acts from k + delay)
        self._fifo: deque = deque(np.zeros(2) for _ in range(self.compute_delay))
        # real time, delay 1: the command latched at the last tick, held over this period
        self._latched = np.zeros(2)
        odom_rate = values["plant.odom_rate"]
        self._odom_every = max(1, round(1.0 / (odom_rate * self.h))) if odom_rate > 0 else 1
        self._supply = values["plant.supply_voltage"]
        self.driver = DriverTimeout(seconds_ns(values["plant.command_timeout"]))
        self._geom = (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
        self.epoch_ns = 0
        self.started = self.finished = False
        self._init_statistics()
        self._last_tick_ns: int | None = None
        self._pub_ns = 0  # steady time the newest state was published
        self._pub_stamp = -1  # its stamp
        self._answered = True
        self._wall_start = 0.0
        self._wall_end = 0.0

        # publishers only after the parameters are known to be valid
        # deep writers (readers stay shallow): a recorder that lags for a moment loses nothing
        self.state_pub = publisher(self, JointState, wire.WHEEL_STATES, RECORD_QOS)
        self.odom_pub = publisher(self, Odometry, wire.GROUND_TRUTH, RECORD_QOS)
        self.epoch_pub = publisher(self, Header, wire.EPOCH, LATCHED_QOS)
        self.diag_pub = publisher(self, DiagnosticArray, wire.DIAGNOSTICS, 10)
        self.clock_pub = (publisher(self, Clock, wire.CLOCK, RECORD_QOS)
                          if self.lockstep else None)
        self.sample_clock_pub = (None if self.lockstep else
                                 publisher(self, Clock, wire.SAMPLE_CLOCK, RECORD_QOS))
        self.finished_pub = publisher(self, Header, wire.PLANT_FINISHED, LATCHED_QOS)
        self.cmd_sub = hot(subscription(self, Float64MultiArray, wire.MOTOR_VOLTAGES,
                                        self._on_command, COMMAND_QOS,
                                        message_lost=self._lost_commands, raw=True))
        self._steady = steady_clock()
        # signs its epoch and finished (plant_guard); counts who else commands the motors
        self._mark = plant_mark(self, new_token())
        self._controller = self.get_namespace().rstrip("/") + "/controller"
        self.command_publishers, self.shared_commands = 0, 0
        self._foreign: list[str] = []
        self._wait_for_peers = values["plant.wait_for_peers"]
        self._start_delay = values["plant.start_delay"]
        self._odom_subs = values["plant.wait_for_odom_subscribers"]
        self._ready_at: float | None = None
        self._gate = self.create_timer(0.02, self._try_start, clock=self._steady)
        realtime_priority(self, values["timing.realtime_priority"], values["timing.mode"])
        self.create_timer(1.0, self._publish_diagnostics, clock=self._steady)
        self._loop = None
        self._odom_bytes = OdometryBytes(wire.ODOM_FRAME, wire.BASE_FRAME)
        self._state_bytes = JointStateBytes(
            [values["left_wheel_names"][0], values["right_wheel_names"][0]], 2, 2, 2)
        self.get_logger().info(
            f"DMR plant, {values['timing.mode']}, h = {self.h * 1e3:g} ms, "
            + (f"{self.steps} steps, " if self.steps else "until stopped, ")
            + f"compute delay {self.compute_delay}"
            + (", waiting for a controller and a trajectory" if self._wait_for_peers else ""))

    # --- parameters -----------------------------------------------------------------------------
    def _apply_params(self, values: dict, changed: set[str]) -> None:
        if any(n.startswith("dmr.") for n in changed):
            try:
                self.plant.set_params(factory.dmr_params(values))
            except ValueError as exc:
                raise ParameterError(sorted(changed)[0], "", str(exc)) from None
            self._geom = (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
        self.plant.noise_std = tuple(values["plant.noise_std"])
        self._supply = values["plant.supply_voltage"]
        self.driver.timeout_ns = seconds_ns(values["plant.command_timeout"])

    # --- start ----------------------------------------------------------------------------------
    def _peers_ready(self) -> bool:
        if not self._wait_for_peers:
            return True
        return (self.state_pub.get_subscription_count() > 0
                and self.count_publishers(self.cmd_sub.topic_name) > 0
                and self.count_publishers(self.resolve_topic_name(wire.REFERENCE)) > 0
                and self.odom_pub.get_subscription_count() >= self._odom_subs)

    def _try_start(self) -> None:
        if self.started:
            return
        now = time.monotonic()
        if self._ready_at is None:
            if not self._peers_ready():
                return
            self._ready_at = now
        if now - self._ready_at < self._start_delay:
            return
        # a second plant and a second controller here: another system (before any sample)
        refuse_if_shared(self, self.state_pub, self.cmd_sub.topic_name)
        self._gate.cancel()
        self.started = True
        self._wall_start = time.perf_counter()
        if self.lockstep:
            self.epoch_ns = 0
            self._publish_epoch()
            self._publish_sample()
            self._loop = self.create_timer(RESEND_S, self._resend, clock=self._steady)
        else:
            self.epoch_ns = self.get_clock().now().nanoseconds + int(START_DELAY_S * 1e9)
            self._publish_epoch()
            self._loop = hot(self.create_timer(self.h, self._tick, clock=self._steady))
        self.get_logger().info("started")

    def _publish_epoch(self) -> None:
        self.epoch_pub.publish(Header(stamp=_time(self.epoch_ns), frame_id=self._mark))

    # --- the loop -------------------------------------------------------------------------------
    def _tick(self) -> None:
        """Real time: one period (see the module docstring for the two timings)."""
        if self._pub_stamp < 0 and self.get_clock().now().nanoseconds < self.epoch_ns:
            return  # sample 0 is due at the epoch, not before: the references start there
        now = time.monotonic_ns()
        last_tick_ns = self._last_tick_ns
        if last_tick_ns is not None:
            period = (now - last_tick_ns) * 1e-9
            self.periods.add(period)
            if period > 1.5 * self.h:
                self.late += 1
            if not self.finished:
                lag = (time.time_ns() - wire.sample_stamp_ns(self.epoch_ns, self.k, self.h)) \
                    * 1e-9
                self.lag_s = lag
                self.lag_max_s = max(self.lag_max_s, lag)
        self.driver.note_stall(now, last_tick_ns)
        self._last_tick_ns = now
        if self.finished:
            return
        # a command already queued arrived before this tick: it is this tick's to apply
        drain(self.cmd_sub, self._on_command, limit=20)
        if self.compute_delay:
            # Y(k) was integrated at the last tick: out with it first, then latch the newest
            # command (the answer to Y(k-1)) and integrate [k, k+1) with it
            if self._pub_stamp >= 0:
                if not self._answered:
                    self.missed += 1
                if self._done():
                    self._finish()
                    return
            self._publish_sample()
            self._step(self._command_now(now))
            return
        if self._pub_stamp >= 0:
            if not self._answered:
                self.missed += 1
            self._step(self._command_now(now))
            if self._done():
                self._finish()
                return
        self._publish_sample()

    def _done(self) -> bool:
        return self.steps is not None and self.k >= self.steps

    def _command_now(self, now_ns: int) -> np.ndarray:
        """The voltage the driver applies now: the held command, or 0 V after the timeout."""
        zero, news = self.driver.zero_now(now_ns, self.k)
        if news:
            self.get_logger().warning(news)
        return np.zeros(2) if zero else self.u

    def _step(self, u: np.ndarray) -> None:
        self.u_applied = u
        self.y = self.plant.step(u)
        self.k += 1
        # core's scenario plants keep every true output for offline metrics (``true_y``,
        # ~110 B per step: +45 kB/s at 400 Hz); a node may run without end: the newest only
        history = getattr(self.plant, "true_y", None)
        if history is not None and len(history) > 1:
            del history[:-1]

    def _publish_sample(self) -> None:
        """Sample k: the state first (the controller waits for it), then odom and /clock."""
        stamp_ns = wire.sample_stamp_ns(self.epoch_ns, self.k, self.h)
        r, sep = self._geom
        left, right = wire.wheel_rates(self.y, r, sep)
        p = self.plant
        # serialized in place (nodes/cdr.py); position: the encoder's counts with
        # plant.encoder_counts
        msg = self._state_bytes.pack(stamp_ns, wire.wire_order(list(p.wheel_angles)),
                                     (left, right), wire.wire_order([p.torque_l, p.torque_r]))
        self._pub_stamp, self._answered = stamp_ns, False
        self._pub_ns = time.monotonic_ns()
        self.state_pub.publish(msg)
        last = self.steps is not None and self.k >= self.steps - 1
        if self.k % self._odom_every == 0 or last:
            self.odom_pub.publish(self._odom(stamp_ns))
        if self.k % CLOCK_EVERY == 0:
            if self.clock_pub is not None:
                self.clock_pub.publish(Clock(clock=_time(stamp_ns)))
            else:
                self.sample_clock_pub.publish(Clock(clock=_time(stamp_ns)))

    def _odom(self, stamp_ns: int) -> bytes:
        """The true pose and [v, w] (truth.truth_odometry's message, serialized in place)."""
        p = self.plant
        q = wire.yaw_quaternion(p.theta)
        return self._odom_bytes.pack(stamp_ns, p.x, p.y, q[2], q[3], p.v, p.w)

    def _resend(self) -> None:
        """Lock-step: a state or its answer may be lost at start-up (discovery); send again."""
        if self.finished or self._answered:
            return
        if time.monotonic_ns() - self._pub_ns > RESEND_S * 1e9:
            self.resends += 1
            self._publish_sample()

    # --- commands -------------------------------------------------------------------------------
    def _lost_commands(self, n: int) -> None:
        self.lost_commands += n

    def _on_command(self, raw: bytes) -> None:
        now = time.monotonic_ns()
        if not self.lockstep:  # the executor takes messages before ticks
            self.driver.note_stall(now, self._last_tick_ns)
        got = multi_array(raw)  # read in place (nodes/cdr.py)
        if got is None:  # not little-endian CDR: the ordinary decoding
            msg = deserialized(raw, Float64MultiArray)
            got = None if msg is None else ([d.label for d in msg.layout.dim], msg.data)
        if got is None:
            self.dropped += 1
            return
        labels, data = got
        if len(data) != 2 or not (math.isfinite(data[0]) and math.isfinite(data[1])):
            self.dropped += 1
            return
        answers = wire.parse_answer(labels[0]) if labels else None
        if self.lockstep and answers is not None and answers != self._pub_stamp:
            self.late_replies += 1  # the answer to a re-sent or old sample: already applied
            return
        u = np.array(wire.paper_order((data[0], data[1])))
        clipped = np.clip(u, -self._supply, self._supply)
        if np.any(clipped != u):
            self.clipped += 1
        self.u = clipped
        self.commands += 1
        if self.command_publishers > 1:
            self.shared_commands += 1  # while someone besides the controller publishes
        news = self.driver.received(now, self.k)
        if news:
            self.get_logger().info(news)
        answers_newest = False
        if answers is None or answers == self._pub_stamp:
            if not self._answered:
                self._answered = answers_newest = True
                self.latencies.add((now - self._pub_ns) * 1e-9)
        else:
            self.late_replies += 1
        if self.lockstep and self.started and not self.finished and answers_newest:
            fifo = self._fifo
            if fifo:
                fifo.append(self.u)
                self._step(fifo.popleft())
            else:
                self._step(self.u)
            if self._done():
                self._finish()
            else:
                self._publish_sample()

    # --- end and diagnostics --------------------------------------------------------------------
    def _finish(self) -> None:
        self.finished = True
        self._wall_end = time.perf_counter()
        if self._loop is not None:
            self._loop.cancel()
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=_time(
                wire.sample_stamp_ns(self.epoch_ns, self.k, self.h))))
        self.get_logger().info(f"finished {self.steps} steps ({self.steps * self.h:g} s)")
        self._publish_diagnostics()
        # tell every node that the run is over, then end (after a moment, so the last
        # answers, diagnostics and the announcement itself reach their readers)
        self.finished_pub.publish(Header(stamp=_time(self.epoch_ns), frame_id=self._mark))
        self.create_timer(FINISH_LINGER_S, self._end, clock=self._steady)

    def _end(self) -> None:
        from rclpy import try_shutdown

        try_shutdown(context=self.context)


main = main_of(PlantSimulator)

if __name__ == "__main__":
    main()
