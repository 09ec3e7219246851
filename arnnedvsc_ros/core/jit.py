"""The one decorator of the compiled step kernels: ``numba.njit(cache=True)``.

Why one helper: every kernel is compiled the same way (no fastmath, so a compiled kernel
computes what its Python source says, to rounding), and ``NUMBA_DISABLE_JIT=1`` turns them all
back into the plain Python functions they are written as (for debugging and coverage).

The cache. numba invalidates a cached kernel when *its own* file changes, but not when a
kernel it calls from another file does: the whole-run driver (``fast.py``) would keep running
an old ``robot_step``. So the cache lives in a directory named by a fingerprint of every
kernel source (``KERNEL_SOURCES``): any change to any of them starts a fresh cache. It is
``$NUMBA_CACHE_DIR`` if the user set one, else ``$XDG_CACHE_HOME`` (or ~/.cache)
``/arnnedvsc_ros/numba/<fingerprint>``, writable for a colcon install as for a checkout.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

F = TypeVar("F", bound=Callable)

_CORE = Path(__file__).resolve().parent
# every file with a kernel (a test checks that this list is complete)
KERNEL_SOURCES = ("jit.py", "law/control_out.py", "simulation/fast.py", "law/law_kernel.py",
                  "loops/pi_kernel.py", "loops/pose_loop.py", "references/reference.py",
                  "network/rnn_kernel.py", "loops/robot_loop_kernel.py",
                  "plants/dmr_kernel.py", "plants/nominal_kernel.py",
                  "plants/scenario_kernel.py", "loops/velocity_observer.py",
                  "law/switching_gain.py")


@functools.cache
def fingerprint() -> str:
    """A hash of every kernel source file, read once per process (the kernels a process runs
    are compiled from the sources it saw first; a sweep asks for it once per run key)."""
    h = hashlib.sha256()
    for name in KERNEL_SOURCES:
        h.update(name.encode())
        h.update((_CORE / name).read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the compiled kernels are cached (see the module docstring)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "arnnedvsc_ros" / "numba" / fingerprint()


try:
    import numba
except ImportError:  # pragma: no cover - numba is an install requirement
    numba = None
else:
    if not os.environ.get("NUMBA_CACHE_DIR"):
        numba.config.CACHE_DIR = str(cache_dir())


def njit(fn: F) -> F:
    """Compile ``fn`` in nopython mode with an on-disk cache (plain Python without numba)."""
    if numba is None:
        return fn
    return numba.njit(cache=True)(fn)
