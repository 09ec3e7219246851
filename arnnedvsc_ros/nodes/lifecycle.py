"""Process lifecycle of a node, without rclpy: quiet signals and dying with the runner.

* :func:`exit_on_signals` (set when a node process starts, ``nodes/__init__.py``): until rclpy
  is up, a signal ends the process at once, exit 0, no traceback.
* :func:`quiet_signals`: Python-level SIGINT/SIGTERM handlers that do nothing. rclpy's own
  handler (installed by ``rclpy.init`` on top of these) shuts the context down and then
  calls the handler it replaced, i.e. this one: so no signal ever raises KeyboardInterrupt
  or kills the process half-way through closing (a second Ctrl-C inside ``destroy_node`` or
  the recorder's metadata), and after rclpy's handlers are gone a signal is still harmless.
* :func:`stacks_on_request`: SIGUSR1 writes every thread's stack to stderr (the node's log)
  and the node goes on; the runner asks a node that does not end after the run for it
  before stopping it, so the log says where it was stuck.
* :func:`bound_teardown`: once a node's run is over and its work is closed (the recorder's
  bag finished), rclpy's node and DDS teardown gets a few seconds; if it is still stuck
  then, its stacks go to the log and the process exits 0 (a DDS teardown can hang in
  ``destroy_node``; docs/design-notes.md, "the runtime").
* :func:`die_with_parent`: the runner (``arnnedvsc run``, the launch file) names itself in
  ``ARNNEDVSC_PARENT_PID``; the node asks the kernel for SIGTERM when that parent dies
  (``PR_SET_PDEATHSIG``), so a SIGKILLed runner leaves no node behind and the recorder
  still finishes its bag.
"""

from __future__ import annotations

import ctypes
import faulthandler
import os
import signal
import sys
import threading

PARENT_ENV = "ARNNEDVSC_PARENT_PID"
_PR_SET_PDEATHSIG = 1


_seen: dict[str, int | None] = {"signal": None}


def _exit_now(_signum, _frame) -> None:
    """Exit 0 at once, no traceback. Not SystemExit: raised inside rclpy's C extension while
    it initialises, pybind11 turns it into an ImportError and a traceback (exit 1; seen beside
    a CPU hog, a Ctrl-C 0.3 s after the start). Nothing is open yet that needs closing."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def exit_on_signals() -> None:
    """While a node process imports its modules (~1 s, before rclpy is up): a signal ends it
    at once, with exit 0 and no KeyboardInterrupt traceback."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _exit_now)


def stacks_on_request() -> None:
    """SIGUSR1: every thread's stack to stderr, from C (works while Python is stuck in a
    native call, as a DDS teardown is)."""
    faulthandler.register(signal.SIGUSR1, all_threads=True)


TEARDOWN_S = 5.0  # [s] for destroy_node and rclpy's shutdown once the node's work is closed


def bound_teardown(seconds: float = TEARDOWN_S) -> None:
    """From now on the process has ``seconds`` to end; then it says so, writes its stacks
    and exits 0 (everything it had to do is done; only the DDS teardown is left)."""
    def give_up() -> None:
        print(f"teardown did not finish within {seconds:g} s (stuck in rclpy/DDS, stacks "
              "below): exiting", file=sys.stderr, flush=True)
        faulthandler.dump_traceback(all_threads=True)
        os._exit(0)

    timer = threading.Timer(seconds, give_up)
    timer.daemon = True
    timer.start()


def _note(signum, _frame) -> None:
    """The end is handled by rclpy's handler (context shutdown); only remember it, for a
    signal that came before rclpy's handler was installed (:func:`signalled`)."""
    _seen["signal"] = signum


def quiet_signals() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _note)


def signalled() -> bool:
    """Did a signal arrive since :func:`quiet_signals`?"""
    return _seen["signal"] is not None


def ignore_signals() -> None:
    """At the end: SIG_IGN, which the interpreter's finalisation leaves in place (it resets
    Python handlers to SIG_DFL, which would let a late Ctrl-C kill the process with -2)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def parent_env() -> dict[str, str]:
    """What a runner puts into its children's environment (see :func:`die_with_parent`)."""
    return {PARENT_ENV: str(os.getpid())}


def die_with_parent() -> bool:
    """With ``ARNNEDVSC_PARENT_PID`` set: SIGTERM this process when its parent dies. Returns
    True if the parent is gone already (then the caller should just end)."""
    want = os.environ.get(PARENT_ENV)
    if not want:
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return False  # not Linux: the runner's own clean-up is all there is
    # the parent may have died before the prctl: then we were re-parented already
    return str(os.getppid()) != want
