"""Progress of long runs: a tqdm bar on stderr when it is a terminal, silent otherwise."""

from __future__ import annotations

import sys
from typing import Callable

__all__ = ["progress_bar", "ProgressFn"]

ProgressFn = Callable[[int, int], None]
"""Called as progress(done, total) with counts of control periods (or other units)."""


def progress_bar(label: str, unit: str = "step") -> tuple[ProgressFn, Callable[[], None]]:
    """A progress callback `update(done, total)` and a `close()` to call when the work ends."""
    from tqdm import tqdm

    bar: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bar:
            bar.append(tqdm(total=total, desc=label, unit=unit, disable=not sys.stderr.isatty(), leave=False))
        bar[0].update(done - bar[0].n)

    def close() -> None:
        if bar:
            bar[0].close()

    return update, close
