"""`twir reproduce [--out DIR] [--plant P] [--jobs N] [--no-comparator]`: the paper's §4, measured."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from twir_mj.commands.options import add_plant
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="run the paper's cases, write Figures 2–6 analogues and report.md")
    p.add_argument("--out", default="reproduction", help="output directory (default: reproduction)")
    add_plant(p, default=None)
    p.add_argument("--jobs", type=int, default=max(1, min(4, os.cpu_count() or 1)),
                   help="runs at a time, in worker processes (default: CPU count, at most 4)")
    p.add_argument("--no-comparator", action="store_true", help="leave out the ref. [20] comparator (hinf_relin, slow)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from twir_mj.plant_api import PLANTS
    from twir_mj.reproduce import reproduce

    if args.jobs < 1:
        raise UsageError(f"--jobs: expected a positive number of processes (got {args.jobs})")
    plants = [args.plant] if args.plant else list(PLANTS)
    bar = tqdm(total=None, desc="reproduce", unit="run", disable=not sys.stderr.isatty(), leave=False)
    try:
        res = reproduce(
            Path(args.out), plants, jobs=args.jobs, comparator=not args.no_comparator,
            progress=lambda n, p: (bar.set_postfix_str(f"{n} [{p}]"), bar.update(1)), option="--out",
        )
    finally:
        bar.close()
    for c in res["claims"]:
        verdict = ", ".join(f"{p}: {'yes' if h else ('n/a' if h is None else 'NO')}" for p, (_, h) in c.results.items())
        print(f"{c.key:36s} {verdict}")
    for n in res["notes"]:
        print(f"note: {n}")
    print(f"report: {Path(args.out) / 'report.md'}")
    return EXIT_OK
