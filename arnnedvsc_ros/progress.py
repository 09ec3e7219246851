"""One progress line on stderr: redrawn in place (``\\r``) on a terminal, else a plain line
every few seconds, so a log file or a CI console gets a readable history, not one huge line."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressLine:
    """``show(text)`` as often as you like; ``end()`` once (clears or finishes the line)."""

    def __init__(self, stream: TextIO | None = None, every_s: float | None = None,
                 tty: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty()) if tty is None else tty
        # a terminal redraws cheaply; a file gets one line every few seconds
        self.every_s = every_s if every_s is not None else (0.1 if self.tty else 5.0)
        self._last = -float("inf")
        self._shown = False
        self._pending = ""

    def show(self, text: str, force: bool = False) -> None:
        self._pending = text
        now = time.monotonic()
        if not force and now - self._last < self.every_s:
            return
        self._last = now
        if self.tty:
            print(f"\r{text}\x1b[K", end="", file=self.stream, flush=True)
        else:
            print(text.strip(), file=self.stream, flush=True)
        self._shown = True

    def end(self, final: str | None = None) -> None:
        """Terminal: erase the line (or leave ``final``); file: print ``final`` if given."""
        if self.tty and self._shown:
            print("\r\x1b[K", end="", file=self.stream, flush=True)
        if final is not None:
            print(final.strip(), file=self.stream, flush=True)
