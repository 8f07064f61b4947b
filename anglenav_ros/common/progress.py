"""A small progress bar on stderr for long commands (no dependency, no clutter in logs)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress over ``total`` steps: ``with Progress(n, "maps") as bar: bar.advance()``.

    On a terminal the bar redraws in place at most ten times a second; on a pipe or
    file it prints a line at every tenth of the work, so CI logs stay short.
    """

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None,
                 enabled: bool = True) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.done = 0
        self._start = time.monotonic()
        self._last_draw = 0.0
        self._last_decile = -1
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def advance(self, steps: int = 1) -> None:
        """Record ``steps`` more units of work done and redraw when due."""
        self.done = min(self.done + steps, self.total)
        self._draw()

    def set(self, done: int) -> None:
        """Set the amount of work done."""
        self.done = min(max(int(done), 0), self.total)
        self._draw()

    def _line(self) -> str:
        fraction = self.done / self.total
        elapsed = time.monotonic() - self._start
        eta = elapsed / fraction - elapsed if fraction > 0 else float("nan")
        filled = int(round(30 * fraction))
        bar = "#" * filled + "-" * (30 - filled)
        return (f"{self.label} [{bar}] {self.done}/{self.total} "
                f"{100 * fraction:5.1f}% {elapsed:6.1f}s eta {eta:6.1f}s")

    def _draw(self, final: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if self._tty:
            if final or now - self._last_draw >= 0.1:
                self._last_draw = now
                self.stream.write("\r" + self._line())
                self.stream.flush()
            return
        decile = int(10 * self.done / self.total)
        if decile != self._last_decile or final:
            self._last_decile = decile
            self.stream.write(self._line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        """Draw the final state and end the line."""
        if not self.enabled:
            return
        if self._tty:
            self._draw(final=True)
            self.stream.write("\n")
            self.stream.flush()
        elif self._last_decile != 10:
            self._draw(final=True)
