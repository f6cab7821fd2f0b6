"""Running a tune into its folder (`run_tune`): load and check it, open (or resume) its study, run
the trials in `workers` processes sharing DIR/study.db, then score the defaults and the best
options on the training and the held-out conditions and write the report.

Workers are processes on this machine, each asking and telling trials on the same SQLite study
(Optuna's way of sharing a study). Ray is not used: a trial's conditions run one after another
so that a hopeless trial stops at its first failing condition, and Optuna shares trials between
machines through a database server, not through the sweep's task executor (docs/tuning.md).
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from twir_mj.errors import UsageError
from twir_mj.studies.tune import study as st
from twir_mj.studies.tune.objective import Condition, Score, check_tune, value_at, evaluate, score, with_params
from twir_mj.studies.tune.spec import TuneSpec, load_tune, search_key

__all__ = ["run_tune", "TuneResult", "Evaluation", "LOCK_FILE", "TUNE_COPY", "OUTPUT_FILES"]

LOCK_FILE = "tune.lock"
TUNE_COPY = "tune.yaml"
OUTPUT_FILES = (st.STUDY_FILE, LOCK_FILE, TUNE_COPY, "best.yaml", "evaluation.json", "index.md", "index.html",
                "history.png", "importances.png", "provenance.json")
"""The files a tune writes into DIR (what --force removes)."""


@dataclass(frozen=True)
class Evaluation:
    """One set of options scored on a set of conditions, with each condition's row."""

    score: Score
    rows: list[dict[str, Any]]


@dataclass
class TuneResult:
    """What a tune found: the study, its best trial (None: none completed) and the four scores."""

    spec: TuneSpec
    study: Any
    best: Any | None
    defaults: dict[str, Any]
    """Each searched option's value in the base's controller (the kind's default where unset)."""
    best_controller: dict[str, Any] | None
    scores: dict[str, dict[str, Evaluation]] = field(default_factory=dict)
    """"train"/"test" → "default"/"best" → Evaluation."""
    recovered: list[int] = field(default_factory=list)
    wall_s: float = 0.0
    trials_before: int = 0


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold DIR/tune.lock: a second tune into DIR while this one runs is refused (UsageError)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(out / LOCK_FILE, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise UsageError(f"--out: another twir tune is writing {out} (its {LOCK_FILE} is held)") from None
        yield


def _worker(out: Path, spec: TuneSpec, train: Sequence[Condition], lists: Mapping[str, list[Any]], plant: str,
            source: str, mine: str) -> None:
    """A worker process: its own connection to the study, the same trial loop."""
    from twir_mj.studies.sweep.executors import _init_worker

    _init_worker()
    study = st.open_study(out, spec, mine)
    st.optimize(study, spec, train, lists, plant, source)
    st.close(study)


def _evaluate_task(task: tuple[dict[str, Any], str, str, TuneSpec]) -> dict[str, Any]:
    return evaluate(*task)


def _evaluate(conds: Sequence[Condition], params: Mapping[str, Any], lists: Mapping[str, list[Any]], plant: str,
              spec: TuneSpec, source: str, workers: int, label: str) -> Evaluation:
    """`params` on every condition (a local pool when workers > 1), scored."""
    tasks = [(with_params(c.data, params, lists, source), f"{source} [{label} {k}]", plant, spec)
             for k, c in enumerate(conds)]
    if workers > 1 and len(tasks) > 1:
        from twir_mj.studies.sweep.executors import _context, _init_worker

        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=_context({plant}),
                                 initializer=_init_worker) as pool:
            rows = list(pool.map(_evaluate_task, tasks))
    else:
        rows = [_evaluate_task(t) for t in tasks]
    return Evaluation(score(rows, spec), rows)


def _start_workers(n: int, args: tuple[Any, ...], plant: str) -> list[Any]:
    from twir_mj.studies.sweep.executors import _context

    procs = []
    for _ in range(n):
        p = _context({plant}).Process(target=_worker, args=args, daemon=True)
        p.start()
        procs.append(p)
    return procs


