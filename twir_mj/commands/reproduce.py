"""`twir reproduce [-o DIR] [--plant P] [--workers N] [--no-comparator]`: the paper's §4, measured.

DIR (default `reproduction` in the working directory; the committed one is regenerated with
`--out renders`) gets report.md, results.json, each plant's figures, provenance.json and index.html,
moved in at the end (`twir_mj.studies.reproduce.run.reproduce`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twir_mj.commands.options import add_out, add_plant, add_workers, deprecated_flag
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser", "DEFAULT_OUT", "DEFAULT_WORKERS"]

DEFAULT_OUT = "reproduction"
"""--out when none is given: a folder of the working directory, never the committed `renders`."""
DEFAULT_WORKERS = 4
"""--workers when none is given: this many runs at a time, at most the CPUs this process may use."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="run the paper's cases, write Figures 2–6 analogues and report.md")
    add_out(p, required=False, help=f"output directory (default: {DEFAULT_OUT}; the committed one: --out renders)")
    add_plant(p, default=None)
    add_workers(p, None, help=f"runs at a time, in worker processes (default: {DEFAULT_WORKERS}, "
                              "at most the CPUs this process may use)")
    deprecated_flag(p, "--jobs", "--workers", dest="workers", type=int)
    p.add_argument("--no-comparator", action="store_true", help="leave out the ref. [20] comparator (hinf_relin, slow)")
    p.set_defaults(func=_run, out=DEFAULT_OUT)


def _workers(asked: int | None) -> int:
    """The worker processes to use: `asked` (UsageError if < 1), capped at the usable CPUs (with a
    note on stderr), or DEFAULT_WORKERS capped likewise."""
    from twir_mj.studies.sweep.executors import usable_cpus

    cpus = usable_cpus()
    if asked is None:
        return max(1, min(DEFAULT_WORKERS, cpus))
    if asked < 1:
        raise UsageError(f"--workers: expected a positive number of processes (got {asked})")
    if asked > cpus:  # more processes than cores only share them, each with its own memory
        print(f"twir: note: --workers {asked}: capped at {cpus}, the CPUs this process may use", file=sys.stderr)
        return cpus
    return asked


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output import provenance
    from twir_mj.plants.api import PLANTS
    from twir_mj.progress import Progress
    from twir_mj.studies.reproduce.run import reproduce

    started = provenance.collect()  # the command line and versions, as the command starts
    workers = _workers(args.workers)
    plants = [args.plant] if args.plant else list(PLANTS)
    bar = Progress("reproduce", "run")
    try:
        res = reproduce(Path(args.out), plants, workers=workers, comparator=not args.no_comparator,
                        progress=bar.set, option="--out", provenance=started)
    finally:
        bar.close()
    for c in res["claims"]:
        verdict = ", ".join(f"{p}: {'yes' if h else ('n/a' if h is None else 'NO')}" for p, (_, h) in c.results.items())
        print(f"{c.key:36s} {verdict}")
    for n in res["notes"]:
        print(f"note: {n}")
    print(f"report: {Path(args.out) / 'report.md'}, page: {Path(args.out) / 'index.html'}")
    return EXIT_OK
