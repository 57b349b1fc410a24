"""Progress of long loops on stderr: at most one line a second, overwritten in place.

>>> p = Progress("demo", enabled=False)
>>> p.update("step 1"); p.done("finished")
"""
from __future__ import annotations

import sys
import time


class Progress:
    """``update(text)`` shows "<label>: text" if a second has passed since the last line;
    ``done(text)`` ends the line. Disabled instances print nothing."""

    def __init__(self, label: str, enabled: bool = True, every_s: float = 1.0):
        self.label, self.enabled, self.every_s = label, enabled, every_s
        self.start = self._last = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def update(self, text: str) -> None:
        if self.enabled and time.perf_counter() - self._last > self.every_s:
            self._last = time.perf_counter()
            print(f"\r{self.label}: {text}", end="", file=sys.stderr, flush=True)

    def done(self, text: str) -> None:
        if self.enabled:
            print(f"\r{self.label}: {text}" + " " * 30, file=sys.stderr)
