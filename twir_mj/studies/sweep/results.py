"""The results file of a sweep, DIR/results.jsonl, read back: bounded, bad lines skipped.

Each finished run appends one JSON line at once (a stable id from its values, the values, the
controller, status, reason and summary figures: `twir_mj.studies.sweep.run`); rerunning the same
sweep into DIR skips the ids already there (`read_results`), so a killed sweep loses only the runs
in flight. A torn last line (no newline) is what a kill leaves, not a bad line.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from twir_mj.errors import BadInput, ScenarioError
from twir_mj.readers import read_bounded
from twir_mj.studies.sweep.executors import STATUSES
from twir_mj.studies.sweep.expansion import Run
from twir_mj.studies.sweep.spec import MAX_RESULTS_BYTES

__all__ = ["read_results", "RESULTS_FILE", "MAX_LINE_BYTES"]

RESULTS_FILE = "results.jsonl"
"""DIR's results: one JSON line per finished run."""
MAX_LINE_BYTES = 8192
"""Most bytes of one line of results.jsonl read back (a line is its values, ≤ MAX_VALUES_CHARS, and
LINE_OVERHEAD): a longer line is not a sweep's, and is skipped."""


class _Bad:
    """Bad lines of a results file: how many, and the first (its line number and why)."""

    def __init__(self) -> None:
        self.count = 0
        self.first = ""

    def add(self, number: int, why: str) -> None:
        self.count += 1
        self.first = self.first or f"line {number}: {why}"


def _row_problem(row: Any, runs: Mapping[str, Run] | None) -> str | None:
    """Why a parsed line is not a result of this sweep's (None: it is one, or another sweep's)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    rid = row.get("id")
    if not isinstance(rid, str):
        return "no id string"
    if row.get("status") not in STATUSES:
        return f"no status of {', '.join(STATUSES)}"
    if not isinstance(row.get("values"), dict):
        return "values is not a mapping"
    controller = row.get("controller")
    if controller is not None and not isinstance(controller, str):
        return "controller is not a string"
    run = runs.get(rid) if runs is not None else None
    if run is not None and (row["values"] != dict(run.values) or controller != run.controller):
        return "its values or controller are not those of its id"
    return None


def _parse_results(data: bytes, runs: Mapping[str, Run] | None) -> tuple[dict[str, dict[str, Any]], _Bad, int]:
    """(the rows by id, the bad lines, the length of the whole lines): the rows of `runs` only when
    given. A torn last line (no newline) is not counted bad: it is what a kill leaves."""
    done: dict[str, dict[str, Any]] = {}
    bad = _Bad()
    whole = data.rfind(b"\n") + 1
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, 1):
        torn = number == len(lines)
        if not raw.strip():
            continue
        why = None
        row: Any = None
        if len(raw) > MAX_LINE_BYTES:
            why = f"longer than {MAX_LINE_BYTES} bytes"
        else:
            try:
                row = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError):
                why = "not JSON text"
        why = why or _row_problem(row, runs)
        if why is None:
            if runs is None or row["id"] in runs:
                done[row["id"]] = row
            if torn:
                whole = len(data)  # a complete line that only lacks its newline
        elif not torn:
            bad.add(number, why)
    return done, bad, whole


def _results_fail(path: Path) -> Callable[[str, str], BadInput]:
    return lambda key, expected: ScenarioError(str(path), key, expected)


def _read_results_file(path: Path) -> bytes:
    """The bytes of results.jsonl (b"" when absent), bounded; ScenarioError when it is unusable."""
    if not os.path.lexists(path):
        return b""
    return read_bounded(path, MAX_RESULTS_BYTES, _results_fail(path),
                        limit_text=f"expected at most {MAX_RESULTS_BYTES >> 20} MiB (one sweep's results); "
                                   "choose a new --out")


def read_results(out: Path, runs: Sequence[Run] | None = None) -> dict[str, dict[str, Any]]:
    """The finished runs of DIR/results.jsonl by id (of `runs` only, when given); bad lines and a
    torn last line are skipped. ScenarioError when the file is not a regular file or too large."""
    by_id = {r.id: r for r in runs} if runs is not None else None
    return _parse_results(_read_results_file(Path(out) / RESULTS_FILE), by_id)[0]
