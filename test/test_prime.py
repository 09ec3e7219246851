"""The kernels a node primes before its loop are the ones its first real step runs: the
primed twin must present numba with the same argument types as the object itself."""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest

from arnnedvsc_ros import factory, params, warmup

CONFIG = Path(__file__).resolve().parents[1] / "config"


def _array_types(obj, path: str, out: dict[str, object], seen: set[int]) -> None:
    """numba's type of every array reachable from ``obj``, by attribute path."""
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        out[path] = numba.typeof(obj)
    elif isinstance(obj, tuple) and hasattr(obj, "_fields"):
        for f in obj._fields:
            _array_types(getattr(obj, f), f"{path}.{f}", out, seen)
    elif isinstance(obj, list | tuple):
        for i, x in enumerate(obj):
            _array_types(x, f"{path}[{i}]", out, seen)
    elif isinstance(obj, dict):
        for k, x in obj.items():
            _array_types(x, f"{path}[{k!r}]", out, seen)
    elif hasattr(obj, "__dict__") and not isinstance(obj, type):
        for k, x in vars(obj).items():
            _array_types(x, f"{path}.{k}", out, seen)


@pytest.mark.parametrize("preset", ["dmr_robot.yaml", "dmr_circle.yaml",
                                    "robots/turtlebot3_burger.yaml"])
def test_a_primed_twin_has_the_argument_types_of_the_original(preset):
    values = params.load(CONFIG / preset, {})
    for obj in (factory.build_controller(values), factory.build_plant(values)):
        original: dict[str, object] = {}
        twin: dict[str, object] = {}
        _array_types(obj, "obj", original, set())
        _array_types(warmup.prime_twin(obj), "obj", twin, set())
        # the robot models hold read-only arrays: a plain deep copy made them writable
        assert original and twin == original, {k: (original[k], twin.get(k))
                                               for k in original if twin.get(k) != original[k]}


def test_the_twin_shares_only_what_is_read_only():
    values = params.load(CONFIG / "dmr_robot.yaml", {})
    law = factory.build_controller(values)
    twin = warmup.prime_twin(law)
    twin.step(np.full(2, 0.01), np.full((law.sample_offsets() + 1, 2), 0.02))
    # stepping the twin moved its state, not the original's: the original still starts at rest
    fresh = factory.build_controller(values)
    y, yd = np.full(2, 0.01), np.full((law.sample_offsets() + 1, 2), 0.02)
    assert np.array_equal(law.step(y, yd).u, fresh.step(y, yd).u)
