"""Numba kernels compiled before a run needs them: a node primes its law, plant and reference
at start-up (one line if it must compile), ``make venv`` warms the cache for every preset.

The objects are built by :mod:`arnnedvsc_ros.factory`; priming steps a twin of each, so the
object itself keeps its state. No rclpy.
"""

from __future__ import annotations

import contextlib
import copy
import threading
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.factory import build_controller, build_plant, build_reference

COMPILE_NOTICE_S = 3.0  # a prime still busy after this is compiling (a warm cache loads in <1 s)


def compile_notice(what: str) -> str:
    """The one line a process logs while it compiles the kernels (a cold cache)."""
    from arnnedvsc_ros.core.jit import cache_dir

    return (f"compiling the numba kernels of the {what} into {cache_dir()} (the first start "
            "after an install or a kernel change: ~40 s, longer on a busy machine; "
            "`make venv` compiles them ahead)")


def prime(obj: Any, say: Callable[[str], None] | None = None, what: str = "node") -> None:
    """Compile (or load from numba's cache) the kernels ``obj`` steps, on a copy of it: a node
    calls this before its loop starts, so that a cold cache costs start-up time rather than a
    first step that takes seconds. ``obj`` is a controller, a plant or a reference. ``say``:
    called once with :func:`compile_notice` if the prime is still busy after
    ``COMPILE_NOTICE_S`` (it is compiling, not loading)."""
    with _notice(say, what):
        _prime(obj)


def prime_run(values: Mapping[str, Any], say: Callable[[str], None] | None = None) -> None:
    """Prime what the nodes of a run with ``values`` prime (their controller, plant and
    reference), so that they then load the kernels from the cache: ``arnnedvsc run`` calls
    this before it starts the nodes and their start-up clock."""
    with _notice(say, "run"):
        delay = params.compute_delay_of(values, ros=True)
        _prime(build_controller({**values, "timing.compute_delay": delay}))
        _prime(build_plant(values))
        _prime(build_reference(values))


@contextlib.contextmanager
def _notice(say: Callable[[str], None] | None, what: str) -> Iterator[None]:
    """``say(compile_notice(what))`` once, if the body is still busy after COMPILE_NOTICE_S."""
    if say is None:
        yield
        return
    timer = threading.Timer(COMPILE_NOTICE_S, say, (compile_notice(what),))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def _readonly_arrays(obj: Any, found: dict[int, np.ndarray], seen: set[int]) -> None:
    """Every read-only array reachable from ``obj`` (attributes, records, containers)."""
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        if not obj.flags.writeable:
            found[id(obj)] = obj
    elif isinstance(obj, list | tuple):
        for x in obj:
            _readonly_arrays(x, found, seen)
    elif isinstance(obj, dict):
        for x in obj.values():
            _readonly_arrays(x, found, seen)
    elif hasattr(obj, "__dict__") and not isinstance(obj, type):
        for x in vars(obj).values():
            _readonly_arrays(x, found, seen)


def prime_twin(obj: Any) -> Any:
    """A deep copy of ``obj`` to prime the kernels on, sharing ``obj``'s read-only arrays
    (never written, so sharing is safe): a plain deep copy makes them writable, numba then
    compiles the twin for other argument types, and the node's own first step compiles again
    (15 s at the first real state of the robot preset's controller)."""
    shared: dict[int, np.ndarray] = {}
    _readonly_arrays(obj, shared, set())
    return copy.deepcopy(obj, dict(shared))


def _prime(obj: Any) -> None:
    twin = prime_twin(obj)
    if hasattr(twin, "output"):  # a reference: stateless
        twin.output(0.0)
        twin.pose(0.0)
        if hasattr(twin, "window"):  # the trajectory node's burst
            twin.window(0, 1, 0.0025)
    elif hasattr(twin, "sample_offsets"):
        twin.step(np.zeros(2), np.zeros((twin.sample_offsets() + 1, 2)))
    else:
        twin.reset()
        twin.step(np.zeros(2))


def warm_kernels(preset_dir: str | Path | None = None,
                 say: Callable[[str], None] | None = None) -> float:
    """Compile, or load from numba's cache, every kernel a node and the fast driver call: a
    few steps of each controller on the default DMR, stepped and as one driver run, and what
    the nodes of each preset in ``preset_dir`` prime (the robot preset's law differs from the
    defaults in the types it passes). Returns the seconds it took (a cold cache compiles:
    about a minute on 2 cores; warm: about one)."""
    import time

    from arnnedvsc_ros.core.simulation.fast import simulate_fast

    t0 = time.perf_counter()
    with _notice(say, "package"):
        for kind in ("arnnedvsc", "dvsc", "pi"):
            values = params.defaults()
            values["controller.type"] = kind
            ctrl, plant = build_controller(values), build_plant(values)
            ctrl.step(plant.reset(), np.zeros((ctrl.sample_offsets() + 1, 2)))
            plant.step(np.zeros(2))
            simulate_fast(ctrl, plant, build_reference(values), 4, values["sample_time"])
        for path in sorted(Path(preset_dir).glob("*.yaml")) if preset_dir else ():
            try:
                values = params.load(path, {})
            except params.ParameterError:
                continue  # not a node preset (a sweep's or a tune's file)
            prime_run(values)
    return time.perf_counter() - t0
