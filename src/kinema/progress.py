"""A small progress bar on stderr for long work (video rendering, fuzzing, benchmarks).

On a terminal it redraws one line; otherwise (CI logs, pipes) it prints a line every 10 %.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    def __init__(self, total: int, label: str = "", unit: str = "it", stream: TextIO | None = None, enabled: bool = True) -> None:
        self.total = max(1, int(total))
        self.label = label
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self.done = 0
        self._last_decile = -1

    def __call__(self, done: int, total: int | None = None) -> None:
        self.update(done, total)

    def update(self, done: int, total: int | None = None) -> None:
        if total is not None:
            self.total = max(1, int(total))
        self.done = done
        if not self.enabled:
            return
        frac = min(1.0, done / self.total)
        elapsed = time.perf_counter() - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        if self.tty:
            width = 30
            bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
            self.stream.write(f"\r{self.label} [{bar}] {done}/{self.total} {self.unit} {rate:.1f}/s ")
            if done >= self.total:
                self.stream.write("\n")
            self.stream.flush()
        else:
            decile = int(frac * 10)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.label}: {done}/{self.total} {self.unit} ({frac:.0%}, {rate:.1f}/s)\n")
                self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled and self.tty and self.done < self.total:
            self.stream.write("\n")