def _clear(out: Path) -> None:
    """--force: remove the files a tune wrote into `out`."""
    for name in OUTPUT_FILES:
        p = out / name
        if p.is_file():
            p.unlink()
    for p in out.glob(f"{st.STUDY_FILE}-*"):  # SQLite's journal
        p.unlink()


def run_tune(path: str | Path, out: str | Path, *, plant: str = "mujoco", workers: int = 1, force: bool = False,
             progress: Callable[[int, int], None] | None = None, provenance: Mapping[str, Any] | None = None,
             announce: Callable[[int, int, list[int]], None] | None = None) -> TuneResult:
    """Run the tune file `path` into `out` (module docstring) and write its report; returns the result.

    Refused before anything is written (BadInput): `out` (a folder of the user's), the tune file and
    every condition (`check_tune`), a study.db of another tune (unless `force`), a second tune into
    `out` while one runs. `announce(done, trials, recovered)` is called once before any trial,
    `progress(finished, trials)` after each trial this process runs."""
    from twir_mj.output import provenance as prov
    from twir_mj.output.files import check_output_folder
    from twir_mj.studies.tune.report import write_report

    started = time.perf_counter()
    info = dict(provenance) if provenance is not None else prov.collect()
    out = Path(out)
    check_output_folder(out, (st.STUDY_FILE,), what="a twir tune")
    path = Path(path)
    spec, base, base_source = load_tune(path)
    train, test, lists = check_tune(spec, base, str(path), base_source, plant)
    mine = st.fingerprint(spec, base, plant)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot write {out} ({exc.strerror or exc})") from None
    with _locked(out):
        if force:
            _clear(out)
        study = st.open_study(out, spec, mine)
        shutil.copyfile(path, out / TUNE_COPY)
        before = st.finished(study)
        recovered = st.recover(study)
        if announce is not None:
            announce(before, spec.trials, recovered)
        st.close(study)
        extra = max(0, min(workers, spec.trials - before) - 1)
        procs = _start_workers(extra, (out, spec, train, lists, plant, str(path), mine), plant) if extra else []
        try:
            study = st.open_study(out, spec, mine)
            st.optimize(study, spec, train, lists, plant, str(path),
                        None if progress is None else (lambda n: progress(n, spec.trials)))
            for p in procs:
                p.join()
        except BaseException:
            for p in procs:
                p.terminate()
            raise
        failed = [p.exitcode for p in procs if p.exitcode != 0]
        if failed:
            print(f"twir: warning: {len(failed)} tune worker(s) ended with exit code {failed[0]}; their running "
                  "trials are recovered on the next run", file=sys.stderr)
        result = _result(study, spec, train, test, lists, plant, str(path), workers)
        result.recovered, result.trials_before = recovered, before
        result.wall_s = time.perf_counter() - started
        write_report(result, out, path, info)
        st.close(study)
    return result


def _result(study: Any, spec: TuneSpec, train: Sequence[Condition],
            test: Sequence[Condition], lists: Mapping[str, list[Any]], plant: str, source: str,
            workers: int) -> TuneResult:
    """The best trial and the defaults scored on the training and held-out conditions."""
    from twir_mj.scenario.schema import parse_scenario

    best = st.best_trial(study, spec.objective.direction)
    controller = train[0].data.get("controller", {})
    validated = {"controller": parse_scenario(train[0].data, source, default_name="run").controller.model_dump(mode="json")}
    defaults = {}
    for key in spec.search:
        plain, index = search_key(key)
        held = value_at(validated, plain)
        defaults[key] = held[index] if index is not None and isinstance(held, list) else held
    result = TuneResult(spec, study, best, defaults, None)
    result.scores["train"] = {"default": _evaluate(train, {}, lists, plant, spec, source, workers, "default train")}
    result.scores["test"] = {"default": _evaluate(test, {}, lists, plant, spec, source, workers, "default test")}
    if best is not None:
        result.best_controller = with_params({"controller": controller}, best.params, lists, source)["controller"]
        result.scores["train"]["best"] = _evaluate(train, best.params, lists, plant, spec, source, workers, "best train")
        result.scores["test"]["best"] = _evaluate(test, best.params, lists, plant, spec, source, workers, "best test")
    return result
