"""What a run of the system gives: its result, or the error that ended it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


class RunError(RuntimeError):
    """A node failed (its output is in the message); ``code`` is the exit code to return."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


@dataclass
class RunResult:
    values: dict[str, Any]
    trace: dict[str, np.ndarray]
    metrics: dict[str, Any]
    plant_diag: dict[str, str]
    controller_diag: dict[str, str]
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    logs: dict[str, str] = field(default_factory=dict)
