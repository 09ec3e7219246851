"""SCHED_FIFO for the real-time loop, without rclpy: may we, and how to get it if not."""

from __future__ import annotations

import getpass
import os
import resource


def permitted(priority: int) -> bool:
    """Can this process run SCHED_FIFO at ``priority`` (root/CAP_SYS_NICE or an rtprio
    limit that high)?"""
    if priority <= 0:
        return True
    if os.geteuid() == 0:
        return True
    soft, _hard = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return soft == resource.RLIM_INFINITY or soft >= priority


def apply_fifo(priority: int) -> int:
    """SCHED_FIFO at ``priority`` for every thread of this process; returns how many.
    Raises OSError without the permission."""
    if not hasattr(os, "sched_setscheduler"):
        raise OSError("SCHED_FIFO is not available on this system")
    tids = [int(t) for t in os.listdir("/proc/self/task")]
    for tid in tids:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    return len(tids)


def not_permitted_message(priority: int, exc: BaseException | None = None) -> str:
    """One line: what was not applied, why, and the fix."""
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = "<user>"
    why = f" ({exc})" if exc is not None else ""
    return (f"timing.realtime_priority {priority}: SCHED_FIFO not permitted{why}; running with "
            f"ordinary scheduling, so other load can delay the 2.5 ms loop. Fix: add "
            f"'{user} - rtprio {max(priority, 20)}' to /etc/security/limits.conf and log in "
            "again (or run as root), or set timing.realtime_priority 0 to silence this")
