"""Running a sweep into its folder (`run_sweep`): load, expand and validate it, read back what is
done, then run the rest and append each finished run's line to DIR/results.jsonl at once.

Runs execute in this process, in a local pool of worker processes (`workers`) or on a Ray
cluster (`executor="ray"`): see `twir_mj.studies.sweep.executors`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence, overload

import numpy as np

from twir_mj.errors import UsageError
from twir_mj.readers import read_bounded
from twir_mj.scenario.yaml_input import MAX_BYTES as YAML_MAX_BYTES
from twir_mj.studies.sweep.executors import ENGINES, EXECUTORS, RayExecutor, Task, run_local, run_local_batch
from twir_mj.studies.sweep.expansion import Run, context_digest, expand, scenario_data
from twir_mj.studies.sweep.folder import _Described, check_folder, fingerprint
from twir_mj.studies.sweep.results import RESULTS_FILE, _Bad, _parse_results, _read_results_file, _results_fail
from twir_mj.studies.sweep.spec import SweepSpec, load_sweep, parse_overrides
from twir_mj.studies.sweep.validate import validate_runs

__all__ = ["run_sweep"]

BATCH_THREADS = 1
"""MuJoCo threads of each worker's batch (see docs/sweeps.md: on 2 cores, 2 workers of 1 thread
beat 1 worker of 2)."""


def run_sweep(
    path: str | Path,
    out: str | Path,
    *,
    plant: str = "mujoco",
    workers: int | None = 1,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[dict[str, int], int], None] | None = None,
    warn: Callable[[str], None] | None = None,
    overrides: Sequence[str] = (),
    force: bool = False,
    provenance: Mapping[str, Any] | None = None,
    announce: Callable[[int, int], None] | None = None,
    engine: str | None = None,
) -> list[dict[str, Any]]:
    """Run every unfinished run of the sweep file `path` into `out`; returns all result lines.

    `overrides`: `--set KEY=VALUE` texts applied to the base scenario. `out` holds this sweep's
    fingerprint (FINGERPRINT_FILE), a copy of the sweep file (SWEEP_COPY), the base scenario
    resolved (scenario.yaml) and `provenance` (provenance.json; default: collected now); an `out`
    holding another sweep is refused unless `force`, which removes the files that sweep wrote
    first. `announce(done, to_run)` is called once before any run; `progress(counts, total)` after
    each.

    executor "local": `workers` processes (≤ 1: in this process; at most the CPUs this process may
    use), each stepping its share of the runs in lockstep chunks (`engine` "batch", the default:
    `twir_mj.batch.simulate_batch`) or one at a time ("single"); the same result lines either
    way, apart from wall_time_s. "ray": Ray tasks on the cluster at `address` (None: a local Ray), at most `workers` in
    flight (None: two per cluster CPU). Everything that can be refused is refused before anything
    is written (BadInput): the options, `out` (a folder of the user's), the sweep and every run's
    scenario (`validate_runs`), an unusable results.jsonl. Bad lines of results.jsonl are skipped,
    and said in one line to `warn` (default: stderr); their runs run again.
    """
    from twir_mj.output.files import check_output_folder

    if executor not in EXECUTORS:
        raise UsageError(f"--executor: expected one of {', '.join(EXECUTORS)} (got {executor!r})")
    if address is not None and executor != "ray":
        raise UsageError("--address: only with --executor ray")
    if engine is not None and engine not in ENGINES:
        raise UsageError(f"--engine: expected one of {', '.join(ENGINES)} (got {engine!r})")
    if engine == "batch" and executor == "ray":
        raise UsageError("--engine batch: only with --executor local (Ray runs each run as its own task)")
    engine = engine or ("single" if executor == "ray" else "batch")
    from twir_mj.output import provenance as prov

    info = dict(provenance) if provenance is not None else prov.collect()
    out = Path(out)
    check_output_folder(out, (RESULTS_FILE,), what="a twir sweep")
    parsed = parse_overrides(overrides)
    spec, base, source = load_sweep(path, parsed)
    sweep_bytes = read_bounded(Path(path), YAML_MAX_BYTES, _results_fail(Path(path)))
    context = context_digest(base, spec, plant)
    runs = expand(spec, context, str(path))
    durations = validate_runs(spec, base, runs, str(path), source, parsed, plant=plant)
    by_id = {r.id: r for r in runs}
    mine = fingerprint(sweep_bytes, context, plant, parsed) | {"sweep_file": str(path)}
    stale = check_folder(out, mine, by_id, force)
    results = out / RESULTS_FILE
    data = _read_results_file(results)
    done, bad, whole = _parse_results(data, by_id)
    if force:
        done, bad, whole = {}, _Bad(), len(data)
    if bad.count:
        say = warn or (lambda text: print(text, file=sys.stderr))
        say(f"twir: warning: {results}: {bad.count} bad line{'s' * (bad.count > 1)} skipped ({bad.first}); "
            "their runs run again")
    with contextlib.ExitStack() as stack:  # Ray is reached (or refused) before anything is written
        ray = stack.enter_context(RayExecutor(address)) if executor == "ray" else None
        described = _Described(mine, sweep_bytes, base, source, info, stale)
        return _run(spec, base, runs, durations, done, whole if len(data) != whole else None, source, str(path), out,
                    plant, workers, ray, progress, described, announce, engine)


class _Tasks(Sequence[Task]):
    """The tasks of `runs`, built one at a time as they are submitted (a sweep's scenarios are
    never all held at once)."""

    def __init__(self, build: Callable[[Run], Task], runs: list[Run]) -> None:
        self._build, self._runs = build, runs

    def __len__(self) -> int:
        return len(self._runs)

    @overload
    def __getitem__(self, i: int) -> Task: ...

    @overload
    def __getitem__(self, i: slice) -> list[Task]: ...

    def __getitem__(self, i: int | slice) -> Task | list[Task]:
        if isinstance(i, slice):
            return [self._build(r) for r in self._runs[i]]
        return self._build(self._runs[i])

    def __iter__(self) -> Iterator[Task]:
        return (self._build(r) for r in self._runs)


def _run(
    spec: SweepSpec,
    base: dict[str, Any],
    runs: list[Run],
    durations: list[float],
    done: dict[str, dict[str, Any]],
    torn_at: int | None,
    source: str,
    path: str,
    out: Path,
    plant: str,
    workers: int | None,
    ray: RayExecutor | None,
    progress: Callable[[dict[str, int], int], None] | None,
    described: _Described,
    announce: Callable[[int, int], None] | None,
    engine: str = "batch",
) -> list[dict[str, Any]]:
    """run_sweep's work once the sweep is loaded and validated, results read and the executor open."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot write {out} ({exc.strerror or exc})") from None
    order = sorted(range(len(runs)), key=lambda i: -durations[i])  # longest first, ties in sweep order
    todo = [runs[i] for i in order if runs[i].id not in done]
    counts = {"done": len(runs) - len(todo), "fell": 0, "failed": 0}
    for row in done.values():
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    tasks = _Tasks(lambda r: (scenario_data(base, spec, r, path), f"{source} [{r.id}]", plant, r.id), todo)
    by_id = {r.id: r for r in runs}
    results = out / RESULTS_FILE
    described.write(out)
    if announce is not None:
        announce(counts["done"], len(todo))
    if torn_at is not None:  # the line a kill tore: cut off, so no later resume meets it again
        os.truncate(results, torn_at)
    if results.is_file() and results.stat().st_size:
        with open(results, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            ended = fh.read(1) == b"\n"
        if not ended:  # a whole last line without its newline: end it
            with open(results, "a", encoding="utf-8") as fh:
                fh.write("\n")
    with open(results, "a", encoding="utf-8") as fh:

        def record(row: dict[str, Any]) -> None:
            run = by_id[row["id"]]
            line = {"id": run.id, "values": dict(run.values), "controller": run.controller, "plant": plant} | row
            fh.write(json.dumps(_finite(line), ensure_ascii=False, allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            done[run.id] = line
            counts["done"] += 1
            counts[line["status"]] = counts.get(line["status"], 0) + 1
            if progress is not None:
                progress(counts, len(runs))

        if ray is not None:
            ray.run(tasks, record, max_in_flight=workers, ordered=True)
        elif engine == "batch":
            run_local_batch(tasks, record, workers or 1, threads=BATCH_THREADS, ordered=True)
        else:
            run_local(tasks, record, workers or 1, ordered=True)
    return [done[r.id] for r in runs]


def _finite(v: Any) -> Any:
    """Plain JSON: numpy scalars as numbers, non-finite numbers as null."""
    if isinstance(v, dict):
        return {str(k): _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
