"""The one NaN-safe JSON writer: JSON has no NaN or infinity, so they are written as null.

Every metrics.json (``sim``, ``run``, ``analyze``, ``resim``, ``identify``) and every sweep
record goes through :func:`json_safe`, so one number reads the same in all of them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def json_safe(v: Any) -> Any:
    """``v`` with numpy scalars as Python numbers and every NaN/inf as None, nested dicts,
    lists and tuples included."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return json_safe(v.item())
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x) for x in v]
    return v


def write_json(data: Any, path: Path) -> None:
    """``data`` as indented JSON with sorted keys (NaN as null) in ``path``."""
    Path(path).write_text(json.dumps(json_safe(data), indent=2, sort_keys=True,
                                     allow_nan=False) + "\n")
