"""The sweep's folder DIR: its fingerprint (DIR/sweep.json), whether DIR may take a sweep, and
what makes it self-describing.

DIR holds the sweep's fingerprint (the sweep file's digest, the plant, the overrides, and the
files the sweep wrote): another sweep into it is refused unless `force`, which removes those files
first (`check_folder`). Once a sweep is accepted DIR gets a copy of the sweep file, the base
scenario resolved and provenance (`_Described`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from twir_mj.errors import ScenarioError, UsageError
from twir_mj.readers import read_bounded
from twir_mj.scenario.overrides import Override
from twir_mj.scenario.yaml_input import one_line
from twir_mj.studies.sweep.expansion import Run
from twir_mj.studies.sweep.results import RESULTS_FILE, _parse_results, _read_results_file

__all__ = ["fingerprint", "check_folder", "record_files", "map_name", "FINGERPRINT_FILE", "SUMMARY_FILE",
           "SWEEP_COPY", "MAX_FINGERPRINT_BYTES"]

FINGERPRINT_FILE = "sweep.json"
"""The sweep's fingerprint in DIR (what sweep ran there, on which plant, with which overrides) and
the list of files it wrote there (what `force` removes)."""
SUMMARY_FILE = "summary.md"
"""The report of the sweep (twir_mj.studies.sweep.report)."""
SWEEP_COPY = "sweep.yaml"
"""DIR's copy of the sweep file, byte for byte as given."""
MAX_FINGERPRINT_BYTES = 1024**2
"""Most bytes of DIR/sweep.json read back (a few hundred bytes and the names of the files written)."""


def fingerprint(sweep_bytes: bytes, context: str, plant: str, overrides: Sequence[Override]) -> dict[str, Any]:
    """What identifies a sweep in DIR: the sweep file's content digest, the context every run
    shares (`context_digest`: the base with the overrides, `set`, the plant), the plant and the
    overrides as given; `digest` over all of them."""
    data = {"sweep_sha256": hashlib.sha256(sweep_bytes).hexdigest(), "context": context, "plant": plant,
            "overrides": [label.removeprefix("--set ") for _k, _v, label in overrides]}
    data["digest"] = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    return data


def _read_fingerprint(out: Path) -> dict[str, Any] | None:
    """DIR/sweep.json as written by a sweep (None when absent); UsageError when it is not one."""
    path = out / FINGERPRINT_FILE
    if not os.path.lexists(path):
        return None
    fail = lambda key, expected: UsageError(f"--out: {path}: {expected}; choose a new --out, or --force to start "  # noqa: E731
                                            "it afresh")
    data = read_bounded(path, MAX_FINGERPRINT_BYTES, fail)
    try:
        stored = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        stored = None
    if not (isinstance(stored, dict) and isinstance(stored.get("digest"), str) and isinstance(stored.get("files"), list)
            and all(isinstance(f, str) for f in stored["files"])):
        raise fail("(file)", "expected a sweep's fingerprint (JSON with digest and files)")
    return stored


def _differs(stored: Mapping[str, Any], mine: Mapping[str, Any]) -> str:
    """What tells the stored sweep from this one, in a few words."""
    parts = []
    if stored.get("sweep_sha256") != mine["sweep_sha256"]:
        parts.append(f"another sweep file ({one_line(str(stored.get('sweep_file', '?')), 60)})")
    if stored.get("plant") != mine["plant"]:
        parts.append(f"on {one_line(str(stored.get('plant')), 20)}, not {mine['plant']}")
    if stored.get("overrides") != mine["overrides"]:
        parts.append("other --set overrides")
    return ", ".join(parts) or "another base scenario"


def map_name(controller: str) -> str:
    """The file name of a controller's map in DIR: map_<kind>.png (characters other than letters,
    digits, `_`, `-` and `.` replaced by `_`)."""
    return "map_" + re.sub(r"[^A-Za-z0-9_.-]", "_", controller).lstrip(".") + ".png"


def _safe_name(name: str) -> bool:
    """A plain file name directly in DIR (what a sweep writes there), nothing with a path in it."""
    return bool(name) and Path(name).name == name and name not in (".", "..") and "/" not in name and "\\" not in name


