"""`twir tune TUNE.yaml -o DIR [--workers N] [--plant P] [--force]`: tune a controller's options over
a scenario distribution with Optuna; DIR/study.db (resumable), best.yaml, index.md, index.html."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twir_mj.commands.options import add_out, add_plant, add_workers
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser", "TUNES_FOLDER"]

TUNES_FOLDER = "sweeps/tunes"
"""The shipped tune files' folder under scenarios/ (inside sweeps/: a tune file is no scenario)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="tune a controller's options over a scenario distribution (Optuna TPE); "
                                    "study.db (resumable), best.yaml, index.md")
    p.add_argument("tune", help="tune YAML file, or a shipped tune's name (e.g. sweeps/tunes/robust_floor)")
    add_out(p, help="output directory; rerunning the same tune into it resumes its study (more trials: raise trials:)")
    add_workers(p, 1, help="worker processes sharing the study (default 1: one process, the same trials every time)")
    p.add_argument("--force", action="store_true",
                   help="start --out afresh when its study.db is another tune's (the files a tune wrote are removed)")
    add_plant(p)
    p.set_defaults(func=_run)


def _resolve(name: str) -> str:
    """A file, or a shipped tune's name (sweeps/tunes/robust_floor, the files of scenarios/sweeps/tunes/) resolved to
    its file ("did you mean" for a typo)."""
    from twir_mj.resources import resolve_scenario, scenarios_dir

    folder = Path(str(scenarios_dir())) / TUNES_FOLDER
    shipped = {f"{TUNES_FOLDER}/{p.stem}": p for p in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}
    return str(resolve_scenario(name, shipped=shipped, what="tune"))


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output import provenance
    from twir_mj.progress import Progress
    from twir_mj.studies.sweep.executors import usable_cpus
    from twir_mj.studies.tune.run import run_tune

    started = provenance.collect()
    if args.workers < 1:
        raise UsageError(f"--workers: expected a positive number of processes (got {args.workers})")
    workers = args.workers
    if workers > usable_cpus():
        print(f"twir: note: --workers {workers}: capped at {usable_cpus()}, the CPUs this process may use", file=sys.stderr)
        workers = usable_cpus()
    bar = Progress(label="tune", unit="trial")
    before = [0]

    def announce(done: int, trials: int, recovered: list[int]) -> None:
        before[0] = done
        again = f"; trials {', '.join(map(str, recovered))} left running by a kill are asked again" if recovered else ""
        print(f"{trials} trials: {done} done, {max(0, trials - done)} to run{again}", flush=True)
        bar.set(0, max(0, trials - done))

    def progress(done: int, trials: int) -> None:
        bar.set(done - before[0])

    try:
        result = run_tune(_resolve(args.tune), Path(args.out), plant=args.plant, workers=workers, force=args.force,
                          progress=progress, provenance=started, announce=announce)
    finally:
        bar.close()
    sc = result.scores
    o = result.spec.objective
    line = f"{o.aggregate} {o.metric}: defaults {sc['train']['default'].score.value:.4g} (train), " \
           f"{sc['test']['default'].score.value:.4g} (held out)"
    if result.best is not None:
        line += f"; best, trial {result.best.number}: {sc['train']['best'].score.value:.4g} (train), " \
                f"{sc['test']['best'].score.value:.4g} (held out)"
    print(line)
    out = Path(args.out)
    for name in ("best.yaml", "index.md", "index.html", "study.db"):
        if (out / name).exists():
            print(f"  {out / name}")
    return EXIT_OK
