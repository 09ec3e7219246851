"""One analysed run (:class:`Run`: Trace-like arrays on the sample grid plus what the bag
told) and the loader's progress bar."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros.progress import ProgressLine


class Progress:
    """A one-line progress bar on stderr, weighted by the messages of each step."""

    def __init__(self, total: int, label: str, enabled: bool = True, width: int = 30) -> None:
        self.total, self.done, self.label = max(int(total), 1), 0, label
        self.enabled, self.width = enabled, width
        self._line = ProgressLine()  # \r on a terminal, else a plain line every few seconds

    def _text(self, what: str) -> str:
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(frac * self.width)
        return f"  {self.label} [{bar:<{self.width}}] {100 * frac:5.1f} % {what:<40.40}"

    def show(self, what: str) -> None:
        if self.enabled:
            self._line.show(self._text(what))

    def advance(self, n: int, what: str = "") -> None:
        self.done += int(n)
        self.show(what)

    def end(self) -> None:
        if self.enabled:
            self.done = self.total
            self._line.end(self._text("done"))


@dataclass
class Run:
    """One analysed run: Trace-like arrays on the sample grid plus what the bag told."""

    name: str
    path: Path
    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    u: np.ndarray
    stamps: np.ndarray
    pose: np.ndarray | None = None
    pose_d: np.ndarray | None = None
    y_true: np.ndarray | None = None  # the simulator's true [v, w] (its ground truth's twist)
    y_est: np.ndarray | None = None  # the law's estimate of [v, w] (None: the bag has none)
    s_norm: np.ndarray | None = None
    sigma: np.ndarray | None = None
    xi: np.ndarray | None = None
    learning: np.ndarray | None = None
    w_norms: np.ndarray | None = None
    saturated: np.ndarray | None = None
    answered: np.ndarray | None = None  # the controller's answer to the sample is in the bag
    held: np.ndarray | None = None  # that answer was held or zeroed (no usable input)
    values: dict[str, Any] | None = None
    record: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    wall_s: float = math.nan
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    # topic -> (first, last stamp [s on t's time base], messages); what a cut bag still has
    extents: dict[str, tuple[float, float, int]] = field(default_factory=dict)
    incomplete: list[str] = field(default_factory=list)  # how the recording falls short

    @property
    def controller(self) -> str:
        if self.values is not None:
            return str(self.values["controller.type"])
        return self.record.get("controller") or "unknown"

    @property
    def source(self) -> str:
        return self.record.get("source") or "ros2 bag (no arnnedvsc metadata)"
