"""Progress of long work, wherever stderr goes: a tqdm bar on a terminal; elsewhere (a CI log, nohup,
a notebook's captured stderr) a plain line at every tenth of the work with the elapsed time and an
estimate of the time left; nothing at all after `set_quiet(True)` (`twir --quiet`)."""

from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

__all__ = ["Progress", "progress_bar", "ProgressFn", "set_quiet", "is_quiet", "LINE_STEPS"]

ProgressFn = Callable[[int, int], None]
"""Called as progress(done, total) with counts of control periods (or other units)."""

LINE_STEPS = 10
"""Off a terminal, one line each time the work crosses another 1/LINE_STEPS of its total (the last at the end)."""

_QUIET = [False]


def set_quiet(quiet: bool) -> None:
    """No progress at all from now on (True), or as the stream allows (False, the default)."""
    _QUIET[0] = bool(quiet)


def is_quiet() -> bool:
    """Whether progress is switched off (`set_quiet`)."""
    return _QUIET[0]


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds // 60:.0f} min {seconds % 60:02.0f} s"
    return f"{seconds // 3600:.0f} h {seconds % 3600 // 60:02.0f} min"


class Progress:
    """Progress of `total` units of work labelled `label` (see the module docstring).

    `set(done, total)` says how far the work is, `advance(n)` adds n units done, `close()` ends the
    bar (a plain stream gets its last line when the work is complete). `total` may come later (on
    the first `set`); `stream` defaults to sys.stderr, `tty` to whether the stream is a terminal.
    """

    def __init__(self, label: str, unit: str = "step", total: int | None = None, *, stream: TextIO | None = None,
                 tty: bool | None = None) -> None:
        self.label, self.unit, self.total = label, unit, total
        self.stream = sys.stderr if stream is None else stream
        self.quiet = is_quiet()
        self.tty = (self.stream.isatty() if hasattr(self.stream, "isatty") else False) if tty is None else tty
        self.done = 0
        self._bar = None
        self._start = time.monotonic()
        self._next_line = 1  # the next tenth of the work that gets a line

    def set(self, done: int, total: int | None = None) -> None:
        """The work is `done` units of `total` (total: as before if None)."""
        if total is not None:
            self.total = total
        self.done = done
        if self.quiet:
            return
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm

                tqdm.monitor_interval = 0  # no monitor thread: a pool may fork its workers from this process
                self._bar = tqdm(total=self.total, desc=self.label, unit=self.unit, leave=False, file=self.stream)
            self._bar.update(done - self._bar.n)
            return
        if not self.total:
            return
        crossed = False
        while self._next_line <= LINE_STEPS and done * LINE_STEPS >= self._next_line * self.total:
            self._next_line += 1
            crossed = True
        if crossed:  # one line however many tenths this step crossed
            self._line()

    def advance(self, n: int = 1) -> None:
        """n more units done."""
        self.set(self.done + n)

    def _line(self) -> None:
        elapsed = time.monotonic() - self._start
        total = self.total or 0
        share = self.done / total if total else 0.0
        left = f", ~{_duration(elapsed * (1 - share) / share)} left" if 0 < share < 1 else ""
        print(f"{self.label}: {100 * share:.0f} % ({self.done}/{total} {self.unit}), {_duration(elapsed)} elapsed{left}",
              file=self.stream, flush=True)

    def close(self) -> None:
        """End the progress display (a bar is removed; lines stay where they were written)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def progress_bar(label: str, unit: str = "step", *, stream: TextIO | None = None) -> tuple[ProgressFn, Callable[[], None]]:
    """A progress callback `update(done, total)` and a `close()` to call when the work ends
    (`stream`: where the progress goes, sys.stderr by default; see `Progress`)."""
    p = Progress(label, unit, stream=stream)
    return p.set, p.close
