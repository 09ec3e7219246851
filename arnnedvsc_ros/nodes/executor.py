"""The executor every node spins: :class:`LeanExecutor`, rclpy's single-threaded executor
with the control loop's entities served first (:func:`hot`)."""

from __future__ import annotations

import os
import time

from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor with a fast path for the entities of the control loop.

    rclpy's executor rebuilds its wait set from every entity of every node on each wake-up
    (parameter services, diagnostics timers, ...): at 400 Hz that Python work is most of a
    node's time per period after the message conversions. Entities marked with
    :func:`hot` (the plant's tick timer and command subscription, the controller's state
    and reference subscriptions, ...) are waited on here in a wait set of just those and
    called directly; the executor never sees them (``can_execute``). Everything else (the
    "cold" entities) is served by the ordinary executor — every ready cold callback, from one
    wait-set rebuild — right after a hot message was handled if the last such poll is
    ``COLD_AFTER_MSG_S`` old, and at least every ``COLD_PERIOD_S``: a rebuild costs about as
    much as the law's step, so not once per message.
    """

    COLD_PERIOD_S = 0.01
    COLD_AFTER_MSG_S = 0.005
    COLD_MAX_CALLBACKS = 20
    # rclpy's __del__ reads it: a signal inside Executor.__init__ must not add a traceback
    _sigint_gc = None

    def can_execute(self, entity) -> bool:
        if getattr(entity, "_arnnedvsc_hot", False):
            return False
        return super().can_execute(entity)

    def spin(self) -> None:
        """Spin until shutdown. SIGINT/SIGTERM shut the context down from a signal handler, so
        any rcl call in flight may then fail on the dead context: that is the end, not an
        error (the node still closes cleanly, e.g. the recorder finalises its bag)."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        try:
            self._spin_loop()
        except (_rclpy.RCLError, InvalidHandle):
            if self._context.ok() and not self._is_shutdown:
                raise

    def _spin_loop(self) -> None:
        from contextlib import ExitStack

        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        cold_ns = int(self.COLD_PERIOD_S * 1e9)
        after_msg_ns = int(self.COLD_AFTER_MSG_S * 1e9)
        last_cold = 0
        ctx = self._context
        while ctx.ok() and not self._is_shutdown:
            subs, timers = [], []
            for node in self.get_nodes():
                subs.extend(s for s in node.subscriptions if getattr(s, "_arnnedvsc_hot", False))
                timers.extend(t for t in node.timers if getattr(t, "_arnnedvsc_hot", False)
                              and not t.is_canceled())
            now = time.monotonic_ns()
            timeout = max(0, last_cold + cold_ns - now)
            with ExitStack() as stack:
                live_subs, live_timers = [], []
                pairs = [(e, live_subs) for e in subs] + [(e, live_timers) for e in timers]
                for e, live in pairs:
                    try:
                        stack.enter_context(e.handle)
                        live.append(e)
                    except InvalidHandle:
                        pass
                stack.enter_context(ctx.handle)
                ws = _rclpy.WaitSet(len(live_subs), 2, len(live_timers), 0, 0, 0, ctx.handle)
                ws.clear_entities()
                for sub in live_subs:
                    ws.add_subscription(sub.handle)
                for tmr in live_timers:
                    ws.add_timer(tmr.handle)
                ws.add_guard_condition(self._guard.handle)
                ws.add_guard_condition(self._sigint_gc.handle)
                ws.wait(timeout)
                if self._is_shutdown or not ctx.ok():
                    return
                ready_subs = ws.get_ready_entities("subscription")
                ready_timers = ws.get_ready_entities("timer")
            # messages before timers: an answer that arrived just before the tick is the
            # tick's to latch, not a missed deadline
            handled_msg = False
            for sub in live_subs:
                if sub.handle.pointer in ready_subs:
                    try:
                        with sub.handle:
                            got = sub.handle.take_message(sub.msg_type, sub.raw)
                    except InvalidHandle:
                        continue
                    if got is not None:
                        sub.callback(got[0])
                        handled_msg = True
            for tmr in live_timers:
                if tmr.handle.pointer in ready_timers:
                    try:
                        with tmr.handle:
                            tmr.handle.call_timer()
                    except InvalidHandle:
                        continue
                    tmr.callback()
            now = time.monotonic_ns()
            since = now - last_cold
            if since >= cold_ns or (handled_msg and since >= after_msg_ns):
                last_cold = now
                self._spin_cold()

    def _spin_cold(self) -> None:
        """Every cold callback that is ready now (up to COLD_MAX_CALLBACKS), no waiting."""
        from rclpy.executors import ShutdownException, TimeoutException

        for _ in range(self.COLD_MAX_CALLBACKS):
            try:
                handler, _entity, _node = self.wait_for_ready_callbacks(timeout_sec=0)
            except (TimeoutException, ShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()


def hot(entity):
    """Mark a timer or subscription as part of the control loop (see LeanExecutor)."""
    entity._arnnedvsc_hot = True
    return entity


def make_executor():
    """The executor every node spins (ARNNEDVSC_EXECUTOR): ``lean`` (default, LeanExecutor),
    ``default`` (rclpy's SingleThreadedExecutor) or ``events`` (the experimental
    EventsExecutor: seen to lose replies and not to run the plant here; experiments only).
    """
    kind = os.environ.get("ARNNEDVSC_EXECUTOR", "lean")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "default":
        return SingleThreadedExecutor()
    return LeanExecutor()
