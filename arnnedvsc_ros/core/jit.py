"""The one decorator of the compiled step kernels: ``numba.njit(cache=True)``.

Why one helper: every kernel is compiled the same way (no fastmath, so a compiled kernel
computes what its Python source says, to rounding), and ``NUMBA_DISABLE_JIT=1`` turns them all
back into the plain Python functions they are written as (for debugging and coverage). The
cache goes next to the sources when that directory is writable, else numba falls back to its
user cache directory (``NUMBA_CACHE_DIR`` or ~/.cache), which is what a colcon install gets.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:
    import numba
except ImportError:  # pragma: no cover - numba is an install requirement
    numba = None


def njit(fn: F) -> F:
    """Compile ``fn`` in nopython mode with an on-disk cache (plain Python without numba)."""
    if numba is None:
        return fn
    return numba.njit(cache=True)(fn)
