"""`twir sweep SWEEP.yaml -o DIR [--set KEY=VALUE] [--workers N] [--plant P] [--force]
[--executor local|ray [--address ADDR]] [--engine batch|single]`: many runs, resumable, with maps; DIR describes itself
(sweep.json, sweep.yaml, scenario.yaml, provenance.json, index.html)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twir_mj.commands.options import add_out, add_plant, add_workers
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="run a sweep of scenarios (grid, random draws, controllers); results.jsonl, summary.md, maps")
    p.add_argument("sweep", help="sweep YAML file, or a shipped sweep's name (`twir list sweeps`: e.g. sweeps/case3_mass_com)")
    add_out(p, help="output directory; rerunning the same sweep into it skips the finished runs")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="change one key of the sweep's base scenario (dotted, a YAML value), e.g. --set "
                        "plant.friction=1.0; repeatable; not a key the sweep itself sets")
    p.add_argument("--force", action="store_true",
                   help="start --out afresh when it holds another sweep (the files that sweep wrote are removed)")
    add_workers(p, None, help="runs at a time: local worker processes (default: CPU count, at most 4), or with "
                              "--executor ray the most runs in flight (default: two per cluster CPU)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: a process pool on this machine (default); ray: tasks on a Ray cluster "
                        "(pip install 'twir_mj[cluster]')")
    p.add_argument("--address", default=None,
                   help="with --executor ray: the cluster's address (e.g. 10.0.0.5:6379 or auto; default: a "
                        "local Ray started for the sweep)")
    p.add_argument("--engine", choices=("batch", "single"), default=None,
                   help="with --executor local: batch steps each worker's runs in lockstep chunks (default), "
                        "single one at a time; the same results")
    add_plant(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output import provenance
    from twir_mj.output.files import check_output_folder
    from twir_mj.progress import Progress
    from twir_mj.output.report_html import write_index
    from twir_mj.studies.sweep.expansion import context_digest, expand, first_valid_scenarios, run_kinds
    from twir_mj.studies.sweep.folder import record_files
    from twir_mj.studies.sweep.results import RESULTS_FILE
    from twir_mj.studies.sweep.run import run_sweep
    from twir_mj.studies.sweep.spec import load_sweep, parse_overrides
    from twir_mj.studies.sweep.executors import usable_cpus
    from twir_mj.studies.sweep.report import write_report

    started = provenance.collect()
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected a positive number of processes (got {args.workers})")
    if args.address is not None and args.executor != "ray":
        raise UsageError("--address: only with --executor ray")
    if args.engine == "batch" and args.executor == "ray":
        raise UsageError("--engine batch: only with --executor local (Ray runs each run as its own task)")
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
    from twir_mj.resources import resolve_scenario, shipped_sweeps

    args.sweep = str(resolve_scenario(args.sweep, shipped=shipped_sweeps(), what="sweep"))  # `twir list sweeps`'s names
    overrides = parse_overrides(args.overrides)
    spec, base, base_source = load_sweep(args.sweep, overrides)
    bar = Progress(label="sweep", unit="run")
    before = [0]

    def announce(done: int, todo: int) -> None:
        before[0] = done
        print(f"{done + todo} runs: {done} done, {todo} to run", flush=True)
        bar.set(0, todo)

    def progress(counts: dict[str, int], total: int) -> None:
        bar.set(counts["done"] - before[0])

    try:
        rows = run_sweep(args.sweep, out, plant=args.plant, workers=workers, executor=args.executor,
                         address=args.address, progress=progress, overrides=args.overrides, force=args.force,
                         provenance=started, announce=announce, engine=args.engine)
    finally:
        bar.close()
    runs = expand(spec, context_digest(base, spec, args.plant), args.sweep)
    kinds = run_kinds(spec, base, runs, args.sweep)
    labelled = [r if r.get("controller") is not None else r | {"controller": kinds.get(r["id"])} for r in rows]
    scenarios = first_valid_scenarios(spec, base, runs, kinds, args.sweep)
    first = next(iter(scenarios.values()), None)  # the plant and period the theory is drawn for
    plant = first.plant.model_dump(exclude_unset=True) if first is not None else None
    period = first.control_period if first is not None else 1e-3
    from twir_mj.sim.robot import nominal_params, scenario_controller

    controllers = {k: scenario_controller(s) for k, s in scenarios.items()}
    nominal = nominal_params(first) if first is not None else None  # the theory's robot
    about = [f"Base scenario: {Path(base_source).name}" + (f", with --set {', '.join(args.overrides)}" if args.overrides
                                                             else "") + f"; sweep file {Path(args.sweep).name}."]
    paths = write_report(labelled, list(spec.grid), out, title=spec.description or Path(args.sweep).stem,
                         base_plant=plant, control_period=period, plant=args.plant, controllers=controllers, about=about,
                         nominal=nominal)
    record_files(out, [p.name for p in paths] + ["index.html"])
    paths.append(write_index(out, kind="sweep"))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("completed", "fell", "diverged", "failed")}
    print(f"{len(rows)} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + f" → {out / RESULTS_FILE}")
    for p in paths:
        print(f"  {p}")
    return EXIT_OK
