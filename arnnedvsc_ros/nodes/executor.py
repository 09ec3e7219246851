"""The executor every node spins: :class:`LeanExecutor`, rclpy's single-threaded executor
with one cached wait set, the control loop's entities served first (:func:`hot`)."""

from __future__ import annotations

import os
import time
from contextlib import ExitStack

from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.subscription import Subscription
from rclpy.timer import Timer

# a folder: each node's spin runs under cProfile and leaves <node>.prof there (where the
# time goes in a real run; py-spy is not in the venv)
PROFILE_ENV = "ARNNEDVSC_PROFILE"


def _profiler():
    if not os.environ.get(PROFILE_ENV):
        return None
    import cProfile

    profile = cProfile.Profile(time.thread_time)  # CPU, not wall: what the node costs
    profile.enable()
    return profile


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor with one cached wait set and the callbacks called directly.

    rclpy's executor rebuilds its wait set from every entity of every node in Python on each
    wake-up and wraps every callback in a task: at 400 Hz that cost more than the law (a
    cProfile of a 15 s real-time run: 4.8 s of the controller's main-thread CPU in
    ``_wait_for_ready_callbacks``). Here the node's entities are gathered once (again when
    one is added or removed: rclpy wakes the executor's guard condition then), their handles
    stay held, and each wake-up only refills one wait set. Ready subscriptions and timers are
    called directly, those marked :func:`hot` (the control loop: the plant's tick and command
    subscription, the controller's state subscription, ...) first, messages before timers (an
    answer that arrived just before the tick is the tick's to latch, not a missed deadline).
    Services (parameters), clients, guard conditions and waitables (QoS events) are left to
    the ordinary executor, called only when one of them is ready.
    """

    # rclpy's __del__ reads it: a signal inside Executor.__init__ must not add a traceback
    _sigint_gc = None
    COLD_MAX_CALLBACKS = 20
    _direct = False  # in spin(): subscriptions and timers are called by _Plan, not by rclpy

    def can_execute(self, entity) -> bool:
        if self._direct and isinstance(entity, Subscription | Timer):
            return False
        return super().can_execute(entity)

    def spin(self) -> None:
        """Spin until shutdown. SIGINT/SIGTERM shut the context down from a signal handler, so
        any rcl call in flight may then fail on the dead context: that is the end, not an
        error (the node still closes cleanly, e.g. the recorder finalises its bag)."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        profile = _profiler()
        self._direct = True
        try:
            self._spin_loop()
        except (_rclpy.RCLError, InvalidHandle):
            if self._context.ok() and not self._is_shutdown:
                raise
        finally:
            self._direct = False
            if profile is not None:
                profile.disable()
                names = "_".join(n.get_name() for n in self.get_nodes()) or "node"
                profile.dump_stats(os.path.join(os.environ[PROFILE_ENV], f"{names}.prof"))

    def _spin_loop(self) -> None:
        ctx = self._context
        while ctx.ok() and not self._is_shutdown:
            with ExitStack() as held:
                plan = _Plan(self, held)
                while ctx.ok() and not self._is_shutdown:
                    if not plan.wait_and_run(self):
                        break  # an entity was added or removed: gather them again

    def _spin_cold(self) -> None:
        """Every rclpy-served callback that is ready now (up to COLD_MAX_CALLBACKS), no
        waiting."""
        from rclpy.executors import ShutdownException, TimeoutException

        for _ in range(self.COLD_MAX_CALLBACKS):
            try:
                handler, _entity, _node = self.wait_for_ready_callbacks(timeout_sec=0)
            except (TimeoutException, ShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()


class _Plan:
    """The entities of one LeanExecutor's nodes, their handles held in ``held``, and the one
    wait set they are waited on in."""

    def __init__(self, ex: LeanExecutor, held: ExitStack) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        def live(entities):
            out = []
            for e in entities:
                try:
                    held.enter_context(e.handle)
                    out.append(e)
                except InvalidHandle:
                    pass
            return out

        nodes = ex.get_nodes()
        subs = [s for n in nodes for s in n.subscriptions]
        timers = [t for n in nodes for t in n.timers]
        # hot first: the control loop's callbacks run before anything else that is ready
        self.subs = live(sorted(subs, key=lambda e: not getattr(e, "_arnnedvsc_hot", False)))
        self.timers = live(sorted(timers, key=lambda e: not getattr(e, "_arnnedvsc_hot", False)))
        self.services = live([s for n in nodes for s in n.services])
        self.clients = live([c for n in nodes for c in n.clients])
        self.guards = live([g for n in nodes for g in n.guards])
        self.waitables = []
        events = 0
        for w in (w for n in nodes for w in n.waitables):
            try:
                held.enter_context(w)
                self.waitables.append(w)
                events += w.get_num_entities().num_events
            except InvalidHandle:
                pass
        held.enter_context(ex._context.handle)
        held.enter_context(ex._guard.handle)
        held.enter_context(ex._sigint_gc.handle)
        self.guard_ptr = ex._guard.handle.pointer
        self.ws = _rclpy.WaitSet(len(self.subs), len(self.guards) + 2, len(self.timers),
                                 len(self.clients), len(self.services), events,
                                 ex._context.handle)
        self.timer_set = [(t, t.handle) for t in self.timers]
        self.sub_set = [(s, s.handle, s.msg_type, s.raw,
                         s._callback_type is Subscription.CallbackType.WithMessageInfo)
                        for s in self.subs]
        # what is added to the wait set on every wake-up, as bound methods over handles
        self.sub_handles = [s.handle for s in self.subs]
        self.timer_handles = [t.handle for t in self.timers]
        self.other_handles = ([("client", c.handle) for c in self.clients]
                              + [("service", s.handle) for s in self.services])
        self.guard_handles = [g.handle for g in self.guards] + [ex._guard.handle,
                                                                ex._sigint_gc.handle]

    def wait_and_run(self, ex: LeanExecutor) -> bool:
        """One wake-up: wait, then run what is ready. False: the entities changed."""
        ws = self.ws
        ws.clear_entities()
        add = ws.add_subscription
        for handle in self.sub_handles:
            add(handle)
        add = ws.add_timer  # a cancelled timer is skipped by rcl_wait itself
        for handle in self.timer_handles:
            add(handle)
        for kind, handle in self.other_handles:
            (ws.add_client if kind == "client" else ws.add_service)(handle)
        add = ws.add_guard_condition
        for handle in self.guard_handles:
            add(handle)
        for w in self.waitables:
            w.add_to_wait_set(ws)
        ws.wait(-1)
        if ex._is_shutdown or not ex._context.ok():
            return True
        ready = ws.get_ready_entities("subscription")
        if ready:
            for sub, handle, msg_type, raw, with_info in self.sub_set:
                if handle.pointer in ready:
                    got = handle.take_message(msg_type, raw)
                    if got is not None:
                        if with_info:  # a callback(msg, MessageInfo), as rclpy calls it
                            sub.callback(got[0], got[1])
                        else:
                            sub.callback(got[0])
        ready = ws.get_ready_entities("timer")
        if ready:
            for tmr, handle in self.timer_set:
                if handle.pointer in ready and handle.is_timer_ready():
                    handle.call_timer()
                    tmr.callback()
        guards = ws.get_ready_entities("guard_condition")
        cold = False
        if guards:
            for g in self.guards:  # a guard's trigger is taken by the wait: give it to rclpy
                if g.handle.pointer in guards:
                    g.trigger()
                    cold = True
        if self.other_handles and (ws.get_ready_entities("service")
                                   or ws.get_ready_entities("client")):
            cold = True
        for w in self.waitables:
            if w.is_ready(ws):
                cold = True
        changed = self.guard_ptr in guards  # an entity added or removed, or a task
        if cold or changed:
            ex._spin_cold()
        return not changed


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