def _written_before(out: Path, stored: Mapping[str, Any] | None, force: bool) -> list[str]:
    """The files an earlier sweep wrote in DIR that `force` removes: those its fingerprint lists;
    without one (a folder of an earlier version of twir), results.jsonl, summary.md and the maps
    of the controllers its results name."""
    if stored is not None and "files" in stored:
        return [f for f in stored["files"] if _safe_name(f)]
    names = [RESULTS_FILE, SUMMARY_FILE, FINGERPRINT_FILE]
    if force and (out / RESULTS_FILE).is_file():
        rows = _parse_results(_read_results_file(out / RESULTS_FILE), None)[0]
        names += sorted({map_name(str(r.get("controller"))) for r in rows.values()})
    return names


def check_folder(out: Path, mine: Mapping[str, Any], by_id: Mapping[str, Run], force: bool) -> list[str]:
    """Whether `out` may receive this sweep (UsageError, one line, when it holds another one and
    not `force`); the files to remove first (with `force`: what the earlier sweep wrote)."""
    try:
        stored = _read_fingerprint(out)
    except UsageError:
        if not force:
            raise
        stored = None
    if force:
        return _written_before(out, stored, force) if out.is_dir() else []
    if stored is not None:
        if stored["digest"] != mine["digest"]:
            raise UsageError(f"--out: {out} holds another sweep ({_differs(stored, mine)}); choose a new --out, or "
                             "--force to start it afresh (its results and maps are removed)")
        return []
    if (out / RESULTS_FILE).is_file():  # an earlier version's sweep, without a fingerprint: this one if
        rows = _parse_results(_read_results_file(out / RESULTS_FILE), None)[0]  # any of its runs is (a damaged
        if rows and not any(rid in by_id for rid in rows):  # line of another id is skipped, as ever)
            raise UsageError(f"--out: {out} holds another sweep's results (none of its {len(rows)} runs is this "
                             "sweep's); choose a new --out, or --force to start it afresh")
    return []


def record_files(out: Path, names: Sequence[str]) -> None:
    """Add file names to those DIR/sweep.json lists as the sweep's (what `force` removes)."""
    path = Path(out) / FINGERPRINT_FILE
    stored = _read_fingerprint(Path(out)) or {}
    files = list(dict.fromkeys([*stored.get("files", []), *(n for n in names if _safe_name(n))]))
    from twir_mj.output.files import write_json

    write_json(path, {**stored, "files": files})


@dataclass(frozen=True)
class _Described:
    """What makes DIR self-describing, written once the sweep is accepted: its fingerprint, the
    sweep file's bytes, the base (resolved), provenance; and the earlier sweep's files to remove."""

    fingerprint: Mapping[str, Any]
    sweep_bytes: bytes
    base: Mapping[str, Any]
    base_source: str
    provenance: Mapping[str, Any]
    stale: Sequence[str]

    def write(self, out: Path) -> None:
        """Remove the stale files, then write sweep.json, sweep.yaml, scenario.yaml, provenance.json."""
        from twir_mj.output import provenance as prov
        from twir_mj.output.files import write_atomic, write_json

        for name in self.stale:
            target = out / name
            if target.is_file() or target.is_symlink():
                target.unlink()
        (out / RESULTS_FILE).touch()  # first: a folder with it is a sweep's, whatever a kill leaves
        written = [RESULTS_FILE, FINGERPRINT_FILE, SWEEP_COPY, prov.SCENARIO_YAML, prov.PROVENANCE_JSON]
        stored = {} if self.stale else (_read_fingerprint(out) or {})
        write_json(out / FINGERPRINT_FILE, dict(self.fingerprint) | {
            "files": list(dict.fromkeys([*stored.get("files", []), *written]))})
        write_atomic(out / SWEEP_COPY, lambda fh: fh.write(self.sweep_bytes), ".yaml")
        prov.write_scenario(out, _resolved(self.base, self.base_source))
        prov.write(out, self.provenance)


def _resolved(base: Mapping[str, Any], source: str) -> Any:
    """The base scenario as a Scenario (every default filled in), or its mapping as it is when the
    base alone is not a valid scenario (only the sweep's `set` or axes make it one)."""
    from twir_mj.scenario.schema import parse_scenario

    try:
        return parse_scenario(dict(base), source)
    except ScenarioError:
        return dict(base)
