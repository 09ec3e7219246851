"""One BLAS thread while the fit runs.

The fit's linear algebra is many small products (LSMR steps on a sparse Jacobian, 8x8
matrix exponentials); OpenBLAS spreads each over every core and, on a shared machine, its
threads spin against the other processes (one thread: a fraction of the CPU, the same
estimates; docs/design-notes.md has the figures). This sets the thread count of the
OpenBLAS libraries numpy and scipy loaded (by their exported ``*set_num_threads*``), and
restores it after; a BLAS it does not know is left alone.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Iterator

_NAMES = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
          "openblas_set_num_threads64_", "openblas_set_num_threads")


def _libraries() -> list[tuple[ctypes.CDLL, str]]:
    try:
        with open("/proc/self/maps") as fh:
            files = {line.split()[-1] for line in fh if line.split()}
    except OSError:
        return []
    paths = sorted(f for f in files if "openblas" in f.lower() and ".so" in f)
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _NAMES:
            if hasattr(lib, name):
                out.append((lib, name))
                break
    return out


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Run the block with every known OpenBLAS at one thread."""
    found = []
    for lib, name in _libraries():
        get = getattr(lib, name.replace("set_num", "get_num"), None)
        before = int(get()) if get is not None else None
        getattr(lib, name)(1)
        found.append((lib, name, before))
    try:
        yield
    finally:
        for lib, name, before in found:
            if before is not None:
                getattr(lib, name)(before)
