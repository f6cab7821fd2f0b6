"""`twir sweep SWEEP.yaml --out DIR [--workers N] [--plant P] [--executor local|ray [--address ADDR]]`:
many runs, resumable, with maps."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twir_mj.commands.options import add_plant
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="run a sweep of scenarios (grid, random draws, controllers); results.jsonl, summary.md, maps")
    p.add_argument("sweep", help="sweep YAML file (e.g. scenarios/sweeps/case3_uncertainty.yaml)")
    p.add_argument("--out", required=True, help="output directory; rerunning into it skips the finished runs")
    p.add_argument("--workers", type=int, default=None,
                   help="runs at a time: local worker processes (default: CPU count, at most 4), or with "
                        "--executor ray the most runs in flight (default: two per cluster CPU)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: a process pool on this machine (default); ray: tasks on a Ray cluster "
                        "(pip install 'twir_mj[cluster]')")
    p.add_argument("--address", default=None,
                   help="with --executor ray: the cluster's address (e.g. 10.0.0.5:6379 or auto; default: a "
                        "local Ray started for the sweep)")
    add_plant(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from twir_mj.outputs import check_output_folder
    from twir_mj.sweep import RESULTS_FILE, count_runs, first_valid_scenario, load_sweep, run_sweep
    from twir_mj.sweep_exec import usable_cpus
    from twir_mj.sweep_report import write_report

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a positive number of processes (got {args.workers})")
    if args.address is not None and args.executor != "ray":
        raise UsageError("--address: only with --executor ray")
    workers = args.workers
    if args.executor == "local":
        cpus = usable_cpus()
        if workers is None:
            workers = min(4, cpus)
        elif workers > cpus:  # more processes than cores only share them, each with its own memory
            print(f"twir: note: --workers {workers}: capped at {cpus}, the CPUs this process may use", file=sys.stderr)
            workers = cpus
    out = Path(args.out)
    check_output_folder(out, (RESULTS_FILE,), what="a twir sweep")  # before anything reads or runs
    spec, base, _ = load_sweep(args.sweep)
    tqdm.monitor_interval = 0  # no monitor thread: the local pool forks its workers from this process
    bar = tqdm(total=count_runs(spec), desc="sweep", unit="run", disable=not sys.stderr.isatty(), leave=False)

    def progress(counts: dict[str, int], total: int) -> None:
        bar.n = counts["done"]
        bar.set_postfix_str(f"fell {counts.get('fell', 0)}, diverged {counts.get('diverged', 0)}, failed {counts.get('failed', 0)}")
        bar.refresh()

    try:
        rows = run_sweep(args.sweep, out, plant=args.plant, workers=workers, executor=args.executor,
                         address=args.address, progress=progress)
    finally:
        bar.close()
    first = first_valid_scenario(spec, base, args.sweep)  # the plant and period the theory is drawn for
    plant = first.plant.model_dump(exclude_unset=True) if first is not None else None
    period = first.control_period if first is not None else 1e-3
    paths = write_report(rows, list(spec.grid), out, title=spec.description or Path(args.sweep).stem,
                         base_plant=plant, control_period=period)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("completed", "fell", "diverged", "failed")}
    print(f"{len(rows)} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + f" → {out / RESULTS_FILE}")
    for p in paths:
        print(f"  {p}")
    return EXIT_OK
