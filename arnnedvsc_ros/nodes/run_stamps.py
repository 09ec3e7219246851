"""Whether a stamp belongs to the controller's current run: on the plant's sample grid from
the run's epoch on, not in the future, and (lock-step) the sample after the last answered one.

A mixin of nodes/controller.py (it reads the node's epoch, sample time and last stamp). A
stamp that does not fit is dropped and counted; it never resets anything.
"""

from __future__ import annotations

import time

from arnnedvsc_ros.nodes import wire

# Real time: a state stamped later than now + this is a forgery (the plant stamps a sample
# when it is due, and delivery only makes it older).
STATE_AHEAD_NS = 25_000_000
# A reference this far ahead of the newest known time is not one the trajectory sends
# (it runs wire.REFERENCE_LEAD samples ahead, at most trajectory.MAX_BURST in one go).
REFERENCE_AHEAD_NS = 2_000_000_000


class RunStamps:
    """Stamp checks of Controller against its run (``_epoch``, ``h``, ``lockstep``)."""

    def _k_of(self, ns: int) -> int:
        """The sample index of a stamp (since the run's epoch)."""
        return round((ns - (self._epoch or 0)) / (self.h * 1e9))

    def _reference_fits(self, ns: int) -> bool:
        """A reference sample of the current run: on its sample grid from its epoch on (the
        trajectory stamps every sample so), and not far ahead."""
        if self._epoch is not None and (ns < self._epoch or not self._on_grid(ns)):
            return False
        if self.lockstep:  # sim time: /clock (0 before the first) or the newest state
            base = max(self.get_clock().now().nanoseconds, self._last_stamp)
        else:
            base = time.time_ns()  # real time: the ROS clock is system time
        return base <= 0 or ns <= base + REFERENCE_AHEAD_NS

    def _on_grid(self, ns: int) -> bool:
        """ns is epoch + k h for some k, by the formula every node stamps with."""
        k = round((ns - self._epoch) / (self.h * 1e9))
        return wire.sample_stamp_ns(self._epoch, k, self.h) == ns

    def _state_misfit(self, ns: int) -> str | None:
        """Why a state's stamp does not fit the current run (None: it fits). Such a state is
        dropped and counted; it never resets anything."""
        if self._epoch is not None:
            if ns < self._epoch:
                return "stamped before the run's epoch"
            if not self._on_grid(ns):
                return "stamped off the run's sample grid"
        if self.lockstep:
            # the plant sends sample k+1 only after the answer to k: the next one, or the
            # same again (a re-send), or the first this controller sees
            last = self._last_stamp
            if last >= 0 and ns > last and abs(ns - last - round(self.h * 1e9)) > 1:
                return "not the sample after the last one answered"
        elif ns > time.time_ns() + STATE_AHEAD_NS:  # real time: the ROS clock is system time
            return "stamped in the future"
        return None
