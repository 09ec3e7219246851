"""SCHED_FIFO for the real-time loop, without rclpy: may we, and how to get it if not."""

from __future__ import annotations

import getpass
import os
import resource

_CAP_SYS_NICE = 23


def _has_cap_sys_nice() -> bool:
    try:
        for line in open("/proc/self/status"):
            if line.startswith("CapEff:"):
                return bool(int(line.split()[1], 16) >> _CAP_SYS_NICE & 1)
    except (OSError, ValueError, IndexError):
        pass
    return os.geteuid() == 0


def permitted(priority: int) -> bool:
    """Can this process run SCHED_FIFO at ``priority`` (CAP_SYS_NICE, or an rtprio limit
    that high)?"""
    if priority <= 0 or _has_cap_sys_nice():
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
    why = f" ({exc})" if exc is not None else ""
    if os.geteuid() == 0:
        fix = ("this root process lacks CAP_SYS_NICE (a container?): grant it (docker run "
               "--cap-add=SYS_NICE --ulimit rtprio=99)")
    else:
        try:
            user = getpass.getuser()
        except (KeyError, OSError):
            user = "<user>"
        fix = (f"add '{user} - rtprio {max(priority, 20)}' to /etc/security/limits.conf and "
               "log in again")
    return (f"timing.realtime_priority {priority}: SCHED_FIFO not permitted{why}; running with "
            f"ordinary scheduling, so other load can delay the 2.5 ms loop. Fix: {fix}, or "
            "set timing.realtime_priority 0 to silence this")
